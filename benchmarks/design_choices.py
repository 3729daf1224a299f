"""Measure the choices the paper leaves open: short trainings of CKANIO variants, side by side.

Each variant trains for the same budget (``--epochs`` x ``--windows`` windows, lr 1e-3, batch 512)
on the same synthetic split and is scored on the same test sequences. Prints a table and writes
``benchmarks/design_choices.json``. About 1 minute per variant on 2 cores with the defaults.

    python benchmarks/design_choices.py [--epochs 2] [--windows 20000] [--only name,name]
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

import torch

from ckanio import (
    ExperimentConfig,
    SyntheticSpec,
    TrainConfig,
    run_experiment,
    write_dataset,
)
from ckanio.data.synthetic.generate import SynthConfig

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

VARIANTS: dict[str, dict] = {
    "default": {},
    "no-input-norm": {"input_norm": False},
    "blocks-2-2-2": {"blocks": [2, 2, 2]},
    "narrow-16-32-64": {"channels": [16, 32, 64]},
    "degree-2": {"degree": 2},
    "eksa-order-1": {"eksa_order": 1},
    "eksa-order-3": {"eksa_order": 3},
    "eksa-no-row-norm": {"eksa_normalize": "none"},
    "eksa-exact-kernel": {"eksa_kernel": "exact"},
}


def main(epochs: int = 2, windows: int = 20_000, only: list[str] | None = None,
         data: str | None = None) -> dict:
    torch.set_num_threads(2)
    if data is None:  # the demo's walks (generated here when absent: an explicit step)
        spec = SyntheticSpec()
        root = Path("sessions/_data") / spec.folder_name()
        write_dataset(root, spec.n_sequences, spec.seed, SynthConfig.of(2, duration_s=spec.duration_s))
        data = f"synthetic:{root}"
    results = {}
    names = only or list(VARIANTS)
    work = Path(tempfile.mkdtemp(prefix="ckanio-choices-"))
    try:
        for name in names:
            args = VARIANTS[name]
            model = "ckanio"
            cfg = ExperimentConfig(data=data, model=model, model_args=args,
                                   train=TrainConfig(epochs=epochs, lr=1e-3, windows_per_epoch=windows, patience=100))
            t0 = time.monotonic()
            summary = run_experiment(cfg, work / name, quiet=True)
            config = json.loads((work / name / "config.json").read_text())
            history = [l.split(",") for l in (work / name / "history.csv").read_text().splitlines()[1:]]
            results[name] = {"args": args, "n_parameters": config["model"]["n_parameters"],
                             "val_loss": float(history[-1][2]), "ate_m": summary["mean"]["ate_m"],
                             "rte_m": summary["mean"]["rte_m"], "pde": summary["mean"]["pde"],
                             "seconds": time.monotonic() - t0}
            r = results[name]
            print(f"{name:20s} params {r['n_parameters']:>9,}  val {r['val_loss']:.4f}  ATE {r['ate_m']:.2f} m  "
                  f"RTE {r['rte_m']:.2f} m  PDE {100 * r['pde']:.1f} %  {r['seconds']:.0f} s", flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    out = Path(__file__).with_name("design_choices.json")
    out.write_text(json.dumps({"machine": stamp({})["machine"], "epochs": epochs, "windows_per_epoch": windows, "torch": torch.__version__,
                               "threads": torch.get_num_threads(), "results": results}, indent=2))
    return results


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--epochs", type=int, default=2)
    p.add_argument("--windows", type=int, default=20_000)
    p.add_argument("--only", type=lambda s: s.split(","), default=None)
    a = p.parse_args()
    main(a.epochs, a.windows, a.only)
