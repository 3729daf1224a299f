"""Methods against a baseline on the same test walks: per-walk scores from run folders or matrix
folders, stacked over training seeds, compared with ckanio.study.stats.paired_ratio.

    compare(paths, baseline=None, metrics=("ate_m", "rte_m")) -> list of result dicts
      (method, baseline, column, metric, ratio, ci_low, ci_high, n_walks, n_seeds, verdict, ...)

``paths`` are either run folders (each one training of one method; runs that differ only in their
seed are seeds of one method: a method is a configuration, ckanio/study/identity.py) or matrix folders of `workbench reproduce` (several: one per
training seed, the same columns and split). A comparison is only made between scores on the same
test walks (the same data and the same test split): anything else is refused, never compared.
Reading only.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ckanio.data.dataset import DataSpec
from ckanio.storage.run_folder import (
    CONFIG,
    METRICS_CSV,
    evaluation_dir,
    read_config,
    read_json,
    read_metrics,
    scored_data_identity,
)
from ckanio.study.identity import (
    matrix_settings,
    method_labels,
    method_settings,
    settings_key,
)
from ckanio.study.per_walk import per_walk as per_walk_ratios
from ckanio.study.stats import N_BOOT, paired_ratio
from ckanio.utils.errors import RunError, UsageError

METRICS = ("ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m", "ate_yaw_aligned_m")
"""Errors a comparison can take (lower is better). ate_yaw_aligned_m: the ATE after the best yaw, for walks (OxIOD's
Vicon room) whose frame a phone does not know."""


@dataclass
class Scores:
    """One method on one column: per-walk metrics of each seed."""
    method: str
    column: str
    walks: list[str]
    data: str
    by_seed: dict[int, dict[str, dict[str, float]]] = field(default_factory=dict)  # seed -> walk -> metric -> v
    sources: list[Path] = field(default_factory=list)   # the folders its scores were read from (metrics.csv)

    def array(self, metric: str) -> tuple[list[int], np.ndarray]:
        seeds = sorted(self.by_seed)
        return seeds, np.array([[self.by_seed[s][w][metric] for w in self.walks] for s in seeds])


INEXACT_BACKENDS = ("onnxruntime-int8",)
"""Backends whose numbers are not the model's (int8): never compared with the exact ones."""


def _run_scores(run: Path, evaluation: str | None = None) -> tuple[dict, str, str, list[str], int, dict, str, Path]:
    """(config, column, data identity, test walks, seed, walk -> metrics, backend, the folder read) of one run folder:
    its own evaluation (the one training wrote), or RUN/evaluations/<evaluation>/ (``workbench eval``)."""
    if not (run / CONFIG).is_file() or not (run / METRICS_CSV).is_file():
        raise RunError(run, "is not a finished run folder (needs config.json and metrics.csv)")
    config = read_config(run)
    source = evaluation_dir(run, evaluation)
    rows = {r["sequence"]: r for r in read_metrics(source)}
    walks = sorted(rows)
    summary = read_json(source / "metrics.json") if (source / "metrics.json").is_file() else {}
    data = scored_data_identity(run, config, source)
    spec = config["data"]["spec"]
    return (config, Path(DataSpec.parse(spec).path).name, data, walks, int(config.get("seed", 0)), rows,
            str(summary.get("backend") or "torch"), source)


def check_backends(backends: dict[Path, str]) -> None:
    """One line when a comparison would mix an inexact backend's numbers (int8) with the exact ones'."""
    inexact = {p: b for p, b in backends.items() if b in INEXACT_BACKENDS}
    if inexact and len(inexact) < len(backends):
        a = next(iter(inexact.items()))
        b = next((p, x) for p, x in backends.items() if x not in INEXACT_BACKENDS)
        raise UsageError(f"{a[0]} was scored with {a[1]} (not exact) and {b[0]} with {b[1]}; refusing to mix backends "
                         "in one comparison (compare evaluations of one backend: --evaluation NAME)")


def _add(table: dict, method: str, column: str, data: str, walks: list[str], seed: int, rows: dict, where: Path,
         source: Path) -> None:
    key = (method, column)
    s = table.setdefault(key, Scores(method, column, walks, data))
    if s.walks != walks or s.data != data:
        raise UsageError(f"{where}: scored on other test walks than the other {method} runs of {column} "
                         "(different data or split); refusing to compare")
    if seed in s.by_seed:
        raise UsageError(f"{where}: a second run of {method} with seed {seed} on {column} (the same configuration); "
                         "give each seed once, or tell them apart with --label RUN=NAME")
    s.by_seed[seed] = rows
    s.sources.append(source)


def _unique(paths: list[Path]) -> list[Path]:
    """The paths, each folder once (``compare A A`` is A against itself)."""
    seen, out = set(), []
    for p in paths:
        key = Path(p).resolve()
        if key not in seen:
            seen.add(key)
            out.append(Path(p))
    return out


