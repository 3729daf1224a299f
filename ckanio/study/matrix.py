"""The experiment matrix behind Table 1: every method x dataset cell, trained and evaluated
under one protocol, each into ``DIR/<dataset>/<method>/`` (an ordinary run folder).

    MatrixConfig -> cells (dataset column x method) -> run_experiment per cell -> DIR/...
    DIR/matrix.json  the settings, the columns and their data specs (checked on every rerun)

A column is a dataset spec plus ``remove_gravity``: the paper's gravity ablation is the same
data with g subtracted from the world-frame acceleration ("<name> (w/o gravity)"); as in the
paper it holds the comparison methods, not the component ablation (``ckanio-noeksa``).

Resumable: a cell with metrics.json is done and skipped; a cell with config.json continues from
its checkpoint_last.pt (or its first epoch); a cell folder without config.json is an attempt
that died before writing anything and is started again. Cells run in ``jobs`` worker processes
(torch threads split between them), the slowest methods first; each worker's progress goes to
DIR/_logs/<column>__<method>.log and the main process prints what every running cell is doing
once a minute.

Without data arguments the columns are the synthetic benchmark: synthetic pedestrian datasets
that differ in placement mix, speed range, noise and sequence length (``SYNTHETIC_BENCHMARK``).
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from ckanio.config.train import TrainConfig
from ckanio.data.dataset import DataSpec, sequence_folders
from ckanio.data.synthetic.generate import SynthConfig, check_target, write_dataset
from ckanio.data.windows import WindowConfig
from ckanio.models.registry import list_models, model_info
from ckanio.storage.atomic import atomic_write_json
from ckanio.storage.ownership import check_output_dir, claim_dir, is_owned
from ckanio.storage.run_folder import CONFIG, METRICS_JSON, read_json
from ckanio.study.pool import run_tasks
from ckanio.study.tuning import TUNE_TIE, choose, tune_dir, tune_tasks, tuned_from
from ckanio.utils.errors import CkanioError, RunError
from ckanio.utils.progress import log


def default_methods() -> list[str]:
    """Every registered model of Table 1's comparison and ablation blocks (the registry's metadata)."""
    return list_models("comparison") + list_models("ablation")


def is_ablation(method: str) -> bool:
    return method in list_models("ablation")


def original_protocols(methods: list[str]) -> dict[str, dict]:
    """Per-method TrainConfig overrides for how each original trained (registry metadata)."""
    return {m: dict(model_info(m).original_protocol) for m in methods if model_info(m).original_protocol}


@dataclass
class SyntheticDataset:
    """One synthetic benchmark column: how to generate it."""
    name: str
    what: str
    n_sequences: int
    duration_s: float
    seed: int
    config: dict = field(default_factory=dict)
    """SynthConfig overrides: motion / noise dicts, placements, placement_segment_s."""
    unseen: dict | None = None
    """{"n_sequences": n, "config": {...}}: n extra walks from conditions outside the training ranges,
    fixed as the test split (split.json), like RoNIN's unseen subjects."""

    def synth_config(self) -> SynthConfig:
        return SynthConfig.from_dict({"duration_s": self.duration_s, **self.config})

    def unseen_part(self) -> tuple[int, SynthConfig] | None:
        if not self.unseen:
            return None
        return self.unseen["n_sequences"], SynthConfig.from_dict({"duration_s": self.duration_s, **self.unseen["config"]})


_NOISY = {"gyro_noise_rad_s": 0.012, "gyro_bias_rad_s": 0.015, "acc_noise_m_s2": 0.12, "acc_bias_m_s2": 0.15,
          "yaw_drift_deg_min": 2.0, "yaw_walk_deg_sqrt_s": 0.06}
