"""The matrix commands: ``reproduce`` (every method x dataset cell of Table 1; its options from the
config dataclasses), ``table`` (Table 1 of one or several matrix folders) and ``compare`` (methods
scored on the same test walks, with paired intervals).

    workbench reproduce --out DIR [--data KIND:PATH ...] [--methods m1 m2] [--preset reduced] [--jobs N]
    workbench table DIR [DIR ...] [--paper] [--out FOLDER]
    workbench compare PATH [PATH ...] [--baseline METHOD] [--label RUN=NAME ...] [--metric ate_m ...] [--json]
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, ClassVar, Literal

import tyro

from ckanio.config.train import TrainConfig
from ckanio.data.windows import WindowConfig
from ckanio.study.launch import LaunchConfig
from ckanio.study.tuning import TUNE_TIE
from ckanio.utils.errors import UsageError
from workbench.cli.parsing import json_values
from workbench.cli.common import Preset

Flat = tyro.conf.OmitArgPrefixes
PAPER_TABLE = Path(__file__).resolve().parents[2].parent / "shared" / "paper" / "table1.csv"


def _methods(names: tuple[str, ...]) -> list[str]:
    """--methods a b or a,b; none: the registry's comparison and ablation models."""
    from ckanio.models import list_models
    from ckanio.study.matrix import default_methods

    names = [m.strip() for n in names for m in n.split(",") if m.strip()]
    if not names:
        return default_methods()
    unknown = [m for m in names if m not in list_models()]
    if unknown:
        raise UsageError(f"unknown method(s) {', '.join(unknown)}; registered: {', '.join(list_models())}")
    return names


def cmd_status(out: Path) -> int:
    """``workbench reproduce DIR --status``: every cell's state; submits and writes nothing."""
    from ckanio.storage.run_folder import read_json
    from ckanio.study.launch import cell_status
    from ckanio.study.matrix import MatrixConfig
    from ckanio.utils.errors import RunError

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