def parse_labels(items: list[str] | tuple[str, ...]) -> dict[Path, str]:
    """--label RUN=NAME items -> {resolved folder: NAME}."""
    out = {}
    for item in items:
        path, sep, name = item.rpartition("=")
        if not sep or not path or not name.strip():
            raise UsageError(f"--label {item!r}: expected RUN=NAME (a run or matrix folder, then the method's name)")
        out[Path(path).resolve()] = name.strip()
    return out


def collect(paths: list[Path], labels: dict[Path, str] | None = None,
            evaluation: str | None = None) -> dict[tuple[str, str], Scores]:
    """Scores per (method, column) from run folders or matrix folders (not a mix). A method is a
    configuration (ckanio/study/identity.py), named by its model and what differs from the same model's
    other configurations, or by ``labels`` ({folder: NAME}, from --label)."""
    paths = _unique([Path(p) for p in paths])
    labels = labels or {}
    for p in paths:
        if not p.exists():
            raise RunError(p, "does not exist")
    for p in labels:
        if p not in {q.resolve() for q in paths}:
            raise UsageError(f"--label {p}: not one of the folders given")
    kinds = {"matrix" if (p / "matrix.json").is_file() else "run" if (p / CONFIG).is_file() else None for p in paths}
    if None in kinds:
        bad = next(p for p in paths if not (p / "matrix.json").is_file() and not (p / CONFIG).is_file())
        raise RunError(bad, "is neither a run folder (config.json) nor a matrix folder (matrix.json)")
    if len(kinds) > 1:
        raise UsageError("give run folders or matrix folders, not both")
    table: dict[tuple[str, str], Scores] = {}
    if kinds == {"run"}:
        scored = [(p, _run_scores(p, evaluation)) for p in paths]
        check_backends({p: sc[6] for p, sc in scored})
        settings = {p: method_settings(sc[0]) for p, sc in scored}
        auto = method_labels({settings_key(s): s for s in settings.values()})
        for p, (config, column, data, walks, seed, rows, _, source) in scored:
            method = labels.get(p.resolve()) or auto[settings_key(settings[p])]
            _add(table, method, column, data, walks, seed, rows, p, source)
        return table
    from ckanio.study.matrix import MatrixConfig, cell_dir
    first, found = None, []
    for d in paths:
        manifest = read_json(d / "matrix.json")
        cfg = MatrixConfig.from_dict(manifest)
        shape = ([c.name for c in cfg.columns], cfg.split_seed)
        if first is not None and shape != first:
            raise UsageError(f"{d}: another matrix (columns or split seed differ from {paths[0]}); refusing to compare")
        first = shape
        found.append((d, cfg, matrix_settings(manifest)))
    configs = {(m, settings_key(ms)): {"model": m, **ms} for _, cfg, ms in found for m in cfg.methods}
    auto = method_labels(configs)
    backends: dict[Path, str] = {}
    for d, cfg, ms in found:
        for col in cfg.columns:
            for m in cfg.methods:
                cell = cell_dir(d, col, m)
                if (cell / METRICS_CSV).is_file() and (cell / CONFIG).is_file():
                    _, _, data, walks, seed, rows, backends[cell], source = _run_scores(cell, evaluation)
                    name = labels.get(d.resolve())
                    _add(table, f"{m} ({name})" if name else auto[(m, settings_key(ms))], col.name, data, walks,
                         seed, rows, cell, source)
    if not table:
        raise RunError(paths[0], "holds no finished cells")
    check_backends(backends)
    return table


def resolve_baseline(baseline: str | None, methods: list[str]) -> str:
    """A method label, or a model name that names exactly one configuration."""
    if baseline is None:
        return methods[0]
    if baseline in methods:
        return baseline
    of_model = [m for m in methods if m.split(" (")[0] == baseline]
    if len(of_model) == 1:
        return of_model[0]
    if of_model:
        raise UsageError(f"--baseline {baseline!r} names {len(of_model)} configurations ({'; '.join(of_model)}); "
                         "give one of them")
    raise UsageError(f"--baseline {baseline!r} is not among the methods found ({', '.join(methods)})")


STANDING_STILL = "standing still"
"""The baseline of ``compare(..., standing_still=True)``: each walk's first true position held."""


def add_standing_still(table: dict[tuple[str, str], Scores]) -> None:
    """Standing still as a method of one run on every column, scored on the first method's walks from the truth in
    its first folder's predictions.h5 (ckanio.eval.metrics.standing_still_metrics); every method of a column is
    checked to be on the same walks as it is compared."""
    from ckanio.eval.metrics import standing_still_metrics
    from ckanio.storage.run_folder import read_predictions
    for column in list(dict.fromkeys(c for _, c in table)):
        first = next(sc for (_, c), sc in table.items() if c == column)
        preds = read_predictions(first.sources[0])
        missing = [w for w in first.walks if w not in preds]
        if missing:
            raise RunError(first.sources[0], f"predictions.h5 lacks walk {missing[0]} (standing still needs its truth)")
        rows = {w: standing_still_metrics(preds[w]["p_gt"], preds[w]["t"]) for w in first.walks}
        table[(STANDING_STILL, column)] = Scores(STANDING_STILL, column, first.walks, first.data, {0: rows},
                                                 [first.sources[0]])