SYNTHETIC_BENCHMARK = [
    SyntheticDataset("synth-mixed", "all four placements changing every 15-45 s, 0.3-2 m/s, default sensor errors",
                     20, 60.0, 101),
    SyntheticDataset("synth-handheld", "handheld only, slow walking 0.3-1.2 m/s, default sensor errors",
                     20, 60.0, 202, {"placements": ["handheld"], "motion": {"speed_max_m_s": 1.2}}),
    SyntheticDataset("synth-noisy", "pocket/bag/swing, brisk 0.8-2 m/s, 3x sensor noise, bias and yaw drift, "
                     "longer walks", 16, 90.0, 303,
                     {"placements": ["pocket", "bag", "swing"], "motion": {"speed_min_m_s": 0.8}, "noise": _NOISY}),
]
SYNTHETIC_BENCHMARK_V2 = [
    SyntheticDataset("synth-mixed", "all four placements changing every 15-45 s, 0.3-2 m/s, default sensor errors; "
                     "100 walks: 10 test walks", 100, 60.0, 1101),
    SyntheticDataset("synth-unseen", "train/val: handheld, pocket and bag at 0.3-1.6 m/s (90 walks); test: 12 walks with "
                     "the device swinging in the hand at 1.6-2.0 m/s - a placement and a speed band never seen in "
                     "training", 90, 60.0, 1202,
                     {"placements": ["handheld", "pocket", "bag"], "motion": {"speed_max_m_s": 1.6}},
                     unseen={"n_sequences": 12, "config": {"placements": ["swing"],
                                                           "motion": {"speed_min_m_s": 1.6, "speed_max_m_s": 2.0}}}),
]
"""Benchmark v2: columns whose 8:1:1 split holds >= 10 test walks, and an unseen column (generator v1's world)."""
_V2_WORLD = {"version": 2}
_V3_MIXED = {**_V2_WORLD}
_V3_UNSEEN_TRAIN = {**_V2_WORLD, "placements": ["handheld", "pocket", "bag"], "motion": {"speed_max_m_s": 1.6}}
SYNTHETIC_BENCHMARK_V3 = [
    SyntheticDataset("synth-mixed", "generator v2 (gait calibrated against real phone walks): all four placements "
                     "changing every 15-45 s, walkers' preferred speeds 0.65-1.35 m/s; 90 walks split 80/10 into "
                     "train/val, and 50 more walks of the same world fixed as the test split (written unseen_000...)",
                     90, 60.0, 2101, dict(_V3_MIXED), unseen={"n_sequences": 50, "config": dict(_V3_MIXED)}),
    SyntheticDataset("synth-unseen", "generator v2: train/val handheld, pocket and bag at the walkers' own speeds "
                     "(90 walks); test: 50 walks swinging in the hand at 1.6-2.0 m/s, a placement and a speed band "
                     "never seen in training", 90, 60.0, 2202, dict(_V3_UNSEEN_TRAIN),
                     unseen={"n_sequences": 50, "config": {**_V2_WORLD, "placements": ["swing"], "motion": {
                         "speed_min_m_s": 1.6, "speed_max_m_s": 2.0, "preferred_speed_m_s": [1.5, 1.9]}}}),
]
"""Benchmark v3: benchmark v2's design in generator v2's calibrated world, with 50 test walks per column (test walks
cost only evaluation; at 10 the walk part of the interval dominated). The default since 2026-12-16."""
BENCHMARKS = {"v1": SYNTHETIC_BENCHMARK, "v2": SYNTHETIC_BENCHMARK_V2, "v3": SYNTHETIC_BENCHMARK_V3}
GRAVITY_ABLATION_OF = "synth-mixed"


@dataclass
class Column:
    name: str
    data: str
    """Dataset spec KIND:PATH."""
    remove_gravity: bool = False
    base: str | None = None
    """For a w/o-gravity column: the with-gravity column it is compared against."""