@dataclass
class ReproduceArgs:
    """Train and evaluate every method x dataset cell of Table 1 (default: the synthetic benchmark) under one
    protocol, into DIR/<dataset>/<method>/. Rerun the same command to resume: finished cells are skipped."""
    dir: tyro.conf.Positional[Annotated[Path | None, tyro.conf.arg(metavar="DIR")]] = None
    """Matrix folder (the same as --out)."""
    out: Path | None = None
    """Matrix folder (required, here or as DIR)."""
    data: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """Dataset column KIND:PATH, once per column; none: the synthetic benchmark."""
    methods: tuple[str, ...] = ()
    """Registry names, space- or comma-separated (none: every comparison and ablation model of the registry)."""
    benchmark: Literal["v1", "v2", "v3"] = "v3"
    """Without --data: the synthetic benchmark (ckanio/study/matrix.py). v3: v2's columns in generator v2's world
    (calibrated against real phone walks); v2: synth-mixed, 100 walks (10 test walks), and synth-unseen (test walks of
    a placement and speed band never seen in training), generator v1; v1: the earlier 4 small columns."""
    gravity_ablation: str | None = None
    """Add this column's w/o-gravity column (the synthetic benchmark's default: synth-mixed)."""
    gravity_column: bool = False
    """Add the w/o-gravity column (off by default: under standardised input the per-channel mean removes a constant
    g, so the ablation measures only seed noise; it needs the as-published input treatment)."""
    original_protocols: bool = False
    """Where an original trained differently (registry metadata): RoNIN LSTM/TCN sequence to sequence, TLIO and RNIN
    with their Gaussian NLL; off, every method trains under the uniform protocol."""
    tune_lr: tuple[float, ...] = ()
    """Learning rates to choose from (e.g. 3e-4 1e-3 3e-3): per column and method, a run per LR on the training split,
    the one the tuning rule picks (lowest validation loss, ties to the smaller LR) recorded in DIR/matrix.json and
    used by the cell (ckanio/study/tuning.py).
    None given: every cell trains at --lr."""
    tune_epochs: int | None = None
    """Epochs of each tuning run (None: the cells' own --epochs)."""
    tune_from: Path | None = None
    """Use the LRs another matrix folder tuned (same columns and --tune-lr), e.g. seed 0's for every other seed."""
    tune_tie: float = TUNE_TIE
    """LRs whose validation losses lie within this fraction of the best are tied; ties go to the smallest LR; a
    diverged LR always loses (ckanio/study/tuning.py)."""
    train: Annotated[TrainConfig, Flat] = field(default_factory=TrainConfig)
    windows: Annotated[WindowConfig, Flat] = field(default_factory=WindowConfig)
    model_args: dict[str, str] = field(default_factory=dict)
    """Model arguments for every method, KEY VALUE pairs with JSON values (e.g. frame canonical frame_hidden 16: every
    model in the learned canonical frame); the methods are then named by them in tables and comparisons."""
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

    def __call__(self) -> int:
        from ckanio.study.launch import check_launch, launch
        from ckanio.study.matrix import (
            BENCHMARKS,
            MatrixConfig,
            data_columns,
            original_protocols,
            run_matrix,
            synthetic_columns,
        )
        from workbench.reports.table1 import write_tables

        if self.out is None and self.dir is None:
            raise UsageError("workbench reproduce: give the matrix folder (--out DIR, or DIR)")
        if self.out is not None and self.dir is not None and self.out != self.dir:
            raise UsageError(f"workbench reproduce: two matrix folders ({self.dir} and --out {self.out}); give one")
        self.out = self.out or self.dir
        if self.status:
            return cmd_status(self.out)
        check_launch(self.launch)  # a launcher that cannot start: refused before anything is written
        methods = _methods(self.methods)
        if self.gravity_column and self.train.input_treatment == "standardised":
            raise UsageError("--gravity-column under --input-treatment standardised measures only seed noise (the "
                             "per-channel mean removes a constant g); add --input-treatment as-published")
        if self.gravity_ablation and not self.gravity_column:
            raise UsageError("--gravity-ablation names the column of a w/o-gravity ablation: add --gravity-column")
        if self.data:
            columns = data_columns(list(self.data), self.gravity_ablation if self.gravity_column else None)
            synthetic = []
        else:
            gravity = (self.gravity_ablation or "synth-mixed") if self.gravity_column else None
            bench = BENCHMARKS[self.benchmark]
            columns, synthetic = synthetic_columns(self.out, bench, gravity), list(bench)
        cfg = MatrixConfig(columns=columns, methods=methods, train=self.train, windows=self.windows,
                           split_seed=self.split_seed, synthetic=synthetic,
                           method_train=original_protocols(methods) if self.original_protocols else {},
                           tune_lr=sorted(float(x) for x in self.tune_lr), tune_epochs=self.tune_epochs,
                           tune_tie=self.tune_tie, tune_from=str(self.tune_from.resolve()) if self.tune_from else None,
                           model_args=json_values(self.model_args))
        if not 0 <= self.tune_tie < 1:
            raise UsageError(f"--tune-tie must lie in [0, 1), got {self.tune_tie!r}")
        if any(x <= 0 for x in cfg.tune_lr) or (self.tune_epochs is not None and self.tune_epochs < 1):
            raise UsageError("--tune-lr takes positive learning rates and --tune-epochs a positive count")
        if self.tune_from and not self.tune_lr:
            raise UsageError("--tune-from needs the --tune-lr grid it was tuned over")
        if self.launch.launcher != "local":
            result = launch(cfg, self.out, self.launch, quiet=self.quiet)
            if result["failed"]:
                print(f"matrix: {len(result['failed'])} cell(s) failed:\n  " + "\n  ".join(result["failed"]))
                print(f"rerun the same command to resubmit them; `workbench reproduce {self.out} --status` shows each cell")
                return 1
            if self.launch.launcher == "slurm" and (result["submitted"] or result["in_flight"]):
                print(f"matrix: {result['submitted']} cell(s) submitted, {result['skipped']} finished or in flight; "
                      f"`workbench reproduce {self.out} --status` follows them; rerun this command once they are done "
                      "(it resubmits failed cells and writes the tables)")
                return 0
            timing = {"ran": result["submitted"], "skipped": result["skipped"], "wall_seconds": result["wall_seconds"],
                      "jobs": f"{self.launch.array_parallelism} submitit-local"}
        else:
            timing = run_matrix(cfg, self.out, jobs=self.jobs, quiet=self.quiet)
        paths = write_tables(self.out / "table", self.out)
        print(paths["md"].read_text())
        print(f"matrix: {timing['ran']} cell(s) run, {timing['skipped']} already done, {timing['wall_seconds'] / 60:.1f} min "
              f"wall in {timing['jobs']} process(es); tables in {self.out / 'table'}")
        return 0


