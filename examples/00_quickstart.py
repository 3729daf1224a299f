"""Quickstart: the demo's job through the library API.

Shows the whole data flow in a dozen lines: generate (an explicit step; an identical dataset is
reused) the synthetic pedestrian walks in the RoNIN layout, train CKANIO, integrate its velocities into trajectories on held-out
sequences, score them (ATE/RTE in RoNIN's element-wise convention, PDE), and read the run folder
back. Run it as ``python examples/00_quickstart.py`` (about 4 minutes on 2 cores) or with
``--tiny`` for a seconds-long smoke run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ckanio import (
    ExperimentConfig,
    SyntheticSpec,
    TrainConfig,
    WindowConfig,
    run_experiment,
    write_dataset,
)
from ckanio.data.synthetic.generate import SynthConfig
from ckanio.storage.run_folder import load_model, read_predictions


def main(out: Path = Path("sessions/quickstart"), tiny: bool = False) -> dict:
    """Train and evaluate CKANIO on synthetic data; returns the metrics summary."""
    if tiny:
        synthetic = SyntheticSpec(n_sequences=5, seed=0, duration_s=20.0)
        model_args = {"channels": [8, 16, 16], "head_hidden": 32}
        train = TrainConfig(epochs=1, lr=1e-3, batch_size=64)
    else:
        synthetic = SyntheticSpec(n_sequences=30, seed=0, duration_s=120.0)
        model_args = {}
        train = TrainConfig(epochs=6, lr=1e-3, windows_per_epoch=20_000)
    root = out.parent / "_data" / synthetic.folder_name()
    write_dataset(root, synthetic.n_sequences, synthetic.seed, SynthConfig(duration_s=synthetic.duration_s))
    cfg = ExperimentConfig(data=f"synthetic:{root}", model="ckanio", model_args=model_args, windows=WindowConfig(),
                           train=train)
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