@dataclass
class MatrixConfig:
    columns: list[Column]
    methods: list[str] = field(default_factory=default_methods)
    train: TrainConfig = field(default_factory=TrainConfig)
    windows: WindowConfig = field(default_factory=WindowConfig)
    split_seed: int = 0
    synthetic: list[SyntheticDataset] = field(default_factory=list)
    """The synthetic columns' recipes (generated into DIR/_data/<name> before any cell runs)."""
    method_train: dict[str, dict] = field(default_factory=dict)
    """Per-method TrainConfig overrides, e.g. {"tlio": {"loss": "nll"}} (an original's own loss)."""
    tune_lr: list[float] = field(default_factory=list)
    """Learning rates to choose from per column and method on the validation split (ckanio/study/tuning.py);
    empty: every cell trains at ``train.lr``."""
    tune_epochs: int | None = None
    """Epochs of each tuning run (None: the cells' own)."""
    tune_from: str | None = None
    """Another matrix folder whose tuned LRs every cell uses (the same columns and grid; e.g. seed 0's)."""
    tune_tie: float = TUNE_TIE
    """Relative tolerance within which two LRs' validation losses are tied (ckanio/study/tuning.py); ties go to the
    smaller LR."""
    model_args: dict = field(default_factory=dict)
    """Model arguments for every method, e.g. {"frame": "canonical"} (every model in the learned canonical frame)."""

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "MatrixConfig":
        return MatrixConfig(columns=[Column(**c) for c in d["columns"]], methods=list(d["methods"]),
                            train=TrainConfig(**d["train"]), windows=WindowConfig(**d["windows"]),
                            split_seed=d["split_seed"], synthetic=[SyntheticDataset(**s) for s in d["synthetic"]],
                            method_train=d.get("method_train", {}), tune_lr=[float(x) for x in d.get("tune_lr", [])],
                            tune_epochs=d.get("tune_epochs"), tune_from=d.get("tune_from"),
                            tune_tie=float(d.get("tune_tie", 0.0)), model_args=dict(d.get("model_args", {})))


def synthetic_columns(out: Path, datasets: list[SyntheticDataset] = SYNTHETIC_BENCHMARK,
                      gravity_of: str | None = GRAVITY_ABLATION_OF) -> list[Column]:
    # generated (by ``prepare``) in the RoNIN layout, so the cells read them with the RoNIN reader
    cols = [Column(d.name, f"ronin:{out / '_data' / d.name}") for d in datasets]
    cols += [Column(f"{c.name} (w/o gravity)", c.data, True, c.name) for c in list(cols) if c.name == gravity_of]
    return cols


def data_columns(specs: list[str], gravity_of: str | None = None) -> list[Column]:
    """Columns for user datasets KIND:PATH (named after the folder); ``gravity_of`` adds that
    column's w/o-gravity ablation."""
    cols = []
    for spec in specs:
        s = DataSpec.parse(spec)
        cols.append(Column(Path(s.path).name or s.kind, spec))
    names = [c.name for c in cols]
    if len(set(names)) != len(names):
        raise CkanioError(f"two datasets share a folder name ({', '.join(names)}); column names must differ")
    if gravity_of is not None:
        if gravity_of not in names:
            raise CkanioError(f"--gravity-ablation {gravity_of!r} is not one of the columns ({', '.join(names)})")
        cols.append(Column(f"{gravity_of} (w/o gravity)", cols[names.index(gravity_of)].data, True, gravity_of))
    return cols


def cells(cfg: MatrixConfig) -> list[tuple[Column, str]]:
    """(column, method) pairs; w/o-gravity columns hold only the comparison methods."""
    out = [(c, m) for c in cfg.columns for m in cfg.methods if not (c.remove_gravity and is_ablation(m))]
    return sorted(out, key=lambda cm: -model_info(cm[1]).cost_rank)  # slowest first: workers finish together


def cell_dir(out: Path, column: Column, method: str) -> Path:
    return Path(out) / column.name.replace(" ", "_").replace("(", "").replace(")", "").replace("/", "") / method


def cell_state(path: Path) -> str:
    """'done', 'partial' (resume it), 'stale' (start it again) or 'new'."""
    if (path / METRICS_JSON).is_file():
        return "done"
    if (path / CONFIG).is_file():
        return "partial"
    return "stale" if path.exists() else "new"


