"""The matrix commands of ``workbench``: reproduce (options from workbench/cli_config.py), table, export.

    workbench reproduce --out DIR [--data KIND:PATH ...] [--methods m1 m2] [--preset reduced] [--jobs N]
    workbench table DIR [DIR ...] [--paper [CSV]] [--out FOLDER]
    workbench export RUN [--format tum|csv|all] [--out FOLDER]
"""

from __future__ import annotations

import argparse
from pathlib import Path

PAPER_TABLE = Path(__file__).resolve().parents[1].parent / "shared" / "paper" / "table1.csv"


def _methods(names: tuple[str, ...]) -> list[str]:
    """--methods a b or a,b; none: the registry's comparison and ablation models."""
    from ckanio.errors import UsageError
    from ckanio.matrix import default_methods
    from ckanio.models import list_models

    names = [m.strip() for n in names for m in n.split(",") if m.strip()]
    if not names:
        return default_methods()
    unknown = [m for m in names if m not in list_models()]
    if unknown:
        raise UsageError(f"unknown method(s) {', '.join(unknown)}; registered: {', '.join(list_models())}")
    return names


def cmd_status(out: Path) -> int:
    """``workbench reproduce DIR --status``: every cell's state; submits and writes nothing."""
    from ckanio.errors import RunError
    from ckanio.launch import cell_status
    from ckanio.matrix import MatrixConfig
    from ckanio.runs import read_json

    manifest = Path(out) / "matrix.json"
    if not manifest.is_file():
        raise RunError(out, "is not a matrix folder (no matrix.json)")
    try:
        cfg = MatrixConfig.from_dict(read_json(manifest))
    except (KeyError, TypeError) as e:
        raise RunError(manifest, f"is not a matrix settings file this ckanio can read ({e})") from None
    rows = cell_status(cfg, out)
    width = max(len(f"{r['column']} / {r['method']}") for r in rows)
    for r in rows:
        print(f"{r['column'] + ' / ' + r['method']:<{width}}  {r['state']:<11}  {r['detail']}".rstrip())
    counts = {}
    for r in rows:
        counts[r["state"]] = counts.get(r["state"], 0) + 1
    print(", ".join(f"{n} {state}" for state, n in counts.items()))
    return 0


def cmd_reproduce(args) -> int:
    """``args``: workbench.cli_config.ReproduceArgs."""
    from ckanio.launch import check_launch, launch
    from ckanio.matrix import BENCHMARKS, MatrixConfig, data_columns, original_protocols, run_matrix, synthetic_columns
    from workbench.table1 import write_tables

    if args.status:
        return cmd_status(args.out)
    check_launch(args.launch)  # a launcher that cannot start: refused before anything is written
    methods = _methods(args.methods)
    if args.data:
        columns = data_columns(list(args.data), args.gravity_ablation if args.gravity_column else None)
        synthetic = []
    else:
        gravity = (args.gravity_ablation or "synth-mixed") if args.gravity_column else None
        bench = BENCHMARKS[args.benchmark]
        columns, synthetic = synthetic_columns(args.out, bench, gravity), list(bench)
    cfg = MatrixConfig(columns=columns, methods=methods, train=args.train, windows=args.windows,
                       split_seed=args.split_seed, synthetic=synthetic,
                       method_train=original_protocols(methods) if args.original_protocols else {})
    if args.launch.launcher != "local":
        result = launch(cfg, args.out, args.launch, quiet=args.quiet)
        if result["failed"]:
            print(f"matrix: {len(result['failed'])} cell(s) failed:\n  " + "\n  ".join(result["failed"]))
            print(f"rerun the same command to resubmit them; `workbench reproduce {args.out} --status` shows each cell")
            return 1
        if args.launch.launcher == "slurm" and (result["submitted"] or result["in_flight"]):
            print(f"matrix: {result['submitted']} cell(s) submitted, {result['skipped']} finished or in flight; "
                  f"`workbench reproduce {args.out} --status` follows them; rerun this command once they are done "
                  "(it resubmits failed cells and writes the tables)")
            return 0
        timing = {"ran": result["submitted"], "skipped": result["skipped"], "wall_seconds": result["wall_seconds"],
                  "jobs": f"{args.launch.array_parallelism} submitit-local"}
    else:
        timing = run_matrix(cfg, args.out, jobs=args.jobs, quiet=args.quiet)
    paths = write_tables(args.out / "table", args.out)
    print(paths["md"].read_text())
    print(f"matrix: {timing['ran']} cell(s) run, {timing['skipped']} already done, {timing['wall_seconds'] / 60:.1f} min "
          f"wall in {timing['jobs']} process(es); tables in {args.out / 'table'}")
    return 0


def cmd_table(args: argparse.Namespace) -> int:
    from workbench.table1 import write_tables

    from ckanio.ownership import check_output_dir

    paper = None if args.paper is None else Path(args.paper)
    out = args.out or args.dirs[0] / "table"
    check_output_dir(out, "table")
    paths = write_tables(out, args.dirs, paper, show_ci=args.ci)
    print(paths["md"].read_text())
    print("wrote " + ", ".join(str(p) for p in paths.values()))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from ckanio.export import FORMATS, export_run

    out = args.out or args.run / "export"
    if args.format == "onnx":
        from ckanio.onnx_export import export_onnx

        files = export_onnx(args.run, out)
        import json
        diff = json.loads(files[1].read_text())["max_abs_difference_vs_torch"]
        print(f"wrote {files[0]} (input 'imu' (batch, 6, window) world-frame IMU, standardisation inside; output "
              f"'velocity' m/s; ONNX Runtime vs torch: max |difference| {diff:.2e}) and {files[1].name}")
        return 0
    formats = FORMATS if args.format == "all" else (args.format,)
    files = export_run(args.run, out, formats)
    print(f"wrote {len(files)} files to {out} (TUM: timestamp tx ty tz qx qy qz qw; e.g. "
          f"evo_ape tum {files[0].name} {files[1].name if len(files) > 1 else ''})")
    return 0


