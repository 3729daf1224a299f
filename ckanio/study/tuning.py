"""Tuned alike: one learning-rate rule for every method of a matrix.

    MatrixConfig.tune_lr = [3e-4, 1e-3, 3e-3]  ->  per (column, method), a run per LR on the training split,
    scored on the validation split only (the best epoch's validation loss); the LR chosen by the rule below is
    recorded in DIR/matrix.json ("tuned_lr": {column: {method: lr}}, "tuning": {column: {method: {lr: loss}}})
    and every cell of that column and method trains with it.

The rule is the same for every method: the same grid, the same validation windows, the same seed as the matrix's
training seed, and each tuning run is the seed's cell itself or a true prefix of it: ``tune_epochs`` (default the
cells' own) epochs of the cell's own schedule (``TrainConfig.schedule_epochs`` keeps the cosine decay spanning the
cell's epochs, so a 1-epoch tuning run is the cell's first epoch, not a whole decay squeezed into it). Ranking:

- a diverged LR (a NaN or infinite validation loss) always loses; if every LR of a cell diverged the matrix stops
  with one line naming the cell (no LR is chosen by default);
- an LR whose loss is within ``tune_tie`` (relative) of the best is tied with it: ``tune_tie`` (TUNE_TIE) is the
  seed-to-seed spread of the best validation loss at the study's budget (benchmarks/learning_fixes.py: half the
  range over 3 seeds, relative to the mean);
- ties go to the smallest tied LR (the stated rule: the smaller step, the one least likely to diverge on another
  seed).

A w/o-gravity column uses its base column's LR (the ablation changes only the gravity). The test split is never
read: the tuning runs are validation-only run folders under DIR/_tune/<column>/<method>/lr_<lr>/ (validation.json,
no metrics.json), resumable like cells. ``tune_from`` (another matrix folder of the same columns and grid, e.g.
seed 0's) reuses its choice instead of tuning again, so every seed of a study trains with one LR per cell.
"""

from __future__ import annotations

import math
from pathlib import Path

from ckanio.storage.run_folder import read_json
from ckanio.utils.errors import RunError

TUNE_DIR = "_tune"
TUNE_TIE = 0.12
"""The default tie tolerance: the seed-to-seed spread of the best validation loss at the study's cell budget
(benchmarks/learning_fixes.json, 2026-12-17: half the range over 3 seeds relative to the mean, RoNIN ResNet 12 % on
synth-mixed and 8 % on synth-unseen, CKANIO 2-4 %; the largest of the methods that leave their starting plateau;
the faithful CKANIO's 15-17 % is a plateau's noise)."""


def lr_name(lr: float) -> str:
    return f"lr_{lr:g}"


def tune_tasks(cfg, cells: list) -> list[tuple]:
    """(column, method, lr) of every tuning run (w/o-gravity columns take their base column's LR)."""
    return [(c, m, lr) for c, m in cells if not c.remove_gravity for lr in cfg.tune_lr]


def tune_dir(out: Path, cell: Path, lr: float) -> Path:
    """DIR/_tune/<column folder>/<method>/lr_<lr>/ of the cell folder ``cell`` (DIR/<column>/<method>)."""
    return Path(out) / TUNE_DIR / cell.parent.name / cell.name / lr_name(lr)


def rank(row: dict[float, float], tie: float, where: str = "") -> float:
    """The LR the rule picks from {lr: best validation loss} (module doc): diverged ones lose, ties within ``tie``
    (relative) of the best go to the smallest LR. Raises RunError when every LR diverged."""
    finite = {lr: loss for lr, loss in row.items() if math.isfinite(loss)}
    if not finite:
        raise RunError(where or "tuning", "every learning rate of the grid diverged (NaN or infinite validation "
                                          f"loss at {', '.join(f'{lr:g}' for lr in row)}); choose a lower --tune-lr grid")
    best = min(finite.values())
    return min(lr for lr, loss in finite.items() if loss <= best * (1 + tie))


def choose(cfg, cells: list, losses: dict[tuple[str, str, float], float]) -> tuple[dict, dict]:
    """(tuned_lr {column: {method: lr}}, tuning {column: {method: {lr: loss}}}) from the validation losses."""
    tuned: dict[str, dict[str, float]] = {}
    table: dict[str, dict[str, dict[str, float]]] = {}
    for c, m in cells:
        if c.remove_gravity:
            continue
        row = {lr: losses[(c.name, m, lr)] for lr in cfg.tune_lr}
        tuned.setdefault(c.name, {})[m] = rank(row, cfg.tune_tie, f"{c.name} / {m}")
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