def compare(paths: list[Path], baseline: str | None = None, metrics: tuple[str, ...] = ("ate_m", "rte_m"),
            n_boot: int = N_BOOT, seed: int = 0, labels: dict[Path, str] | None = None,
            interval: str = "t", evaluation: str | None = None, per_walk: bool = False,
            fixed_baseline: bool = False, standing_still: bool = False) -> list[dict]:
    """Every method against ``baseline`` (default: the first method found) on every column and metric, from each
    run's own evaluation or, with ``evaluation``, from RUN/evaluations/<evaluation>/ of every run.

    ``per_walk``: each result also holds ``per_walk`` (ckanio/study/per_walk.py): each test walk's ratio of seed means
    with its seeds-only interval, and whether the method wins on every walk. ``fixed_baseline``: the baseline has no
    training seed (a closed form: PDR's K fitted in closed form; its one run stands for every seed of the method).
    ``standing_still``: the baseline is standing still (each walk's first true position held), a fixed baseline."""
    for m in metrics:
        if m not in METRICS:
            raise UsageError(f"unknown metric {m!r}; choose from {', '.join(METRICS)}")
    table = collect(paths, labels, evaluation)
    if standing_still:
        if baseline is not None:
            raise UsageError(f"--standing-still is the baseline; --baseline {baseline!r} would be another one")
        if any(m == STANDING_STILL for m, _ in table):
            raise UsageError(f"a method is already named {STANDING_STILL!r}; rename it with --label")
        add_standing_still(table)
        baseline, fixed_baseline = STANDING_STILL, True
    methods = list(dict.fromkeys(m for m, _ in table))
    baseline = resolve_baseline(baseline, methods)
    out = []
    for (method, column), scores in table.items():
        base = table.get((baseline, column))
        if base is None:
            continue
        if scores.walks != base.walks or scores.data != base.data:
            raise UsageError(f"{method} and {baseline} on {column} were scored on different test walks; refusing to compare")
        if method == baseline and len(methods) > 1:
            continue
        if fixed_baseline and len(base.by_seed) != 1:
            raise UsageError(f"--fixed-baseline: {baseline} on {column} has {len(base.by_seed)} seeds; a baseline "
                             "without a training seed is one run")
        for metric in metrics:
            seeds_a, a = scores.array(metric)
            seeds_b, b = base.array(metric)
            if fixed_baseline:      # one run, the same for every seed of the method: paired with each of them
                seeds_b, b = seeds_a, np.repeat(b, len(a), axis=0)
            c = paired_ratio(a, b, n_boot=n_boot, seed=seed, pair_seeds=seeds_a == seeds_b, method=interval)
            walks = per_walk_ratios(a, b, scores.walks, pair_seeds=seeds_a == seeds_b).to_dict() if per_walk else None
            out.append({"method": method, "baseline": baseline, "column": column, "metric": metric,
                        "ratio": c.ratio, "ci_low": c.ci_low, "ci_high": c.ci_high, "n_walks": c.n_walks,
                        "n_seeds": min(c.n_seeds_a, c.n_seeds_b), "n_seeds_method": c.n_seeds_a,
                        "n_seeds_baseline": c.n_seeds_b, "verdict": c.verdict, "half_width": c.half_width,
                        "df": c.df, "interval": interval, "n_boot": c.n_boot, "fixed_baseline": fixed_baseline,
                        **({"per_walk": walks} if walks else {})})
    return out


def format_results(results: list[dict]) -> str:
    lines = []
    wm = max((len(r["method"]) for r in results), default=16)
    wb = max((len(r["baseline"]) for r in results), default=14)
    for r in results:
        lines.append(f"{r['method']:>{wm}} vs {r['baseline']:<{wb}} {r['column']:<22} {r['metric']:<6} "
                     f"ratio {r['ratio']:.3f}  95% CI [{r['ci_low']:.3f}, {r['ci_high']:.3f}]  "
                     f"{r['n_walks']} walks x {r['n_seeds_method']}/{r['n_seeds_baseline']} seeds  {r['verdict']}"
                     + ("  (baseline fixed: one run for every seed)" if r.get("fixed_baseline") else ""))
        if "per_walk" in r:
            walks = r["per_walk"]["walks"]
            ww = max(len(w) for w in walks)
            lines += [f"{'':>{wm}}    {w:<{ww}} ratio {c['ratio']:.3f}  95% CI [{c['ci_low']:.3f}, {c['ci_high']:.3f}]  "
                      f"{c['n_seeds_a']} seeds  {c['verdict']}" for w, c in walks.items()]
            lines.append(f"{'':>{wm}}    each walk over its seeds (these walks; the line above is walks like these): "
                         f"{r['per_walk']['every_walk']}")
    return "\n".join(lines)


def to_json(results: list[dict]) -> str:
    return json.dumps(results, indent=2)