def cmd_infer(args: argparse.Namespace) -> int:
    from ckanio.errors import UsageError
    from ckanio.infer import infer_dataset, infer_stream
    from ckanio.streaming import read_imu_csv

    if (args.data is None) == (args.stream is None):
        raise UsageError("workbench infer takes one of --data KIND:PATH (a dataset) or --stream FILE.csv (raw IMU)")
    if args.stream is not None:
        out = args.out or args.stream.with_name(args.stream.stem + "_trajectory.csv")
        est = infer_stream(args.run, read_imu_csv(args.stream), out, args.backend, args.quiet)
        print(f"wrote {len(est)} window estimates (t, velocity, position from 0) to {out}")
        return 0
    import time
    out = args.out or Path("sessions") / f"{time.strftime('%Y%m%d-%H%M%S')}-infer-{args.run.name}"
    summary = infer_dataset(args.run, args.data, out, args.backend, args.quiet)
    from workbench.tables import format_run
    print(format_run(out))
    print(f"\nrun folder: {out} ({summary['backend']}, {summary['inference_seconds']:.1f} s); "
          f"open it with: workbench view {out}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    from ckanio.comparison import compare, format_results, to_json

    results = compare(args.paths, args.baseline, tuple(args.metric or ("ate_m", "rte_m")), n_boot=args.boot)
    print(to_json(results) if args.json else format_results(results))
    return 0


def add_matrix_commands(sub) -> None:
    p = sub.add_parser("compare", help="each method against a baseline: ratio of means with a paired 95%% bootstrap CI",
                       description="Compare methods scored on the same test walks: run folders (runs of one model are "
                                   "its seeds) or matrix folders (one per training seed). For each method, column and "
                                   "metric: the ratio of mean errors to the baseline's, its hierarchical paired bootstrap "
                                   "95% interval (seeds, then walks; ckanio/stats.py), and win/tie/loss (a tie: the "
                                   "interval holds 1). Runs scored on different test walks are refused.")
    p.add_argument("paths", type=Path, nargs="+", help="run folders, or matrix folders")
    p.add_argument("--baseline", help="model name of the baseline (default: the first method found)")
    p.add_argument("--metric", action="append", help="ate_m, rte_m, pde, ate_euclid_m, rte_euclid_m (repeatable; "
                                                     "default: ate_m and rte_m)")
    p.add_argument("--boot", type=int, default=2000, help="bootstrap resamples (default: 2000)")
    p.add_argument("--json", action="store_true", help="JSON: method, baseline, column, metric, ratio, ci_low, "
                                                       "ci_high, n_walks, n_seeds, ...")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("infer", help="trajectories from new IMU data with a trained run (dataset or raw stream)",
                       description="Predict velocities and trajectories with RUN's best model: --data reads a dataset "
                                   "through the training readers and windows into a run-like folder (metrics where the "
                                   "data has ground truth); --stream reads a raw IMU CSV (t,gx,gy,gz,ax,ay,az,qw,qx,qy,qz) "
                                   "incrementally and writes the trajectory CSV, with bounded memory.")
    p.add_argument("run", type=Path, help="run folder (trained)")
    p.add_argument("--data", metavar="KIND:PATH", help="dataset to predict (all of its sequences)")
    p.add_argument("--stream", type=Path, metavar="FILE.csv", help="raw IMU CSV, read one row at a time")
    p.add_argument("--backend", default="auto", help="auto, torch, compiled, onnxruntime (after `export --format onnx`)")
    p.add_argument("--out", type=Path, help="output folder (--data) or CSV (--stream)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_infer)

    p = sub.add_parser("table", help="render a matrix as Table 1 (Markdown, CSV, LaTeX, HTML)",
                       description="Render DIR (from `workbench reproduce`) in Table 1's layout.")
    p.add_argument("dirs", type=Path, nargs="+", metavar="DIR",
                   help="matrix folder; several (runs of `reproduce --seed N`) are averaged, min/max kept")
    p.add_argument("--paper", nargs="?", const=str(PAPER_TABLE), default=None, metavar="CSV",
                   help=f"also the paper's reported numbers (default file: {PAPER_TABLE})")
    p.add_argument("--out", type=Path, help="output folder (default: DIR/table)")
    p.add_argument("--ci", action="store_true", help="print each cell as mean ± half-width of its 95%% interval")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("export", help="write a run's trajectories as TUM files (and CSV) for evo, or its model as ONNX")
    p.add_argument("run", type=Path, help="run folder")
    p.add_argument("--format", choices=("tum", "csv", "all", "onnx"), default="all",
                   help="tum, csv, all (both) trajectories; onnx: the best model for ONNX Runtime (model.onnx)")
    p.add_argument("--out", type=Path, help="output folder (default: RUN/export)")
    p.set_defaults(func=cmd_export)
