"""The commands whose options are generated from the config dataclasses (tyro): train, demo,
reproduce. Each setting is declared once, in ckanio's dataclasses (ExperimentConfig, WindowConfig,
TrainConfig, SyntheticSpec) or, for what only the command has (--out, --resume, --jobs ...), in the
command's own dataclass below; field docstrings become the help, defaults are read from the
dataclasses, and ``--preset NAME`` (ckanio/presets.py) starts from a named set of overrides.

Nested settings are flat on the command line (``--epochs``, ``--window``), except the demo's
synthetic walks (``--synthetic.n-sequences``), whose ``seed`` would clash with the training seed.
Errors are one line (``error: workbench train: ...``), exit code 2.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Literal

import tyro

from ckanio.config import ExperimentConfig
from ckanio.data.synthetic.generate import SyntheticSpec
from ckanio.data.windows import WindowConfig
from ckanio.errors import UsageError
from ckanio.launch import LaunchConfig
from ckanio.presets import PRESETS, train_preset
from ckanio.train import TrainConfig

Preset = Literal[tuple(PRESETS)]  # type: ignore[valid-type]
Flat = tyro.conf.OmitArgPrefixes
DEFAULT_SESSIONS = Path("sessions")


@dataclass
class TrainArgs:
    """Train a registered model with the paper's protocol (Adam, lr 1e-4, batch 512, up to 100 epochs, best on
    validation) and evaluate it on the test split. Under torchrun the same command trains across processes."""
    experiment: Annotated[ExperimentConfig, Flat] = field(default_factory=ExperimentConfig)
    preset: Preset = "paper"
    """Start from a named set of training settings (paper, reduced, standard, demo); options given here override it."""
    out: Path | None = None
    """Run folder; None: sessions/<time>-<model>."""
    resume: bool = False
    """Continue the killed run in --out (with the run's own settings)."""
    live: bool = False
    """Stream losses, learning rate, activation curves and a validation walk's trajectory to the Rerun web viewer
    (served on 127.0.0.1, URL printed) while training."""
    connect: str | None = None
    """With --live: stream to this running Rerun viewer instead (e.g. rerun+http://127.0.0.1:9876/proxy)."""
    quiet: bool = False
    """No progress output."""


@dataclass
class DemoArgs:
    """Generate (or reuse) synthetic pedestrian walks under sessions/_data/, train CKANIO briefly, evaluate it on
    held-out walks, print the metrics and open the browser workbench."""
    experiment: Annotated[ExperimentConfig, Flat] = field(default_factory=ExperimentConfig)
    synthetic: SyntheticSpec = field(default_factory=SyntheticSpec)
    preset: Preset = "demo"
    """Start from a named set of training settings (paper, reduced, standard, demo); options given here override it."""
    out: Path | None = None
    """Run folder; None: sessions/<time>-<model>."""
    resume: bool = False
    """Continue the run in --out."""
    quiet: bool = False
    """No progress output."""
    view: bool = True
    """Serve the browser workbench on the run at the end (--no-view: print the metrics and exit)."""
    host: str = "127.0.0.1"
    """Viewer bind address."""
    port: int = 0
    """Viewer port (0: a free port)."""


@dataclass
class ReproduceArgs:
    """Train and evaluate every method x dataset cell of Table 1 (default: the synthetic benchmark) under one
    protocol, into DIR/<dataset>/<method>/. Rerun the same command to resume: finished cells are skipped."""
    out: Path
    """Matrix folder."""
    data: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """Dataset column KIND:PATH, once per column; none: the synthetic benchmark."""
    methods: tuple[str, ...] = ()
    """Registry names, space- or comma-separated (none: every comparison and ablation model of the registry)."""
    benchmark: Literal["v1", "v2"] = "v2"
    """Without --data: the synthetic benchmark (ckanio/matrix.py). v2: synth-mixed, 100 walks (10 test walks), and
    synth-unseen (test walks of a placement and speed band never seen in training); v1: the earlier 4 small columns."""
    gravity_ablation: str | None = None
    """Add this column's w/o-gravity column (the synthetic benchmark's default: synth-mixed)."""
    gravity_column: bool = True
    """Add the w/o-gravity column (--no-gravity-column: none)."""
    original_protocols: bool = False
    """Where an original trained differently (registry metadata): RoNIN LSTM/TCN sequence to sequence, TLIO and RNIN
    with their Gaussian NLL; off, every method trains under the uniform protocol."""
    train: Annotated[TrainConfig, Flat] = field(default_factory=TrainConfig)
    windows: Annotated[WindowConfig, Flat] = field(default_factory=WindowConfig)
    split_seed: int = 0
    """Seed of every column's train/val/test split (keep it to compare training seeds)."""
    preset: Preset = "paper"
    """Start from a named set of training settings (paper, reduced, standard, demo); options given here override it."""
    jobs: int = 1
    """Cells in parallel worker processes (the local launcher)."""
    launch: Annotated[LaunchConfig, Flat] = field(default_factory=LaunchConfig)
    status: bool = False
    """Print each cell's state (finished, running with its epoch, queued, failed with its error) and submit nothing."""
    quiet: bool = False
    """No progress output."""


COMMANDS = {"train": TrainArgs, "demo": DemoArgs, "reproduce": ReproduceArgs}
HELP = {"train": "train and evaluate one model on a dataset",
        "demo": "synthetic walks -> train CKANIO -> evaluate, in 4-6 minutes on 2 cores",
        "reproduce": "train and evaluate every method x dataset cell (Table 1's matrix)"}


def _preset_from(argv: list[str], fallback: str) -> str:
    for i, a in enumerate(argv):
        if a == "--preset" and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith("--preset="):
            return a.split("=", 1)[1]
    return fallback


def defaults(command: str, preset: str | None = None):
    """The command's default instance under ``preset`` (the dataclass defaults + the preset's overrides)."""
    cls = COMMANDS[command]
    base = cls(out=tyro.MISSING) if cls is ReproduceArgs else cls()
    name = preset or base.preset
    train = train_preset(name)
    if cls is ReproduceArgs:
        return replace(base, preset=name, train=train)
    return replace(base, preset=name, experiment=replace(base.experiment, train=train))


def _one_line(text: str) -> str:
    """tyro's boxed error as one line."""
    rows = []
    for line in text.splitlines():
        line = line.strip().strip("│╭╮╰╯─").strip()
        if not line:
            continue
        if set(line) <= set("─ "):
            break  # tyro's separator: the rest is help text
        rows.append(re.sub(r"\s+", " ", line))
    if len(rows) > 1:  # the box's title ("Value error", "Required options"): the rows say it again
        rows = rows[1:]
    return " ".join(rows) or "bad arguments"


def _json_values(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        try:
            out[k] = json.loads(v) if isinstance(v, str) else v
        except json.JSONDecodeError:
            out[k] = v
    return out


def parse(command: str, argv: list[str]):
    """Parse ``workbench COMMAND ARGV`` into the command's dataclass; one-line errors (UsageError)."""
    cls = COMMANDS[command]
    if cls is ReproduceArgs and argv and not argv[0].startswith("-"):  # workbench reproduce DIR ...
        argv = ["--out", *argv]
    preset = _preset_from(argv, cls.preset if cls is not ReproduceArgs else "paper")
    if preset not in PRESETS:
        raise UsageError(f"workbench {command}: unknown --preset {preset!r}; choose from {', '.join(PRESETS)}")
    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            args = tyro.cli(cls, args=argv, default=defaults(command, preset), prog=f"workbench {command}")
    except SystemExit as e:
        if e.code in (0, None):  # --help
            raise
        raise UsageError(f"workbench {command}: {_one_line(err.getvalue())} (see workbench {command} --help)") from None
    if hasattr(args, "experiment"):
        args = replace(args, experiment=replace(args.experiment, model_args=_json_values(args.experiment.model_args)))
    return args


def run_dir(out: Path | None, model: str) -> Path:
    import time
    return out or DEFAULT_SESSIONS / f"{time.strftime('%Y%m%d-%H%M%S')}-{model}"


def cmd_train(args: TrainArgs) -> int:
    from ckanio import distributed, run_experiment
    from workbench.tables import format_run

    if args.resume and not args.out:
        raise UsageError("--resume needs --out RUN (the run folder to continue)")
    run = run_dir(args.out, args.experiment.model)
    if args.connect and not args.live:
        raise UsageError("--connect needs --live (it names where the live stream goes)")
    live = None
    if args.live:
        from workbench.live import LiveStream
        live = LiveStream(connect=args.connect)
    try:
        run_experiment(args.experiment, run, resume=args.resume, quiet=args.quiet, observer=live)
    finally:
        if live is not None:
            live.close()
    if not distributed.is_main():  # under torchrun rank 0 reports
        return 0
    print(format_run(run))
    print(f"\nrun folder: {run}")
    return 0


def cmd_demo(args: DemoArgs) -> int:
    """The explicit generation step into a folder the project owns, then an ordinary run."""
    import time

    from ckanio import run_experiment
    from ckanio.data.dataset import DataSpec
    from ckanio.data.synthetic.generate import SynthConfig, check_target, write_dataset
    from ckanio.plan import check_request
    from ckanio.progress import Progress
    from workbench.cli import serve_viser
    from workbench.tables import format_run

    cfg = args.experiment
    if cfg.data == ExperimentConfig.data:  # the default: a cache folder named after the walks it holds
        cfg = replace(cfg, data=f"synthetic:{DEFAULT_SESSIONS / '_data' / args.synthetic.folder_name()}")
    spec = DataSpec.parse(cfg.data)
    if spec.kind != "synthetic":
        raise UsageError(f"workbench demo trains on synthetic walks; --data {cfg.data} is not synthetic:PATH "
                         "(use workbench train for other data)")
    run = run_dir(args.out, cfg.model)
    s = args.synthetic
    synth = SynthConfig(duration_s=s.duration_s)
    check_request(cfg, run, args.resume)  # settings, model, output folder: before the walks are written
    check_target(Path(spec.path), s.n_sequences, s.seed, synth)
    t0 = time.monotonic()
    bar = Progress("generate synthetic", s.n_sequences, "seq", args.quiet)
    write_dataset(spec.path, s.n_sequences, s.seed, synth, lambda i, n: bar.update(i))
    run_experiment(cfg, run, resume=args.resume, quiet=args.quiet)
    print(format_run(run))
    print(f"\nrun folder: {run}   wall time: {time.monotonic() - t0:.0f} s")
    if args.view:
        return serve_viser([run], args.host, args.port)
    return 0
