"""Commands on one trained run (or a few): ``eval``, ``record``, ``view``, ``export``, ``infer``."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import tyro

from ckanio.utils.errors import OutputError, UsageError
from workbench.cli.common import DEFAULT_SESSIONS, serve_viser

Backend = str  # auto, torch, compiled, onnxruntime, onnxruntime-int8: checked by ckanio.deploy.backends with one clear line


@dataclass
class EvalArgs:
    """Score a run's best checkpoint on its test split (or --data) into a new folder RUN/evaluations/<backend>__<data>/;
    what training wrote (the metrics compare, table, the viewer and analyze read) is never changed."""
    run: tyro.conf.Positional[Annotated[Path, tyro.conf.arg(metavar="RUN")]]
    """Run folder (sessions/<run>)."""
    data: str | None = None
    """Read the test walks from here, KIND:PATH (a dataset that moved since training)."""
    backend: Backend = "auto"
    """auto (compiled for long test sets when a compiler is present), torch, compiled, onnxruntime,
    onnxruntime-int8 (both after `export --format onnx`; int8 is not exact: this is how to measure its ATE change)."""
    device: str = "auto"
    """auto, cpu or cuda."""
    heading_fusion: float | Literal["walk", "live", "grip", "live-grip"] | None = None
    """Score the model's speeds along the phone's own heading, turned by the hold its directions give over this many
    seconds, by one hold for each walk ("walk") or grip ("grip"), by the live hold ("live") or the live hold per grip
    ("live-grip"; as `infer --heading-fusion`, ckanio/eval/heading_fusion.py); the folder's name ends in
    __fusion<T>s or __fusion<word>."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio import evaluate_run
        from workbench.reports.tables import format_run

        summary = evaluate_run(self.run, quiet=self.quiet, device=self.device, data=self.data, backend=self.backend,
                               heading_fusion_s=self.heading_fusion)
        out = Path(summary["written_to"])
        print(format_run(out))
        print(f"\nwrote {out} (backend {summary['backend']}; the run's own evaluation is unchanged)")
        return 0


def check_rrd_target(path: Path) -> None:
    """A recording may replace only a recording (Rerun's RRF magic), never another file or a folder."""
    if path.suffix != ".rrd":
        raise OutputError(path, "a recording's file name must end in .rrd")
    if path.is_dir():
        raise OutputError(path, "is a folder, not a Rerun recording; nothing was written")
    if path.exists():
        with open(path, "rb") as f:
            if f.read(3) != b"RRF":
                raise OutputError(path, "exists and is not a Rerun recording; nothing was written")


