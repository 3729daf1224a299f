"""benchmarks/grip_changes.py: on a few synthetic walks its counts add up (every cut is at a placement change or not,
no more changes over the threshold than changes) and the cuts it counts are grip_segments'."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import grip_changes  # noqa: E402


def test_the_counts_add_up_on_a_few_walks(tmp_path):
    r = grip_changes.synthetic_rows(6, 3, tmp_path / "walks")
    assert r["walks"] == 3 and r["placement_changes"] >= 3
    assert 0 <= r["changes_over_threshold"] <= r["placement_changes"]
    assert r["cuts_at_changes"] + r["cuts_elsewhere"] >= r["changes_over_threshold"] > 0
    assert r["max_away_from_changes_deg"] < r["threshold_deg"]
