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


def test_the_hold_change_peaks_where_the_planted_hold_jumps_and_is_zero_without_speed():
    import numpy as np

    from ckanio.eval.grip import HALF_S, hold_change
    rng = np.random.default_rng(2)
    tau = np.arange(0, 100, 0.05)
    psi = np.cumsum(rng.normal(0, 0.02, len(tau)))
    hold = np.where(tau < 50, np.radians(10), np.radians(130))        # the phone turned in the hand at 50 s
    theta = psi + hold + np.radians(25) * rng.standard_normal(len(tau))
    speed = rng.uniform(0.8, 1.3, len(tau))
    speed[(tau > 80) & (tau < 86)] = 0.0                              # a stop: no direction
    v = np.stack([speed * np.cos(theta), speed * np.sin(theta)], 1)
    b = hold_change(v, psi, tau)
    assert abs(tau[np.argmax(b)] - 50) < 0.3 and 110 < b.max() < 130
    far = (np.abs(tau - 50) > 2 * HALF_S) & (tau > HALF_S) & (tau < 100 - HALF_S) & ~((tau > 78) & (tau < 88))
    assert b[far].max() < 20
    assert (b[tau < HALF_S] == 0).all() and (b[(tau >= 82.01) & (tau <= 83.99)] == 0).all()   # a stopped half


def test_the_hold_rows_on_a_tiny_run_and_a_bad_run_refused(tiny_run, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(grip_changes, "REAL", tmp_path / "no-real-walks")
    grip_changes.synthetic_rows(6, 2, tmp_path / "walks")
    r = grip_changes.hold_summary(tiny_run, tmp_path / "walks", tmp_path)
    assert r["real"] == {} and r["synthetic_max_away_from_changes_deg"] >= 0
    assert r["changes_the_tilt_misses"] == len(r["their_hold_change_deg"]) >= r["of_them_over_the_real_max"] == 0
    monkeypatch.setattr(sys, "argv", ["grip_changes.py", "--run", str(tmp_path), "--out", str(tmp_path / "o.json")])
    assert grip_changes.main() == 2 and "not a run folder" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()
