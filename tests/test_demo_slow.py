"""The README's main command, as a newcomer runs it (about 4 minutes on 2 cores): slow."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_demo_end_to_end(tmp_path):
    r = subprocess.run([sys.executable, "-m", "workbench.cli", "demo", "--no-view", "--out", tmp_path / "demo",
                        "--data", f"synthetic:{tmp_path / 'data'}"], capture_output=True, text=True, cwd=ROOT,
                       env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, timeout=1200)
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads((tmp_path / "demo" / "metrics.json").read_text())
    # the trained model must beat standing still by a wide margin (measured: 1.8 m vs 20 m ATE)
    assert summary["mean"]["ate_m"] < 0.5 * summary["baselines"]["zero_velocity"]["ate_m"]
    assert "wall time" in r.stdout
    # one line on a real phone walk: its distance ratio where ../shared is beside the checkout, else why not
    line = next(x for x in r.stdout.splitlines() if x.startswith("real phone walk"))
    assert ("x the distance" in line) == (ROOT.parent / "shared" / "data" / "oxiod_handheld").is_dir(), line
