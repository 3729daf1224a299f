"""``workbench``: train, evaluate and inspect CKANIO runs.

    workbench demo [--out DIR] [--no-view]      synthetic data -> train CKANIO -> evaluate -> table
    workbench train --data KIND:PATH [...]      one training run into sessions/<run>/
    workbench eval RUN [--data KIND:PATH]       re-score a run's best checkpoint on its test split
    workbench record RUN [RUN ...] [--out F]    Rerun recording of one run, or one comparison of several
    workbench view RUN [RUN ...]                the browser workbench (Viser) on 127.0.0.1
    workbench view RUN --rerun | --native       serve/open the Rerun recording instead
    workbench data synth --out DIR [...]        write the synthetic dataset (RoNIN layout)
    workbench reproduce --out DIR [...]         the method x dataset matrix behind Table 1
    workbench table DIR [--paper]               Table 1 of a matrix: Markdown, CSV, LaTeX, HTML
    workbench export RUN --format tum           trajectories for evo and other odometry tools
    torchrun --nproc_per_node N -m workbench train ...   training across processes

train, demo and reproduce take options generated from the config dataclasses (workbench/cli_config.py);
the others have no config and use argparse. Errors the user can fix (bad data, missing run, a bad
option) print one line and exit 2, with nothing written; Ctrl-C exits 130; SIGTERM/SIGHUP stop
servers cleanly (exit 0) and other work with 128 + the signal number. Heavy imports happen inside
the command that needs them.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

def cmd_eval(args: argparse.Namespace) -> int:
    from ckanio import evaluate_run
    from workbench.tables import format_run

    evaluate_run(args.run, quiet=args.quiet, device=args.device, data=args.data, backend=args.backend)
    print(format_run(args.run))
    return 0


def cmd_data_synth(args: argparse.Namespace) -> int:
    from ckanio.data.synthetic.generate import SynthConfig, check_target, write_dataset
    from ckanio.progress import Progress

    cfg = SynthConfig(duration_s=args.duration)
    if check_target(args.out, args.n, args.seed, cfg):
        print(f"{args.out} already holds these {args.n} sequences of {args.duration:g} s (nothing written)")
        return 0
    bar = Progress("generate synthetic", args.n, "seq", args.quiet)
    root = write_dataset(args.out, args.n, args.seed, cfg, lambda i, n: bar.update(i))
    print(f"wrote {args.n} sequences of {args.duration:g} s in the RoNIN layout to {root} "
          f"(train on it with --data synthetic:{root})")
    return 0


def cmd_record(args: argparse.Namespace) -> int:
    from workbench.recording import write_recording

    out = args.out or (args.runs[0] / "recording.rrd" if len(args.runs) == 1 else Path("comparison.rrd"))
    check_rrd_target(out)
    t0 = time.monotonic()
    write_recording(args.runs, out, quiet=args.quiet)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {time.monotonic() - t0:.1f} s); "
          f"view it with: workbench view {out} --rerun")
    return 0


def check_rrd_target(path: Path) -> None:
    """A recording may replace only a recording (Rerun's RRF magic), never another file."""
    from ckanio.errors import OutputError

    if path.suffix != ".rrd":
        raise OutputError(path, "a recording's file name must end in .rrd")
    if path.exists():
        with open(path, "rb") as f:
            if path.is_dir() or f.read(3) != b"RRF":
                raise OutputError(path, "exists and is not a Rerun recording; nothing was written")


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
    """The browser workbench; blocks until Ctrl-C, SIGTERM or SIGHUP, then frees the port (exit 0)."""
    from workbench.shutdown import Shutdown
    from workbench.viewer.app import ViewerApp

    app = ViewerApp(runs, host=host, port=port)
    try:
        print(f"workbench for {', '.join(map(str, runs))}: {app.url}  "
              f"({len(app.data.labels)} model(s), {len(app.data.sequences)} sequences, loaded in {app.load_seconds:.1f} s; "
              f"Ctrl-C stops it)", flush=True)
        app.serve_forever()
    except (KeyboardInterrupt, Shutdown):
        pass
    finally:
        app.stop()
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from ckanio.errors import UsageError
    from workbench.rerun_viewer import RerunWebViewer, open_native
    from workbench.shutdown import Shutdown

    if not (args.rerun or args.native):
        return serve_viser(args.runs, args.host, args.port)
    if len(args.runs) != 1:
        raise UsageError("--rerun/--native take one run or .rrd (record several into one file first)")
    rrd = _recording_for(args.runs[0], args.quiet)
    if args.native:
        return open_native(rrd)
    viewer = RerunWebViewer(rrd, host=args.host, web_port=args.port)
    try:
        viewer.start()
        print(f"Rerun web viewer for {rrd}: {viewer.url}\n(Ctrl-C stops it)", flush=True)
        while viewer.proc and viewer.proc.poll() is None:
            time.sleep(0.5)
    except (KeyboardInterrupt, Shutdown) as e:
        print(f"stopping ({'Ctrl-C' if isinstance(e, KeyboardInterrupt) else e})", file=sys.stderr)
    finally:
        viewer.stop()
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

    from ckanio.ownership import check_output_dir, claim_dir

    out = Path(args.to)
    check_output_dir(out, "dataset")
    sequences = load_dataset(args.path)  # everything is validated before anything is written
    claim_dir(out, "dataset")
    bar = Progress("convert", len(sequences), "seq", args.quiet)
    for i, seq in enumerate(sequences):
        write_canonical(seq, out / seq.name)
        bar.update(i + 1)
    print(f"wrote {len(sequences)} sequences to {out} (read them back with --data ckanio:{out})")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from ckanio.data.synthetic.generate import SyntheticSpec

    parser = argparse.ArgumentParser(prog="workbench", description="Train, evaluate and inspect CKANIO inertial odometry runs.")
    sub = parser.add_subparsers(dest="command", required=True)

    from workbench.cli_config import COMMANDS, HELP
    for name in COMMANDS:  # listed here; parsed from the config dataclasses (workbench/cli_config.py)
        sub.add_parser(name, help=HELP[name], add_help=False)

    p = sub.add_parser("eval", help="re-evaluate a run folder", description="Score a run's best checkpoint on its test split.")
    p.add_argument("run", type=Path, help="run folder (sessions/<run>)")
    p.add_argument("--data", metavar="KIND:PATH", help="read the test walks from here (a dataset that moved since training)")
    p.add_argument("--backend", default="auto", help="auto (compiled for long test sets when a compiler is present), "
                                                     "torch, compiled, onnxruntime (after `export --format onnx`)")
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
    s.add_argument("--out", type=Path, required=True, help="dataset root to write (absent or empty; an identical "
                                                            "dataset there is reused)")
    s.add_argument("--n", type=int, default=SyntheticSpec.n_sequences, help=f"number of sequences (default: {SyntheticSpec.n_sequences})")
    s.add_argument("--duration", type=float, default=SyntheticSpec.duration_s,
                   help=f"seconds per sequence (default: {SyntheticSpec.duration_s:g})")
    s.add_argument("--seed", type=int, default=SyntheticSpec.seed, help=f"generator seed (default: {SyntheticSpec.seed})")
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
    from workbench.cli_analyze import add_analyze_command
    add_analyze_command(sub)
    from workbench.cli_inspect import add_inspect_command
    add_inspect_command(sub)
    return parser


def _dispatch(argv: list[str]) -> int:
    from workbench import cli_config

    if argv and argv[0] in cli_config.COMMANDS:
        args = cli_config.parse(argv[0], argv[1:])
        if argv[0] == "reproduce":
            from workbench.cli_matrix import cmd_reproduce
            return cmd_reproduce(args)
        return {"train": cli_config.cmd_train, "demo": cli_config.cmd_demo}[argv[0]](args)
    args = build_parser().parse_args(argv)
    return args.func(args)


def main(argv: list[str] | None = None) -> int:
    from ckanio.errors import CkanioError
    from workbench.shutdown import Shutdown, install, restore

    previous = install()
    try:
        return _dispatch(sys.argv[1:] if argv is None else list(argv))
    except CkanioError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Shutdown as e:
        print(f"stopped by {e}", file=sys.stderr)
        return 128 + e.signum
    finally:
        restore(previous)


if __name__ == "__main__":
    sys.exit(main())