@dataclass
class TableArgs:
    """Render matrix folders (from `workbench reproduce`) in Table 1's layout: Markdown, CSV, LaTeX, HTML (+ plotly
    bars). Several folders (runs of `reproduce --seed N`) are averaged, min/max kept."""
    at_least_one: ClassVar[str] = "dirs"
    dirs: tyro.conf.Positional[Annotated[tuple[Path, ...], tyro.conf.arg(metavar="DIR [DIR ...]")]]
    """Matrix folders."""
    paper: bool = False
    """Also the paper's reported numbers (from --paper-csv)."""
    paper_csv: Path = PAPER_TABLE
    """The paper's Table 1 as CSV, for --paper."""
    out: Path | None = None
    """Output folder (default: DIR/table)."""
    ci: bool = False
    """Print each cell as mean ± half-width of its 95 % interval."""
    evaluation: str | None = None
    """Tabulate every cell's RUN/evaluations/NAME/ (`workbench eval`, e.g. onnxruntime__test-split) instead of the
    evaluation training wrote (default output then DIR/table__NAME). Mixing int8 with exact backends is refused."""

    def __call__(self) -> int:
        from ckanio.storage.ownership import check_output_dir
        from workbench.reports.table1 import write_tables

        out = self.out or self.dirs[0] / (f"table__{self.evaluation}" if self.evaluation else "table")
        check_output_dir(out, "table")
        paths = write_tables(out, list(self.dirs), self.paper_csv if self.paper else None, show_ci=self.ci,
                             evaluation=self.evaluation)
        print(paths["md"].read_text())
        print("wrote " + ", ".join(str(p) for p in paths.values()))
        return 0


@dataclass
class CompareArgs:
    """Compare methods scored on the same test walks: run folders or matrix folders (one per training seed). A
    method is a configuration: runs that differ only in their seed are its seeds; runs of one model that differ in
    a setting are two methods, named by what differs (e.g. "ckanio (lr=0.0003)"), or by --label. For each method,
    column and metric: the ratio of mean errors to the baseline's, its paired 95 % interval (walks crossed with
    seeds; ckanio/study/stats.py), and win/tie/loss (a tie: the interval holds 1; "undecided" with fewer than 3
    seeds). Runs scored on different test walks are refused. A folder against itself is 1 [1, 1]."""
    at_least_one: ClassVar[str] = "paths"
    paths: tyro.conf.Positional[Annotated[tuple[Path, ...], tyro.conf.arg(metavar="PATH [PATH ...]")]]
    """Run folders, or matrix folders."""
    baseline: str | None = None
    """The baseline: a method as printed, or a model name with one configuration (default: the first found)."""
    evaluation: str | None = None
    """Compare every run's RUN/evaluations/NAME/ (`workbench eval`: e.g. onnxruntime-int8__test-split) instead of the
    evaluation training wrote. Mixing int8 with exact backends is refused."""
    label: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """RUN=NAME: name the method of this run (or matrix) folder; runs given one NAME are seeds of one method."""
    interval: Literal["t", "bootstrap"] = "t"
    """t: t interval on the log ratio, walks and seeds crossed (covers >= 93 % at 3+ seeds); bootstrap: the
    crossed bootstrap (under-covers with few seeds; benchmarks/interval_coverage.py)."""
    metric: Annotated[tuple[str, ...], tyro.conf.UseAppendAction] = ()
    """ate_m, rte_m, pde, ate_euclid_m, rte_euclid_m (repeatable; none: ate_m and rte_m)."""
    boot: int = 2000
    """Bootstrap resamples."""
    per_walk: bool = False
    """Also each test walk on its own: its ratio of seed means, an interval over the seeds alone (what the method
    gives on THIS walk, not on a new one) and whether the method wins on every walk (ckanio/study/per_walk.py)."""
    fixed_baseline: bool = False
    """The baseline has no training seed (a closed form: PDR with its K fitted in closed form, standing still): its
    one run stands for every seed of each method, so the verdict needs the methods' seeds only."""
    standing_still: bool = False
    """The baseline is standing still: each walk's first true position held (from the first run's predictions.h5),
    the error any estimate must beat; a fixed baseline (no seed). Not with --baseline."""
    json: bool = False
    """JSON: method, baseline, column, metric, ratio, ci_low, ci_high, n_walks, n_seeds, ..."""

    def __call__(self) -> int:
        from ckanio.study.comparison import (
            compare,
            format_results,
            parse_labels,
            to_json,
        )

        results = compare(list(self.paths), self.baseline, tuple(self.metric or ("ate_m", "rte_m")), n_boot=self.boot,
                          labels=parse_labels(self.label), interval=self.interval, evaluation=self.evaluation,
                          per_walk=self.per_walk, fixed_baseline=self.fixed_baseline,
                          standing_still=self.standing_still)
        print(to_json(results) if self.json else format_results(results))
        return 0
