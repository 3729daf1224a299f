"""Inside-the-KAN costs on 2 cores: (1) importance of every ChebyKAN layer plus symbolic fits of the 3
most important edges per layer for the demo model (default CKANIO), goal <= 10 s; (2) the epoch
snapshot's share of a demo-preset epoch (20,000 windows), goal <= 2 %.

    python benchmarks/kan_inspect_speed.py [--run sessions/_study_converged/seed0/synth-mixed/ckanio]

(1) uses the run's trained model and 512 of its test windows when --run exists, else an untrained
default CKANIO on synthetic windows. (2) trains the default CKANIO for 2 demo-preset epochs on 60
synthetic walks and reads history.csv's seconds and snapshot_seconds. Writes kan_inspect_speed.json.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np
import torch

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def inspect_cost(run: Path) -> dict:
    from ckanio.explain.attribution import model_input
    from ckanio.explain.kan.edges import (
        edge_curve,
        fit_symbolic,
        importance,
        layer_inputs,
    )
    from ckanio.models import create_model
    from ckanio.models.layers.chebykan import chebykan_layers
    from ckanio.storage.run_folder import load_model, read_predictions
    if (run / "checkpoint.pt").is_file():
        model, preds = load_model(run), read_predictions(run)
        xs = [model_input(p, int(k), 200) for p in preds.values()
              for k in np.linspace(0, len(p["t_window"]) - 1, 52).round().astype(int)][:512]
        x, source = torch.cat(xs), f"{run} (trained), 512 test windows"
    else:
        model, x, source = create_model("ckanio"), torch.randn(512, 6, 200), "untrained default CKANIO, random windows"
    t0 = time.perf_counter()
    inputs = layer_inputs(model, x)
    scores = {n: importance(layer, inputs[n]) for n, layer in chebykan_layers(model)}
    t_imp = time.perf_counter() - t0
    fits = 0
    for name, layer in chebykan_layers(model):
        for flat in np.argsort(-scores[name], axis=None)[:3]:
            o, c = np.unravel_index(flat, scores[name].shape)
            lo, hi = np.percentile(inputs[name][c], [1, 99])
            grid = np.linspace(lo, hi, 200)
            fit_symbolic(grid, edge_curve(layer, int(o), int(c), grid))
            fits += 1
    total = time.perf_counter() - t0
    return {"source": source, "importance_s": t_imp, "symbolic_fits": fits, "total_s": total, "goal_s": 10.0,
            "met": total <= 10.0}


def snapshot_share() -> dict:
    from ckanio import (
        ExperimentConfig,
        TrainConfig,
        WindowConfig,
        run_experiment,
        write_dataset,
    )
    from ckanio.data.synthetic.generate import SynthConfig
    with tempfile.TemporaryDirectory(prefix="ckanio-snap-") as tmp:
        data = write_dataset(Path(tmp) / "walks", 60, 5, SynthConfig.of(2, duration_s=60.0))
        cfg = ExperimentConfig(data=f"ronin:{data}", windows=WindowConfig(),
                               train=TrainConfig(epochs=2, lr=1e-3, windows_per_epoch=20_000, compile="off"))
        run_experiment(cfg, Path(tmp) / "run", quiet=True)
        rows = list(csv.DictReader((Path(tmp) / "run" / "history.csv").open()))
    epoch = [float(r["seconds"]) for r in rows]
    snap = [float(r["snapshot_seconds"]) for r in rows]
    share = sum(snap) / sum(epoch)
    return {"epoch_s": epoch, "snapshot_s": snap, "share": share, "goal": 0.02, "met": share <= 0.02}


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, default=ROOT / "sessions" / "_study_converged" / "seed0" / "synth-mixed" / "ckanio")
    a = p.parse_args()
    torch.set_num_threads(2)
    res = {"inspect": inspect_cost(a.run), "snapshots": snapshot_share(), "cpu_count": os.cpu_count()}
    (HERE / "kan_inspect_speed.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    i, s = res["inspect"], res["snapshots"]
    print(f"importance of every layer {i['importance_s']:.2f} s + {i['symbolic_fits']} symbolic fits: {i['total_s']:.2f} s "
          f"(goal <= 10 s: {'met' if i['met'] else 'NOT met'}; {i['source']})")
    print(f"epoch snapshot {np.mean(s['snapshot_s']):.2f} s per {np.mean(s['epoch_s']):.1f} s epoch = {100 * s['share']:.2f} % "
          f"(goal <= 2 %: {'met' if s['met'] else 'NOT met'})")
