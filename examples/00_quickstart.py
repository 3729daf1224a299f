"""Quickstart: the demo's job through the library API.

Shows the whole data flow in a dozen lines: generate (an explicit step; an identical dataset is
reused) the synthetic pedestrian walks in the RoNIN layout, train CKANIO with the demo's method, integrate its velocities into trajectories on held-out
sequences, score them (ATE/RTE in RoNIN's element-wise convention, PDE), and read the run folder
back. Run it as ``python examples/00_quickstart.py`` (about 3 minutes on 2 cores) or with
``--tiny`` for a seconds-long smoke run.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from ckanio import SyntheticSpec, run_experiment, write_dataset
from ckanio.config.demo import DEMO_MODEL_ARGS, DEMO_SYNTHETIC_VERSION, demo_experiment
from ckanio.config.presets import train_preset
from ckanio.data.synthetic.generate import SynthConfig
from ckanio.storage.run_folder import load_model, read_predictions


def main(out: Path = Path("sessions/quickstart"), tiny: bool = False) -> dict:
    """Train and evaluate CKANIO with the demo's method (ckanio/config/demo.py) on synthetic data; returns the metrics
    summary."""
    cfg = demo_experiment(train_preset("demo"))        # the demo's loss and window under its preset's budget
    model_args = dict(DEMO_MODEL_ARGS)                 # the step amplitude taken out, a speed-and-direction head
    if tiny:
        synthetic = SyntheticSpec(n_sequences=5, seed=0, duration_s=20.0, version=DEMO_SYNTHETIC_VERSION)
        model_args |= {"channels": [8, 16, 16], "head_hidden": 32}
        cfg = replace(cfg, train=replace(cfg.train, epochs=1, batch_size=64, windows_per_epoch=None))
    else:
        synthetic = SyntheticSpec(n_sequences=30, seed=0, duration_s=120.0, version=DEMO_SYNTHETIC_VERSION)
    root = out.parent / "_data" / synthetic.folder_name()
    write_dataset(root, synthetic.n_sequences, synthetic.seed,
                  SynthConfig.of(synthetic.version, duration_s=synthetic.duration_s))
    cfg = replace(cfg, data=f"synthetic:{root}", model="ckanio", model_args=model_args)
    summary = run_experiment(cfg, out)

    model = load_model(out)                      # rebuilt from checkpoint.pt alone
    predictions = read_predictions(out)          # {sequence: {t, p_gt, p_pred, ...}}
    n_params = sum(p.numel() for p in model.parameters())
    print(f"{n_params:,} parameters; test sequences: {', '.join(predictions)}")
    m = summary["mean"]
    print(f"ATE {m['ate_m']:.2f} m  RTE {m['rte_m']:.2f} m  PDE {100 * m['pde']:.1f} %  (RoNIN element-wise)")
    return summary


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("sessions/quickstart"))
    parser.add_argument("--tiny", action="store_true", help="5 short sequences, a small model, 1 epoch")
    args = parser.parse_args()
    main(args.out, args.tiny)
