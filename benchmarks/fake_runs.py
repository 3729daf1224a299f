"""Run folders for benchmarks: synthetic walks as ground truth and a drifting prediction, with a
small real CKANIO checkpoint, written through the same ckanio.eval.evaluate/runs code as a real run."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.eval.evaluate import write_results
from ckanio.eval.metrics import trajectory_metrics
from ckanio.models import create_model
from ckanio.models.ckanio import config_dict
from ckanio.storage.atomic import atomic_torch_save, atomic_write_json


def make_run(folder: Path, minutes: list[float], drift_seed: int = 0, model_args: dict | None = None) -> int:
    """One run folder with len(minutes) test sequences; returns the total number of poses."""
    rng = np.random.default_rng(drift_seed)
    model = create_model("ckanio", **(model_args or {"channels": [8, 16, 16], "head_hidden": 16}))
    ckpt = {"model": "ckanio", "model_args": config_dict(model), "state_dict": model.state_dict(), "epoch": 0,
            "val_loss": 0.0}
    folder.mkdir(parents=True, exist_ok=True)
    atomic_torch_save(folder / "checkpoint.pt", ckpt)
    atomic_write_json(folder / "config.json", {"model": {"name": "ckanio", "args": ckpt["model_args"]},
                                               "windows": {"window": 200}})
    results, total = [], 0
    for i, m in enumerate(minutes):
        rec = synthesize(1000 + i, SynthConfig.of(2, duration_s=60.0 * m))
        t, p = rec.t, rec.body.p_world[:, :2]
        p_pred = p + np.cumsum(rng.normal(0, 2e-3, p.shape), axis=0)
        starts = np.arange(0, len(t) - 200, 10)
        v = p[starts + 200] - p[starts]  # mean velocity of each 1 s window
        feats = np.concatenate([rec.gyro_meas, rec.acc_meas], 1).astype(np.float32)
        results.append({"name": f"walk_{i:02d}", "t": t, "p_gt": p, "p_pred": p_pred, "t_window": t[starts + 100],
                        "v_gt": v, "v_pred": v + rng.normal(0, 0.05, v.shape), "window_start": starts,
                        "t_features": t, "features": feats, "metrics": trajectory_metrics(p_pred, p, 200.0)})
        total += len(t)
    write_results(folder, results)
    return total
