"""Training across 2 CPU processes (torchrun, gloo) against one process.

Tolerances (measured on this 2-core box with RoNIN's TCN, dropout 0, so that no BatchNorm or
dropout differs between the split and the whole batch):
- one step: the gradient (Adam's first moment after one step, 0.1 g) agrees to 1e-4 relative
  (measured 8e-6: float summation order) and the validation loss to 1e-5 relative;
- 2 epochs x 4 steps: the validation loss within 3 % (measured 0.9 %; Adam's normalised steps
  turn float-level differences in near-zero gradients into lr-sized ones, so runs drift apart).
With BatchNorm (CKANIO) each process normalises its half batch: measured 0.05 % after one epoch.
"""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]


def _train(out: Path, data: Path, processes: int, epochs: int, windows: int) -> Path:
    args = ["train", "--data", f"ronin:{data}", "--model", "ronin-tcn", "--model-args", "dropout", "0",
            "--epochs", str(epochs), "--windows-per-epoch", str(windows), "--val-windows", "128", "--lr", "1e-3",
            "--batch-size", "64", "--stride", "20", "--quiet", "--out", str(out)]
    launcher = ([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", str(processes)]
                if processes > 1 else [sys.executable])
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1"}
    r = subprocess.run(launcher + ["-m", "workbench", *args], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return out


def _val(run: Path) -> list[float]:
    return [float(r["val_loss"]) for r in csv.DictReader((run / "history.csv").open())]


@pytest.mark.slow
def test_two_processes_match_one(tiny_dataset, tmp_path):
    one = _train(tmp_path / "one", tiny_dataset, 1, epochs=1, windows=64)
    two = _train(tmp_path / "two", tiny_dataset, 2, epochs=1, windows=64)
    a = torch.load(one / "checkpoint_last.pt", weights_only=True)["optimizer"]["state"]
    b = torch.load(two / "checkpoint_last.pt", weights_only=True)["optimizer"]["state"]
    rel = max(float((a[k]["exp_avg"] - b[k]["exp_avg"]).abs().max() / (a[k]["exp_avg"].abs().max() + 1e-30)) for k in a)
    assert rel < 1e-4
    assert _val(two)[0] == pytest.approx(_val(one)[0], rel=1e-5)
    assert json.loads((two / "metrics.json").read_text())["processes"] == 2
    assert json.loads((one / "metrics.json").read_text())["processes"] == 1

    one = _train(tmp_path / "one2", tiny_dataset, 1, epochs=2, windows=256)
    two = _train(tmp_path / "two2", tiny_dataset, 2, epochs=2, windows=256)
    for v1, v2 in zip(_val(one), _val(two)):
        assert v2 == pytest.approx(v1, rel=0.03)
    assert len(_val(two)) == 2 and not list(two.glob("*.tmp"))