@dataclass
class RecordArgs:
    """Log trajectories, errors, PDE, velocities, IMU input, metrics, Chebyshev activation shapes and EKSA maps of
    the runs' test sequences into ONE Rerun recording (.rrd): of one run, or a comparison of several."""
    at_least_one: ClassVar[str] = "runs"
    runs: tyro.conf.Positional[Annotated[tuple[Path, ...], tyro.conf.arg(metavar="RUN [RUN ...]")]]
    """Run folders; several give one comparison recording."""
    out: Path | None = None
    """Output .rrd (default: RUN/recording.rrd, or comparison.rrd for several)."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from workbench.rerun.recording import write_recording

        out = self.out or (self.runs[0] / "recording.rrd" if len(self.runs) == 1 else Path("comparison.rrd"))
        check_rrd_target(out)
        t0 = time.monotonic()
        write_recording(list(self.runs), out, quiet=self.quiet)
        print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {time.monotonic() - t0:.1f} s); "
              f"view it with: workbench view {out} --rerun")
        return 0


def recording_for(target: Path, quiet: bool) -> Path:
    """A .rrd as given, or RUN/recording.rrd (written first when missing or older than the run)."""
    if target.suffix == ".rrd":
        return target
    from workbench.rerun.recording import write_recording

    rrd = target / "recording.rrd"
    newest = max((p.stat().st_mtime for p in target.glob("*") if p.suffix in (".h5", ".csv", ".json", ".pt")), default=0)
    if not rrd.is_file() or rrd.stat().st_mtime < newest:
        write_recording([target], rrd, quiet=quiet)
    return rrd


@dataclass
class ViewArgs:
    """Serve the browser workbench (Viser) for one or several runs, or a folder of runs, side by side; or the run's
    Rerun recording (--rerun / --native)."""
    at_least_one: ClassVar[str] = "runs"
    runs: tyro.conf.Positional[Annotated[tuple[Path, ...], tyro.conf.arg(metavar="RUN [RUN ...]")]]
    """Run folders, a folder of runs, or (with --rerun) a .rrd file."""
    rerun: bool = False
    """Serve the Rerun web viewer and print its URL."""
    native: bool = False
    """Open the Rerun desktop viewer (needs a display)."""
    host: str = "127.0.0.1"
    """Bind address."""
    port: int = 0
    """Web port (0: a free port)."""
    evaluation: str | None = None
    """Show every run's RUN/evaluations/NAME/ (`workbench eval`, e.g. onnxruntime__test-split) instead of the
    evaluation training wrote. Mixing int8 with exact backends is refused."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        import sys

        from workbench.rerun.web_viewer import RerunWebViewer, open_native
        from workbench.shutdown import Shutdown

        if not (self.rerun or self.native):
            return serve_viser(list(self.runs), self.host, self.port, self.evaluation)
        if self.evaluation:
            raise UsageError("--evaluation is shown by the browser workbench; --rerun/--native show the run's own "
                             "recording (of the evaluation training wrote)")
        if len(self.runs) != 1:
            raise UsageError("--rerun/--native take one run or .rrd (record several into one file first)")
        rrd = recording_for(self.runs[0], self.quiet)
        if self.native:
            return open_native(rrd)
        viewer = RerunWebViewer(rrd, host=self.host, web_port=self.port)
        try:
            viewer.start()
            print(f"Rerun web viewer for {rrd}: {viewer.url}\n(Ctrl-C stops it)", flush=True)
            while viewer.running():
                time.sleep(0.5)
        except (KeyboardInterrupt, Shutdown) as e:
            print(f"stopping ({'Ctrl-C' if isinstance(e, KeyboardInterrupt) else e})", file=sys.stderr)
        finally:
            viewer.stop()
        return 0


@dataclass
class ExportArgs:
    """Write a run's trajectories as TUM files (and CSV) for evo, or its model as ONNX."""
    run: tyro.conf.Positional[Annotated[Path, tyro.conf.arg(metavar="RUN")]]
    """Run folder."""
    format: Literal["tum", "csv", "all", "onnx"] = "all"
    """tum, csv, all (both) trajectories; onnx: the best model for ONNX Runtime (model.onnx, and its int8 form)."""
    out: Path | None = None
    """Output folder (default: RUN/export)."""

    def __call__(self) -> int:
        import json

        from ckanio.deploy.export import FORMATS, export_run

        out = self.out or self.run / "export"
        if self.format == "onnx":
            from ckanio.deploy.onnx_export import export_onnx

            files = export_onnx(self.run, out)
            meta = json.loads(files[-1].read_text())
            diff, q = meta["max_abs_difference_vs_torch"], meta["int8"]
            int8 = (f"{q['file']} (int8, {q['quantization'].split(' (')[0]}; not exact: max |difference| "
                    f"{q['max_abs_difference_vs_torch']:.2e}; --backend onnxruntime-int8)" if q["file"] else
                    f"no int8 file ({q['error']})")
            print(f"wrote {files[0]} (input 'imu' (batch, 6, window) world-frame IMU, standardisation inside; output "
                  f"'velocity' m/s; ONNX Runtime vs torch: max |difference| {diff:.2e}), {int8} and {files[-1].name}")
            return 0
        formats = FORMATS if self.format == "all" else (self.format,)
        files = export_run(self.run, out, formats)
        print(f"wrote {len(files)} files to {out} (TUM: timestamp tx ty tz qx qy qz qw; e.g. "
              f"evo_ape tum {files[0].name} {files[1].name if len(files) > 1 else ''})")
        return 0