def _experiment(cfg: MatrixConfig, column: Column, method: str, lr: float | None = None, tune: bool = False):
    from ckanio.config.experiment import ExperimentConfig
    train = replace(cfg.train, **cfg.method_train.get(method, {}))
    if lr is not None:
        train = replace(train, lr=lr)
    if tune and cfg.tune_epochs and cfg.tune_epochs < train.epochs:  # a true prefix of the cell (tuning.py)
        train = replace(train, epochs=cfg.tune_epochs, schedule_epochs=train.schedule_epochs or train.epochs)
    return ExperimentConfig(data=column.data, model=method, windows=replace(cfg.windows, remove_gravity=column.remove_gravity),
                            train=train, split_seed=cfg.split_seed, model_args=dict(cfg.model_args))


IGNORED_ON_RESUME = ("lr", "device", "compile", "health_every", "epoch_snapshots")
"""Training settings a resumed matrix does not compare per cell: the LR is the tuning's (its own check), a cell may
move to another device or resume compiled or eagerly, and what is recorded about training is not how it trains."""


def check_cell_settings(cfg: MatrixConfig, path: Path, column: Column, method: str) -> None:
    """A started or finished cell's stored settings (its config.json, migrated as any run's) against what this matrix
    plans for it: one RunError naming the first differences (a matrix made by an older ckanio would otherwise train
    its pending cells under another protocol than its finished ones)."""
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.storage.run_folder import read_config
    from ckanio.utils.dictdiff import dict_diff
    recorded = read_config(path)
    have = ExperimentConfig.from_dict(recorded, str(path / CONFIG))
    want = _experiment(cfg, column, method)
    a, b = have.request_dict(), want.request_dict()
    for d in (a, b):
        for key in IGNORED_ON_RESUME:
            d["train"].pop(key, None)
        d.pop("init_from", None)
        d["data"].pop("spec", None)  # the matrix folder may have moved; the split seed and the column name it
    from ckanio.engine.plan import build_model
    planned = build_model(want)[1]                                       # with the model's recorded working forms
    stored = recorded["model"].get("args", {})
    a["model"]["args"] = {k: stored.get(k) for k in planned if k != "readout"}
    b["model"]["args"] = {k: v for k, v in planned.items() if k != "readout"}
    for d in (a, b):
        for key in ("history", "forward_axis", "device_heading"):  # filled in from the model when a run is planned
            d["windows"].pop(key, None)
    diff = dict_diff(a, b, "in the cell", "planned")
    if diff:
        raise RunError(path / CONFIG, "this matrix plans other settings for the cell than it was trained with ("
                       + "; ".join(diff[:3]) + (f"; and {len(diff) - 3} more" if len(diff) > 3 else "")
                       + "): finish it with the ckanio that made it, or start a new matrix folder")


def cell_lr(cfg: MatrixConfig, out: Path, column: Column, method: str) -> float | None:
    """The cell's tuned LR from DIR/matrix.json (None without tuning)."""
    if not cfg.tune_lr:
        return None
    tuned = read_json(Path(out) / "matrix.json").get("tuned_lr") or {}
    if method not in tuned.get(column.name, {}):
        raise RunError(Path(out) / "matrix.json", f"has no tuned learning rate for {column.name} / {method} yet "
                                                  "(the matrix tunes before its cells run)")
    return float(tuned[column.name][method])


def run_cell(cfg_dict: dict, column_name: str, method: str, out: str, tune_lr: float | None = None,
             threads: int | None = None, quiet: bool = False) -> dict:
    """Train + evaluate one cell (in a worker process or in-process), or with ``tune_lr`` one validation-only
    tuning run of it at that LR. Returns its summary."""
    import torch

    from ckanio.engine.execute import VALIDATION_JSON, run_experiment
    if threads:
        torch.set_num_threads(threads)
    cfg = MatrixConfig.from_dict(cfg_dict)
    column = next(c for c in cfg.columns if c.name == column_name)
    if tune_lr is not None:
        path = tune_dir(Path(out), cell_dir(Path(out), column, method), tune_lr)
        if (path / VALIDATION_JSON).is_file():
            return read_json(path / VALIDATION_JSON)
        exp, resume = _experiment(cfg, column, method, tune_lr, tune=True), (path / CONFIG).is_file()
    else:
        path = cell_dir(Path(out), column, method)
        state = cell_state(path)
        if state == "done":
            return read_json(path / METRICS_JSON)
        # "stale" (our marker, no config.json: an attempt that died before writing it, or one another job is just
        # starting) is never deleted: the run is planned into the same folder, whose files are all rewritten atomically
        exp, resume = _experiment(cfg, column, method, cell_lr(cfg, Path(out), column, method)), state == "partial"
    with contextlib.ExitStack() as stack:
        if threads is not None:  # a worker: progress into DIR/_logs/, tailed by run_matrix
            log_path = log_file(Path(out), column, method, tune_lr)
            log_path.parent.mkdir(parents=True, exist_ok=True)
            stack.enter_context(contextlib.redirect_stderr(stack.enter_context(open(log_path, "a"))))
        return run_experiment(exp, path, resume=resume, quiet=quiet, validate_only=tune_lr is not None)


