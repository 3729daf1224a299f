"""``workbench``: train, evaluate and inspect CKANIO runs. One tyro app: every command is a small
dataclass (its fields are its options, their docstrings the help) whose ``__call__`` does the work.

    workbench demo [--out DIR] [--no-view]      synthetic data -> train CKANIO -> evaluate -> table
    workbench train --data KIND:PATH [...]      one training run into sessions/<run>/
    workbench eval RUN [--data KIND:PATH]       re-score a run's best checkpoint on its test split
    workbench record RUN [RUN ...] [--out F]    Rerun recording of one run, or one comparison of several
    workbench view RUN [RUN ...]                the browser workbench (Viser) on 127.0.0.1
    workbench view RUN --rerun | --native       serve/open the Rerun recording instead
    workbench data synth|inspect|convert        dataset tools
    workbench reproduce --out DIR [...]         the method x dataset matrix behind Table 1
    workbench table DIR [--paper]               Table 1 of a matrix: Markdown, CSV, LaTeX, HTML
    workbench compare PATH [PATH ...]           methods on the same test walks, paired intervals
    workbench export RUN --format tum|csv|onnx  trajectories for evo, or the model for ONNX Runtime
    workbench infer RUN --data|--stream ...     trajectories from new IMU data
    workbench ensemble RUN RUN ... --out DIR    a seed ensemble of trained runs, as a run folder
    workbench analyze RUN [RUN ...]             why runs drift (HTML report)
    workbench inspect RUN [--symbolic] [--prune]  inside the KAN
    torchrun --nproc_per_node N -m workbench train ...   training across processes

train, demo and reproduce take the options of ckanio's config dataclasses; ``--preset NAME``
(ckanio/config/presets.py) chooses their default instance. Errors the user can fix (bad data, missing
run, a bad option) print one line and exit 2, with nothing written; Ctrl-C exits 130; SIGTERM/SIGHUP
stop servers cleanly (exit 0) and other work with 128 + the signal number. Heavy imports happen
inside the command that needs them.
"""

from __future__ import annotations

import sys
from dataclasses import replace
from typing import Any

from ckanio.config.presets import train_preset
from workbench.cli import parsing
from workbench.cli.analyze import AnalyzeArgs
from workbench.cli.data import DataArgs
from workbench.cli.kan import InspectArgs
from workbench.cli.matrix import CompareArgs, ReproduceArgs, TableArgs
from workbench.cli.runs import EnsembleArgs, EvalArgs, ExportArgs, InferArgs, RecordArgs, ViewArgs
from workbench.cli.train import DemoArgs, TrainArgs

COMMANDS: dict[str, type] = {
    "demo": DemoArgs, "train": TrainArgs, "eval": EvalArgs, "record": RecordArgs, "view": ViewArgs, "data": DataArgs,
    "reproduce": ReproduceArgs, "table": TableArgs, "compare": CompareArgs, "export": ExportArgs, "infer": InferArgs,
    "analyze": AnalyzeArgs, "inspect": InspectArgs, "ensemble": EnsembleArgs,
}
PRESET_COMMANDS = ("train", "demo", "reproduce")
"""The commands generated from the config dataclasses, whose defaults a ``--preset`` chooses."""


def defaults(command: str, preset: str | None = None) -> Any:
    """The default instance of a preset command: the dataclass defaults plus the preset's deltas (on the command's own
    training settings: the demo's loss is its method's, ckanio/config/demo.py, under any preset's budget)."""
    cls = COMMANDS[command]
    base = cls()
    name = preset or base.preset
    parsing.check_preset(command, name)
    if cls is ReproduceArgs:
        return replace(base, preset=name, train=train_preset(name, base.train))
    return replace(base, preset=name, experiment=replace(base.experiment, train=train_preset(name, base.experiment.train)))


def parse_argv(argv: list[str]) -> Any:
    """``workbench ARGV`` -> the chosen command's dataclass (UsageError of one line on bad input)."""
    command = argv[0] if argv and argv[0] in PRESET_COMMANDS else None
    preset = parsing.preset_in(argv[1:]) if command else None
    app = parsing.app_type(COMMANDS, {c: (lambda c=c: defaults(c, preset if c == command else None))
                                      for c in PRESET_COMMANDS})
    args = parsing.parse_app(app, argv, COMMANDS)
    parsing.check_positionals(args, COMMANDS)
    if hasattr(args, "experiment"):
        args = replace(args, experiment=replace(args.experiment, model_args=parsing.json_values(args.experiment.model_args)))
    return args


def parse(command: str, argv: list[str]) -> Any:
    """``workbench COMMAND ARGV`` -> the command's dataclass."""
    return parse_argv([command, *argv])


def main(argv: list[str] | None = None) -> int:
    from ckanio.utils.errors import CkanioError
    from workbench.shutdown import Shutdown, install, restore

    if argv is None:  # the workbench process itself (not a call from Python): workbench/malloc.py
        from workbench.malloc import keep_freed_memory
        keep_freed_memory()
    previous = install()
    try:
        return parse_argv(sys.argv[1:] if argv is None else [str(a) for a in argv])()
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


__all__ = ["COMMANDS", "PRESET_COMMANDS", "defaults", "main", "parse", "parse_argv"]

if __name__ == "__main__":
    sys.exit(main())
