"""``workbench``: train, evaluate and inspect CKANIO runs.

    workbench demo [--out DIR] [--no-view]      synthetic data -> train CKANIO -> evaluate -> table
    workbench train --data KIND:PATH [...]      one training run into sessions/<run>/
    workbench eval RUN                          re-score a run's best checkpoint on its test split
    workbench record RUN [RUN ...] [--out F]    Rerun recording of one run, or one comparison of several
    workbench view RUN [RUN ...]                the browser workbench (Viser) on 127.0.0.1
    workbench view RUN --rerun | --native       serve/open the Rerun recording instead
    workbench data synth --out DIR [...]        write the synthetic dataset (RoNIN layout)
    workbench reproduce --out DIR [...]         the method x dataset matrix behind Table 1
    workbench table DIR [--paper]               Table 1 of a matrix: Markdown, CSV, LaTeX, HTML
    workbench export RUN --format tum           trajectories for evo and other odometry tools
    torchrun --nproc_per_node N -m workbench train ...   training across processes

Errors the user can fix (bad data, missing run) print one line and exit 2; Ctrl-C exits 130.
Heavy imports happen inside the command that needs them, so ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

DEFAULT_SESSIONS = Path("sessions")
DEFAULT_DATA = DEFAULT_SESSIONS / "_data" / "synthetic-default"


def _parse_value(text: str):
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def _model_args(pairs: list[str]) -> dict:
    out = {}
    for pair in pairs or []:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"error: --model-arg expects KEY=VALUE, got {pair!r}")
        out[key] = _parse_value(value)
    return out


def _add_training_args(p: argparse.ArgumentParser, epochs: int, lr: float, windows_per_epoch: int | None) -> None:
    g = p.add_argument_group("training")
    g.add_argument("--model", default="ckanio", help="registered model name (default: ckanio)")
    g.add_argument("--model-arg", action="append", metavar="KEY=VALUE", help="model factory argument, JSON value; repeatable")
    g.add_argument("--epochs", type=int, default=epochs, help=f"maximum epochs (default: {epochs})")
    g.add_argument("--lr", type=float, default=lr, help=f"Adam learning rate (default: {lr:g})")
    g.add_argument("--batch-size", type=int, default=512)
    g.add_argument("--patience", type=int, default=10, help="early-stopping patience in epochs")
    g.add_argument("--windows-per-epoch", type=int, default=windows_per_epoch,
                   help="random subset of training windows per epoch (default: all)" if windows_per_epoch is None
                   else f"random subset of training windows per epoch (default: {windows_per_epoch})")
    g.add_argument("--protocol", choices=("window", "sequence"), default="window",
                   help="window: the uniform protocol; sequence: RoNIN's per-frame LSTM/TCN training (400/100 windows)")
    g.add_argument("--loss", choices=("mse", "nll"), default="mse",
                   help="mse (the uniform protocol) or nll (TLIO's Gaussian NLL; tlio, rnin)")
    g.add_argument("--nll-warmup-epochs", type=int, default=0, help="with --loss nll: MSE epochs first")
    g.add_argument("--val-windows", type=int, default=None, help="validate on this many evenly spaced windows (default: all)")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--device", default="auto", help="auto (CUDA when present), cpu or cuda")
    w = p.add_argument_group("windows")
    w.add_argument("--window", type=int, default=200, help="samples per window (default: 200)")
    w.add_argument("--stride", type=int, default=10, help="frames between windows (default: 10)")
    w.add_argument("--target-dim", type=int, choices=(2, 3), default=2, help="2-D or 3-D velocity target")
    w.add_argument("--remove-gravity", action="store_true", help="subtract g from world-frame acc (the w/o gravity ablation)")
    p.add_argument("--out", type=Path, help="run folder (default: sessions/<time>-<model>)")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def _experiment(args: argparse.Namespace, data: str, synthetic=None):
    from ckanio import ExperimentConfig, SyntheticSpec, TrainConfig, WindowConfig

    return ExperimentConfig(
        data=data, model=args.model, model_args=_model_args(args.model_arg),
        windows=WindowConfig(args.window, args.stride, args.target_dim, args.remove_gravity),
        train=TrainConfig(epochs=args.epochs, batch_size=args.batch_size, lr=args.lr, patience=args.patience,
                          windows_per_epoch=args.windows_per_epoch, val_windows=args.val_windows, loss=args.loss, protocol=args.protocol,
                          nll_warmup_epochs=args.nll_warmup_epochs, seed=args.seed, device=args.device),
        split_seed=args.seed, synthetic=synthetic or SyntheticSpec())


def _run_dir(args: argparse.Namespace) -> Path:
    return args.out or DEFAULT_SESSIONS / f"{time.strftime('%Y%m%d-%H%M%S')}-{args.model}"


def cmd_demo(args: argparse.Namespace) -> int:
    from ckanio import SyntheticSpec, run_experiment
    from workbench.tables import format_run

    synthetic = SyntheticSpec(n_sequences=args.sequences, seed=0, duration_s=120.0)
    cfg = _experiment(args, f"synthetic:{args.data_dir}", synthetic)
    run = _run_dir(args)
    t0 = time.monotonic()
    run_experiment(cfg, run, resume=args.resume, quiet=args.quiet)
    print(format_run(run))
    print(f"\nrun folder: {run}   wall time: {time.monotonic() - t0:.0f} s")
    if not args.no_view:
        return serve_viser([run], args.host, args.port)
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from ckanio import run_experiment
    from workbench.tables import format_run

    if args.resume and not args.out:
        raise SystemExit("error: --resume needs --out RUN (the run folder to continue)")
    from ckanio import distributed

    run = _run_dir(args)
    run_experiment(_experiment(args, args.data), run, resume=args.resume, quiet=args.quiet)
    if not distributed.is_main():  # under torchrun rank 0 reports
        return 0
    print(format_run(run))
    print(f"\nrun folder: {run}")
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    from ckanio import evaluate_run
    from workbench.tables import format_run

    evaluate_run(args.run, quiet=args.quiet, device=args.device)
    print(format_run(args.run))
    return 0


def cmd_data_synth(args: argparse.Namespace) -> int:
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.progress import Progress

    bar = Progress("generate synthetic", args.n, "seq", args.quiet)
    root = write_dataset(args.out, args.n, args.seed, SynthConfig(duration_s=args.duration),
                         lambda i, n: bar.update(i))
    print(f"wrote {args.n} sequences of {args.duration:g} s in the RoNIN layout to {root}")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from workbench.recording import write_recording

    out = args.out or (args.runs[0] / "recording.rrd" if len(args.runs) == 1 else Path("comparison.rrd"))
    t0 = time.monotonic()
    write_recording(args.runs, out, quiet=args.quiet)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {time.monotonic() - t0:.1f} s); "
          f"view it with: workbench view {out} --rerun")
    return 0


def _recording_for(target: Path, quiet: bool) -> Path:
    """A .rrd as given, or RUN/recording.rrd (written first when missing or older than the run)."""
    if target.suffix == ".rrd":
        return target
    from workbench.recording import write_recording

    rrd = target / "recording.rrd"
    newest = max((p.stat().st_mtime for p in target.glob("*") if p.suffix in (".h5", ".csv", ".json", ".pt")), default=0)
    if not rrd.is_file() or rrd.stat().st_mtime < newest:
        write_recording([target], rrd, quiet=quiet)
    return rrd


def serve_viser(runs: list[Path], host: str, port: int) -> int:
    """The browser workbench; blocks until Ctrl-C."""
    from workbench.viewer.app import ViewerApp

    app = ViewerApp(runs, host=host, port=port)
    print(f"workbench for {', '.join(map(str, runs))}: {app.url}  "
          f"({len(app.data.labels)} model(s), {len(app.data.sequences)} sequences, loaded in {app.load_seconds:.1f} s; "
          f"Ctrl-C stops it)", flush=True)
    app.serve_forever()
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from workbench.rerun_viewer import RerunWebViewer, open_native

    if not (args.rerun or args.native):
        return serve_viser(args.runs, args.host, args.port)
    if len(args.runs) != 1:
        raise SystemExit("error: --rerun/--native take one run or .rrd (record several into one file first)")
    rrd = _recording_for(args.runs[0], args.quiet)
    if args.native:
        return open_native(rrd)
    with RerunWebViewer(rrd, host=args.host, web_port=args.port) as viewer:
        print(f"Rerun web viewer for {rrd}: {viewer.url}\n(Ctrl-C stops it)", flush=True)
        try:
            while viewer.proc and viewer.proc.poll() is None:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("stopping", file=sys.stderr)
    return 0


def cmd_data_inspect(args: argparse.Namespace) -> int:
    import pandas as pd

    from ckanio.data.summary import inspect_dataset

    rows = inspect_dataset(args.path)
    with pd.option_context("display.float_format", "{:.2f}".format, "display.width", 200, "display.max_colwidth", 120):
        print(pd.DataFrame(rows).set_index("sequence").to_string())
    bad = [r for r in rows if r["status"] != "ok"]
    return 2 if bad and len(bad) == len(rows) else 0


def cmd_data_convert(args: argparse.Namespace) -> int:
    from ckanio.data.dataset import load_dataset
    from ckanio.data.formats.canonical import write_canonical
    from ckanio.progress import Progress

    sequences = load_dataset(args.path)  # everything is validated before anything is written
    out = Path(args.to)
    bar = Progress("convert", len(sequences), "seq", args.quiet)
    for i, seq in enumerate(sequences):
        write_canonical(seq, out / seq.name)
        bar.update(i + 1)
    print(f"wrote {len(sequences)} sequences to {out} (read them back with --data ckanio:{out})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="workbench", description="Train, evaluate and inspect CKANIO inertial odometry runs.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="synthetic data -> train CKANIO -> evaluate, in about 4 minutes on 2 cores",
                       description="Generate (or reuse) the synthetic pedestrian dataset, train CKANIO briefly, "
                                   "evaluate it on held-out sequences and print the metrics.")
    _add_training_args(p, epochs=6, lr=1e-3, windows_per_epoch=20_000)
    p.add_argument("--data-dir", type=Path, default=DEFAULT_DATA, help=f"synthetic dataset cache (default: {DEFAULT_DATA})")
    p.add_argument("--sequences", type=int, default=30, help="synthetic sequences of 120 s (default: 30)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--no-view", action="store_true", help="do not serve the browser workbench at the end")
    p.add_argument("--host", default="127.0.0.1", help="viewer bind address (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=0, help="viewer port (default: 0 = a free port)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("train", help="train and evaluate one model on a dataset",
                       description="Train a registered model with the paper's protocol (Adam, lr 1e-4, batch 512, "
                                   "up to 100 epochs, best on validation) and evaluate it on the test split.")
    p.add_argument("--data", required=True, metavar="KIND:PATH", help="dataset, e.g. ronin:/data/ronin or synthetic:DIR")
    _add_training_args(p, epochs=100, lr=1e-4, windows_per_epoch=None)
    p.add_argument("--resume", action="store_true", help="continue the killed run in --out")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("eval", help="re-evaluate a run folder", description="Score a run's best checkpoint on its test split.")
    p.add_argument("run", type=Path, help="run folder (sessions/<run>)")
    p.add_argument("--device", default="auto")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_eval)

    p = sub.add_parser("record", help="write a Rerun recording (.rrd) of one run or a comparison of several",
                       description="Log trajectories, errors, PDE, velocities, IMU input, metrics, Chebyshev "
                                   "activation shapes and EKSA maps of the runs' test sequences into ONE .rrd file.")
    p.add_argument("runs", type=Path, nargs="+", help="run folders; several give one comparison recording")
    p.add_argument("--out", type=Path, help="output .rrd (default: RUN/recording.rrd, or comparison.rrd for several)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser("view", help="open runs in the browser workbench (or Rerun)",
                       description="Serve the browser workbench (Viser) for one or several runs, or a folder of runs, "
                                   "side by side; or the run's Rerun recording (--rerun / --native).")
    p.add_argument("runs", type=Path, nargs="+", help="run folders, a folder of runs, or (with --rerun) a .rrd file")
    p.add_argument("--rerun", action="store_true", help="serve the Rerun web viewer and print its URL")
    p.add_argument("--native", action="store_true", help="open the Rerun desktop viewer (needs a display)")
    p.add_argument("--host", default="127.0.0.1", help="bind address (default: 127.0.0.1)")
    p.add_argument("--port", type=int, default=0, help="web port (default: 0 = a free port)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_view)

    p = sub.add_parser("data", help="dataset tools")
    dsub = p.add_subparsers(dest="data_command", required=True)
    s = dsub.add_parser("synth", help="write the synthetic pedestrian dataset in the RoNIN layout")
    s.add_argument("--out", type=Path, required=True, help="dataset root to write")
    s.add_argument("--n", type=int, default=30, help="number of sequences (default: 30)")
    s.add_argument("--duration", type=float, default=120.0, help="seconds per sequence (default: 120)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_data_synth)
    s = dsub.add_parser("inspect", help="per sequence: format, rate, duration, samples, gaps, path length, speeds")
    s.add_argument("path", help="dataset, KIND:PATH or a bare PATH (layout auto-detected)")
    s.set_defaults(func=cmd_data_inspect)
    s = dsub.add_parser("convert", help="write a dataset in ckanio's canonical HDF5 layout")
    s.add_argument("path", help="dataset, KIND:PATH or a bare PATH")
    s.add_argument("--to", type=Path, required=True, help="output dataset root")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=cmd_data_convert)
    from workbench.cli_matrix import add_matrix_commands
    add_matrix_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from ckanio.errors import CkanioError

    try:
        return args.func(args)
    except CkanioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
