"""Rerun recording speed: one hour of 200 Hz trajectories (720,000 poses) into a .rrd.

Builds a run folder around a 1-hour synthetic walk (ground truth from the generator, a
prediction that drifts like a real one), then times ``write_recording`` with every frame logged
(``full_rate=True``, the goal: <= 3 s) and with the default drawing limits. Prints the figures
and writes benchmarks/recording_speed.json.

    python benchmarks/recording_speed.py [--minutes 60]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.evaluate import write_results
from ckanio.metrics import trajectory_metrics
from ckanio.models import create_model
from ckanio.models.ckanio import config_dict
from ckanio.runs import atomic_torch_save, atomic_write_json


def make_run(folder: Path, minutes: float) -> int:
    """A run folder with one sequence of ``minutes`` minutes; returns its number of poses."""
    rec = synthesize(11, SynthConfig(duration_s=60.0 * minutes))
    t, p = rec.t, rec.body.p_world[:, :2]
    rng = np.random.default_rng(0)
    p_pred = p + np.cumsum(rng.normal(0, 2e-3, p.shape), axis=0)
    starts = np.arange(0, len(t) - 200, 10)
    v = p[starts + 200] - p[starts]  # mean velocity of each 1 s window
    model = create_model("ckanio", channels=[8, 16, 16], head_hidden=16)
    ckpt = {"model": "ckanio", "model_args": config_dict(model), "state_dict": model.state_dict(), "epoch": 0,
            "val_loss": 0.0}
    folder.mkdir(parents=True)
    atomic_torch_save(folder / "checkpoint.pt", ckpt)
    atomic_write_json(folder / "config.json", {"model": {"name": "ckanio", "args": ckpt["model_args"]},
                                               "windows": {"window": 200}})
    feats = np.concatenate([rec.gyro_meas, rec.acc_meas], 1).astype(np.float32)
    result = {"name": "hour_walk", "t": t, "p_gt": p, "p_pred": p_pred, "t_window": t[starts + 100], "v_gt": v,
              "v_pred": v + rng.normal(0, 0.05, v.shape), "window_start": starts, "t_features": t, "features": feats,
              "metrics": trajectory_metrics(p_pred, p, 200.0)}
    write_results(folder, [result])
    return len(t)


def main(minutes: float = 60.0) -> dict:
    from workbench.recording import write_recording

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        n = make_run(run, minutes)
        out = {"poses": n, "minutes": minutes, "torch": torch.__version__, "cpus": os.cpu_count()}
        for label, full in (("full_rate", True), ("default_limits", False)):
            rrd = Path(tmp) / f"{label}.rrd"
            t0 = time.perf_counter()
            write_recording([run], rrd, quiet=True, full_rate=full)
            out[label] = {"seconds": time.perf_counter() - t0, "megabytes": rrd.stat().st_size / 1e6}
            print(f"{label:15s} {n:,} poses (GT + prediction, with markers, error, PDE, velocity, IMU): "
                  f"{out[label]['seconds']:.2f} s, {out[label]['megabytes']:.1f} MB", flush=True)
    Path(__file__).with_name("recording_speed.json").write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--minutes", type=float, default=60.0)
    main(p.parse_args().minutes)