@dataclass
class InferArgs:
    """Predict velocities and trajectories with RUN's best model: --data reads a dataset through the training
    readers and windows into a run-like folder (metrics where the data has ground truth); --stream reads a raw IMU
    CSV (t,gx,gy,gz,ax,ay,az,qw,qx,qy,qz) incrementally and writes the trajectory CSV, with bounded memory."""
    run: tyro.conf.Positional[Annotated[Path, tyro.conf.arg(metavar="RUN")]]
    """Run folder (trained)."""
    data: str | None = None
    """Dataset to predict, KIND:PATH (all of its sequences)."""
    stream: Path | None = None
    """Raw IMU CSV, read one row at a time."""
    backend: Backend = "auto"
    """auto, torch, compiled, onnxruntime, onnxruntime-int8 (both after `export --format onnx`; int8 is not exact)."""
    out: Path | None = None
    """Output folder (--data) or CSV (--stream)."""
    heading_fusion: float | Literal["walk", "live", "grip", "live-grip"] | None = None
    """Walk the model's speeds along the phone's own heading, turned by the hold its directions give over this many
    seconds (ckanio/eval/heading_fusion.py; 15 is the documented choice; causal, so --stream runs it too), by
    one hold for each walk ("walk": a walk in one grip; not with --stream) or each grip ("grip": the walk cut where
    the phone's tilt jumps; not with --stream), by the live hold ("live": the hold of the walk so far, each
    position the walk so far turned by it; --stream runs it) or the live hold per grip ("live-grip": the live hold
    started again where the tilt jumps, seen 4 s late; ckanio/eval/grip_hold.py; --stream runs it). Off: the
    model's directions."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.deploy.infer import infer_dataset, infer_stream
        from ckanio.deploy.streaming import read_imu_csv
        from workbench.reports.tables import format_run

        if (self.data is None) == (self.stream is None):
            raise UsageError("workbench infer takes one of --data KIND:PATH (a dataset) or --stream FILE.csv (raw IMU)")
        if self.stream is not None:
            out = self.out or self.stream.with_name(self.stream.stem + "_trajectory.csv")
            n = infer_stream(self.run, read_imu_csv(self.stream), out, self.backend, self.quiet, where=str(self.stream),
                             heading_fusion_s=self.heading_fusion)
            print(f"wrote {n} window estimates (t, velocity, position from 0) to {out}")
            return 0
        out = self.out or DEFAULT_SESSIONS / f"{time.strftime('%Y%m%d-%H%M%S')}-infer-{self.run.name}"
        summary = infer_dataset(self.run, self.data, out, self.backend, self.quiet, self.heading_fusion)
        print(format_run(out))
        print(f"\nrun folder: {out} ({summary['backend']}, {summary['inference_seconds']:.1f} s); "
              f"open it with: workbench view {out}")
        return 0


@dataclass
class EnsembleArgs:
    """Build a seed ensemble from trained runs of one method (their configurations differ in the seed only), or read
    one run at --rotations K turns about gravity: a run folder whose model gives the members' mean velocity
    (ckanio/models/ensemble.py), scored on their test split, that infer, eval, export, view, record, analyze and
    compare read like any run."""
    runs: tyro.conf.Positional[Annotated[tuple[Path, ...], tyro.conf.arg(metavar="RUN [RUN ...]")]]
    """Trained run folders, seeds of one method (one with --rotations)."""
    out: Path | None = None
    """Output folder (new or empty); default sessions/<time>-ensemble-<first run's name>."""
    rotations: int = 1
    """Also read every window at this many turns about gravity, each velocity turned back, all averaged (frame
    averaging: the speed no longer depends on where in the world the walker heads; ckanio/models/ensemble.py).
    With 2 or more, one run is enough."""
    mirrors: bool = False
    """Also read every turn mirrored through a vertical plane (the gyro flipped as a pseudo-vector), so the speed
    cannot follow the sense of the turns either; one run is enough."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.engine.ensemble import build_ensemble
        from workbench.reports.tables import format_run

        out = self.out or DEFAULT_SESSIONS / f"{time.strftime('%Y%m%d-%H%M%S')}-ensemble-{self.runs[0].name}"
        from ckanio.models.ensemble import reading
        build_ensemble(list(self.runs), out, quiet=self.quiet, rotations=self.rotations, mirrors=self.mirrors)
        print(format_run(out))
        at = reading(self.rotations, self.mirrors)
        runs = f"{len(self.runs)} run" + ("s" if len(self.runs) > 1 else "")
        print(f"\nrun folder: {out} (a seed ensemble of {runs}{at}); on new walks: "
              f"workbench infer {out} --data KIND:PATH; open it with: workbench view {out}")
        return 0