def log_file(out: Path, column: Column, method: str, tune_lr: float | None = None) -> Path:
    lr = "" if tune_lr is None else f"__tune_{tune_lr:g}"
    return Path(out) / "_logs" / f"{cell_dir(out, column, method).parent.name}__{method}{lr}.log"


def prepare(cfg: MatrixConfig, out: Path, quiet: bool = False) -> None:
    """Write or check DIR/matrix.json and generate the synthetic columns' data."""
    out = Path(out)
    generated = {c.data for c in synthetic_columns(out, cfg.synthetic, gravity_of=None)}
    for col in cfg.columns:  # every user dataset is found before anything is written
        if col.data not in generated:
            spec = DataSpec.parse(col.data)
            sequence_folders(Path(spec.path), "ronin" if spec.kind == "synthetic" else spec.kind, quiet=True)
    manifest = out / "matrix.json"
    if manifest.is_file():  # a matrix folder (made before markers, or ours): resume it
        old = read_json(manifest)  # older ckanio versions lack newer settings: compare with their defaults filled in
        try:
            old = _jsonable(MatrixConfig.from_dict(old).to_dict())
        except (KeyError, TypeError) as e:
            raise RunError(manifest, f"is not a matrix settings file this ckanio can read ({e})") from None
        if old != _jsonable(cfg.to_dict()):
            raise RunError(manifest, "holds a matrix with other settings; use another --out or the same options")
    else:
        check_output_dir(out, "matrix")
    from ckanio.engine.plan import check_train, check_windows
    check_windows(cfg.windows)
    for m in cfg.methods:  # every method can train as asked (registry metadata), before the first write
        check_train(replace(cfg.train, **cfg.method_train.get(m, {})), model_info(m))
    for d in cfg.synthetic:  # every generation target is checked before the first write
        check_target(out / "_data" / d.name, d.n_sequences, d.seed, d.synth_config(), d.unseen_part())
    for c, m in cells(cfg):
        path = cell_dir(out, c, m)
        if cell_state(path) in ("done", "partial"):
            check_cell_settings(cfg, path, c, m)
        if cell_state(path) == "stale":
            if not is_owned(path, "run"):
                raise RunError(path, "holds files that ckanio did not write (no run marker, no config.json); "
                                     "nothing was written: move them away")
    if not manifest.is_file():
        claim_dir(out, "matrix")
        atomic_write_json(manifest, cfg.to_dict())
    from ckanio.utils.progress import Progress
    for d in cfg.synthetic:
        bar = Progress(f"generate {d.name}", d.n_sequences, "seq", quiet)
        write_dataset(out / "_data" / d.name, d.n_sequences, d.seed, d.synth_config(), lambda i, n: bar.update(i),
                      d.unseen_part())


def _jsonable(d: dict) -> dict:
    import json
    return json.loads(json.dumps(d))


def _run_tasks(tasks: list[tuple[Column, str, float | None]], cfg_dict: dict, out: Path, jobs: int, quiet: bool,
               heartbeat_s: float, report) -> None:
    """``run_cell`` for every (column, method, tune_lr) task (ckanio/study/pool.py)."""
    run_tasks(run_cell, tasks, lambda t: (cfg_dict, t[0].name, t[1], str(out), t[2]), lambda t: log_file(out, *t),
              lambda t: f"{t[0].name} / {t[1]}" + ("" if t[2] is None else f" (tuning lr {t[2]:g})"), jobs, quiet,
              heartbeat_s, lambda t, s: report(*t, s))


