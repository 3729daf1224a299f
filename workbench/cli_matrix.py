"""The matrix commands of ``workbench``: reproduce, table, export.

    workbench reproduce --out DIR [--data KIND:PATH ...] [--methods m1,m2] [--reduced] [--jobs N]
    workbench table DIR [DIR ...] [--paper [CSV]] [--out FOLDER]
    workbench export RUN [--format tum|csv|all] [--out FOLDER]
"""

from __future__ import annotations

import argparse
from pathlib import Path

PAPER_TABLE = Path(__file__).resolve().parents[1].parent / "shared" / "paper" / "table1.csv"
REDUCED = dict(epochs=6, windows_per_epoch=1500, batch_size=128, lr=1e-3, val_windows=600, patience=6)
"""The reduced setting: about 45 min for the synthetic benchmark on 2 CPU cores (README)."""
PAPER = dict(epochs=100, windows_per_epoch=None, batch_size=512, lr=1e-4, val_windows=None, patience=10)
"""The paper's uniform protocol."""
ORIGINAL_PROTOCOLS = {"ronin-lstm": {"protocol": "sequence"}, "ronin-tcn": {"protocol": "sequence"},
                      "tlio": {"loss": "nll"}, "rnin": {"loss": "nll"}}
"""How the originals trained where it differs from the uniform protocol (``--original-protocols``)."""


def _methods(text: str | None) -> list[str]:
    from ckanio.matrix import METHODS
    from ckanio.models import list_models

    if not text:
        return list(METHODS)
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in list_models()]
    if unknown:
        raise SystemExit(f"error: unknown method(s) {', '.join(unknown)}; registered: {', '.join(list_models())}")
    return names


def cmd_reproduce(args: argparse.Namespace) -> int:
    from ckanio.matrix import SYNTHETIC_BENCHMARK, MatrixConfig, data_columns, run_matrix, synthetic_columns
    from ckanio.train import TrainConfig
    from workbench.table1 import write_tables

    preset = dict(REDUCED if args.reduced else PAPER)
    for key in preset:
        if getattr(args, key) is not None:
            preset[key] = getattr(args, key)
    train = TrainConfig(**preset, seed=args.seed, device=args.device)
    if args.data:
        columns = data_columns(args.data, None if args.no_gravity_ablation else args.gravity_ablation)
        synthetic = []
    else:
        gravity = None if args.no_gravity_ablation else (args.gravity_ablation or "synth-mixed")
        columns, synthetic = synthetic_columns(args.out, SYNTHETIC_BENCHMARK, gravity), list(SYNTHETIC_BENCHMARK)
    cfg = MatrixConfig(columns=columns, methods=_methods(args.methods), train=train, split_seed=args.split_seed,
                       synthetic=synthetic, method_train=ORIGINAL_PROTOCOLS if args.original_protocols else {})
    timing = run_matrix(cfg, args.out, jobs=args.jobs, quiet=args.quiet)
    paths = write_tables(args.out / "table", args.out)
    print(paths["md"].read_text())
    print(f"matrix: {timing['ran']} cell(s) run, {timing['skipped']} already done, {timing['wall_seconds'] / 60:.1f} min "
          f"wall in {timing['jobs']} process(es); tables in {args.out / 'table'}")
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    from workbench.table1 import write_tables

    paper = None if args.paper is None else Path(args.paper)
    paths = write_tables(args.out or args.dirs[0] / "table", args.dirs, paper)
    print(paths["md"].read_text())
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from ckanio.export import FORMATS, export_run

    formats = FORMATS if args.format == "all" else (args.format,)
    out = args.out or args.run / "export"
    files = export_run(args.run, out, formats)
    print(f"wrote {len(files)} files to {out} (TUM: timestamp tx ty tz qx qy qz qw; e.g. "
          f"evo_ape tum {files[0].name} {files[1].name if len(files) > 1 else ''})")
    return 0


def add_matrix_commands(sub) -> None:
    p = sub.add_parser("reproduce", help="train and evaluate every method x dataset cell (Table 1's matrix)",
                       description="Train and evaluate every registered baseline and CKANIO on every dataset "
                                   "(default: the synthetic benchmark) under one protocol, into DIR/<dataset>/<method>/. "
                                   "Rerun the same command to resume: finished cells are skipped, killed ones continue.")
    p.add_argument("--out", type=Path, required=True, help="matrix folder")
    p.add_argument("--data", action="append", metavar="KIND:PATH", help="dataset column; repeatable (default: synthetic benchmark)")
    p.add_argument("--gravity-ablation", metavar="COLUMN", help="add COLUMN's w/o-gravity column (synthetic default: synth-mixed)")
    p.add_argument("--no-gravity-ablation", action="store_true")
    p.add_argument("--methods", help="comma-separated registry names (default: all eight)")
    p.add_argument("--reduced", action="store_true",
                   help="the reduced setting: " + ", ".join(f"{k} {v}" for k, v in REDUCED.items()))
    p.add_argument("--original-protocols", action="store_true",
                   help="where an original trained differently: RoNIN LSTM/TCN sequence to sequence, TLIO and RNIN "
                        "with their Gaussian NLL (default: the uniform protocol for every method)")
    for key, typ in (("epochs", int), ("windows_per_epoch", int), ("batch_size", int), ("lr", float),
                     ("val_windows", int), ("patience", int)):
        p.add_argument("--" + key.replace("_", "-"), type=typ, default=None, help=f"override (paper: {PAPER[key]})")
    p.add_argument("--seed", type=int, default=0, help="training seed: initial weights, order, augmentation")
    p.add_argument("--split-seed", type=int, default=0, help="train/val/test split (keep it to compare seeds)")
    p.add_argument("--device", default="auto")
    p.add_argument("--jobs", type=int, default=1, help="cells in parallel worker processes (default: 1)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("table", help="render a matrix as Table 1 (Markdown, CSV, LaTeX, HTML)",
                       description="Render DIR (from `workbench reproduce`) in Table 1's layout.")
    p.add_argument("dirs", type=Path, nargs="+", metavar="DIR",
                   help="matrix folder; several (runs of `reproduce --seed N`) are averaged, min/max kept")
    p.add_argument("--paper", nargs="?", const=str(PAPER_TABLE), default=None, metavar="CSV",
                   help=f"also the paper's reported numbers (default file: {PAPER_TABLE})")
    p.add_argument("--out", type=Path, help="output folder (default: DIR/table)")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("export", help="write a run's trajectories as TUM files (and CSV) for evo and others")
    p.add_argument("run", type=Path, help="run folder")
    p.add_argument("--format", choices=("tum", "csv", "all"), default="all")
    p.add_argument("--out", type=Path, help="output folder (default: RUN/export)")
    p.set_defaults(func=cmd_export)
