"""Tuned alike: one learning-rate rule for every method of a matrix.

    MatrixConfig.tune_lr = [3e-4, 1e-3, 3e-3]  ->  per (column, method), a run per LR on the training split,
    scored on the validation split only (the best epoch's validation loss); the LR with the lowest one is
    recorded in DIR/matrix.json ("tuned_lr": {column: {method: lr}}, "tuning": {column: {method: {lr: loss}}})
    and every cell of that column and method trains with it.

The rule is the same for every method: the same grid, the same budget (``tune_epochs`` epochs, default the
cells' own, with the method's own protocol overrides), the same validation windows, the same seed as the
matrix's training seed. A w/o-gravity column uses its base column's LR (the ablation changes only the
gravity). A diverged LR (NaN validation loss) loses. The test split is never read: the tuning runs are
validation-only run folders under DIR/_tune/<column>/<method>/lr_<lr>/ (validation.json, no metrics.json),
resumable like cells. ``tune_from`` (another matrix folder of the same columns and grid, e.g. seed 0's)
reuses its choice instead of tuning again, so every seed of a study trains with one LR per cell.
"""

from __future__ import annotations

import math
from pathlib import Path

from ckanio.storage.run_folder import read_json
from ckanio.utils.errors import RunError

TUNE_DIR = "_tune"


def lr_name(lr: float) -> str:
    return f"lr_{lr:g}"


def tune_tasks(cfg, cells: list) -> list[tuple]:
    """(column, method, lr) of every tuning run (w/o-gravity columns take their base column's LR)."""
    return [(c, m, lr) for c, m in cells if not c.remove_gravity for lr in cfg.tune_lr]


def tune_dir(out: Path, cell: Path, lr: float) -> Path:
    """DIR/_tune/<column folder>/<method>/lr_<lr>/ of the cell folder ``cell`` (DIR/<column>/<method>)."""
    return Path(out) / TUNE_DIR / cell.parent.name / cell.name / lr_name(lr)


def choose(cfg, cells: list, losses: dict[tuple[str, str, float], float]) -> tuple[dict, dict]:
    """(tuned_lr {column: {method: lr}}, tuning {column: {method: {lr: loss}}}) from the validation losses."""
    tuned: dict[str, dict[str, float]] = {}
    table: dict[str, dict[str, dict[str, float]]] = {}
    for c, m in cells:
        if c.remove_gravity:
            continue
        row = {lr: losses[(c.name, m, lr)] for lr in cfg.tune_lr}
        best = min(row, key=lambda lr: row[lr] if math.isfinite(row[lr]) else math.inf)
        tuned.setdefault(c.name, {})[m] = best
        table.setdefault(c.name, {})[m] = {f"{lr:g}": row[lr] for lr in cfg.tune_lr}
    for c, m in cells:  # the ablation column: its base column's LR
        if c.remove_gravity and c.base in tuned and m in tuned[c.base]:
            tuned.setdefault(c.name, {})[m] = tuned[c.base][m]
    return tuned, table


def read_tuned(manifest: dict) -> dict[str, dict[str, float]]:
    return manifest.get("tuned_lr") or {}


def tuned_from(cfg, source: Path, cells: list) -> tuple[dict, dict]:
    """The tuned LRs of another matrix folder, checked to be of the same grid and to hold every cell."""
    path = Path(source) / "matrix.json"
    if not path.is_file():
        raise RunError(source, "is not a matrix folder (no matrix.json) to take tuned learning rates from")
    other = read_json(path)
    tuned = read_tuned(other)
    if [float(x) for x in other.get("tune_lr") or []] != [float(x) for x in cfg.tune_lr]:
        raise RunError(path, f"was tuned over another grid ({other.get('tune_lr')}) than --tune-lr {cfg.tune_lr}")
    missing = [f"{c.name} / {m}" for c, m in cells if m not in tuned.get(c.name, {})]
    if missing:
        raise RunError(path, f"has no tuned learning rate for {', '.join(missing[:4])}"
                             f"{' ...' if len(missing) > 4 else ''} (tune that matrix to the end first)")
    return tuned, other.get("tuning") or {}
