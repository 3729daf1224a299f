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
    # a line per real phone walk (the four OxIOD walks) where ../shared is beside the checkout, else one saying why not
    lines = [x for x in r.stdout.splitlines() if x.startswith("real phone walk ")]   # one per walk, after a heading
    if (ROOT.parent / "shared" / "data" / "oxiod_handheld").is_dir():
        assert len(lines) == 4 and all("x the distance" in x for x in lines), lines
    else:
        assert not lines and any(x.startswith("real phone walk:") and "absent" in x for x in r.stdout.splitlines())
    config = json.loads((tmp_path / "demo" / "config.json").read_text())   # the demo's method (ckanio/config/demo.py)
    assert config["model"]["args"]["head"] == "polar" and config["windows"]["window"] == 400
