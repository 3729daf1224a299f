"""Compare baselines through the library API: a small Table 1 of your own.

The data flow of `workbench reproduce` + `workbench table` in a dozen lines: describe synthetic
dataset columns (or use ``data_columns(["ronin:/data/ronin", ...])`` for real ones), pick the
methods, run every cell into its run folder (resumable: rerun the script after a kill), and render
the table in Markdown/CSV/LaTeX/HTML. Run it as ``python examples/01_compare_baselines.py``
(about 5 minutes on 2 cores) or with ``--tiny`` for a seconds-long smoke run.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ckanio.config.train import TrainConfig
from ckanio.study.matrix import (
    MatrixConfig,
    SyntheticDataset,
    run_matrix,
    synthetic_columns,
)
from workbench.reports.table1 import write_tables


def main(out: Path = Path("sessions/compare"), tiny: bool = False) -> Path:
    """Three methods on two synthetic columns (+ one w/o gravity); returns the Markdown table."""
    n, duration = (5, 15.0) if tiny else (12, 60.0)
    datasets = [
        SyntheticDataset("handheld", "handheld only, slow", n, duration, 1,
                         {"placements": ["handheld"], "motion": {"speed_max_m_s": 1.2}}),
        SyntheticDataset("pocket", "pocket and swing, brisk", n, duration, 2,
                         {"placements": ["pocket", "swing"], "motion": {"speed_min_m_s": 0.8}}),
    ]
    cfg = MatrixConfig(
        columns=synthetic_columns(out, datasets, gravity_of="pocket"),
        methods=["ronin-resnet", "imunet", "ckanio"],
        train=TrainConfig(epochs=1 if tiny else 4, windows_per_epoch=128 if tiny else 2000, batch_size=64 if tiny else 128,
                          lr=1e-3, val_windows=64 if tiny else 600),
        synthetic=datasets)
    timing = run_matrix(cfg, out, jobs=1, quiet=tiny)
    paths = write_tables(out / "table", out)
    print(paths["md"].read_text())
    print(f"{timing['ran']} cells in {timing['wall_seconds']:.0f} s; HTML page: {paths['html']}")
    return paths["md"]


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("sessions/compare"))
    p.add_argument("--tiny", action="store_true", help="seconds-long smoke run")
    a = p.parse_args()
    main(a.out, a.tiny)