def tune_matrix(cfg: MatrixConfig, out: Path, jobs: int = 1, quiet: bool = False, heartbeat_s: float = 60.0) -> dict:
    """Choose every (column, method)'s LR on the validation split (ckanio/study/tuning.py) and record it in
    DIR/matrix.json; a matrix tuned before (or ``tune_from``) is not tuned again. Returns tuned_lr."""
    manifest = read_json(out / "matrix.json")
    if manifest.get("tuned_lr"):
        return manifest["tuned_lr"]
    todo = cells(cfg)
    if cfg.tune_from:
        tuned, table = tuned_from(cfg, Path(cfg.tune_from), todo)
        log(f"matrix: learning rates from {cfg.tune_from}", quiet)
    else:
        tasks = tune_tasks(cfg, todo)
        log(f"matrix: tuning the learning rate ({', '.join(f'{x:g}' for x in cfg.tune_lr)}) of {len(tasks) // len(cfg.tune_lr)} "
            f"column x method pairs on the validation split: {len(tasks)} runs", quiet)
        losses: dict = {}
        t0 = time.monotonic()

        def report(c: Column, m: str, lr: float | None, s: dict) -> None:
            losses[(c.name, m, lr)] = s["best_val_loss"]
            log(f"[tune {len(losses)}/{len(tasks)}] {c.name} / {m} lr {lr:g}: best val loss {s['best_val_loss']:.4f} "
                f"(epoch {s['best_epoch']}; {time.monotonic() - t0:.0f} s since start)", quiet)

        _run_tasks(tasks, _jsonable(cfg.to_dict()), out, jobs, quiet, heartbeat_s, report)
        tuned, table = choose(cfg, todo, losses)
    atomic_write_json(out / "matrix.json", {**cfg.to_dict(), "tuned_lr": tuned, "tuning": table})
    for col, by_method in tuned.items():
        log(f"matrix: tuned LR on {col}: " + ", ".join(f"{m} {lr:g}" for m, lr in by_method.items()), quiet)
    return tuned


def run_matrix(cfg: MatrixConfig, out: Path, jobs: int = 1, quiet: bool = False, heartbeat_s: float = 60.0) -> dict:
    """Run every pending cell (after LR tuning when ``cfg.tune_lr``); returns {"cells": n, "ran": n, "skipped": n,
    "wall_seconds": s}."""
    out = Path(out)
    t0 = time.monotonic()
    prepare(cfg, out, quiet)
    if cfg.tune_lr:
        tune_matrix(cfg, out, jobs, quiet, heartbeat_s)
    todo = cells(cfg)
    pending = [(c, m) for c, m in todo if cell_state(cell_dir(out, c, m)) != "done"]
    log(f"matrix: {len(todo)} cells, {len(todo) - len(pending)} already done, {len(pending)} to run "
        f"in {jobs} process(es)", quiet)
    done = 0

    def report(c: Column, m: str, lr: float | None, s: dict) -> None:
        nonlocal done
        done += 1
        mean = s.get("mean", {})
        log(f"[{done}/{len(pending)}] {c.name} / {m}: ATE {mean.get('ate_m', float('nan')):.2f} m, "
            f"RTE {mean.get('rte_m', float('nan')):.2f} m ({time.monotonic() - t0:.0f} s since start)", quiet)

    _run_tasks([(c, m, None) for c, m in pending], _jsonable(cfg.to_dict()), out, jobs, quiet, heartbeat_s, report)
    timing = {"cells": len(todo), "ran": len(pending), "skipped": len(todo) - len(pending), "jobs": jobs,
              "wall_seconds": time.monotonic() - t0, "cpu_count": os.cpu_count(),
              "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    history = read_json(out / "timing.json")["invocations"] if (out / "timing.json").is_file() else []
    atomic_write_json(out / "timing.json", {"invocations": history + [timing]})
    return timing
