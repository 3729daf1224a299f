"""The learning-curve rule: when a run's validation loss has levelled off. Stated once here; the trainer's
``stop_levelled`` stops on it, the studies (benchmarks/study_converged.py, learning_curves.py) report it per cell.

A run of e epochs has levelled off when its best validation loss improved by less than ``rule`` (relative) over the
run's last quarter, best(val[1 .. ceil(3e/4)]) -> best(val[1 .. e]). The best so far is what training keeps
(checkpoint.pt), so a noisy epoch does not count as progress and a worse one does not count as a plateau's end.
"""

from __future__ import annotations

import math

RULE = 0.05
"""Relative improvement over the last quarter below which a run has levelled off."""
MIN_EPOCHS = 4
"""The rule is not applied to shorter runs (their last quarter is a single epoch)."""


def quarter_gain(val: list[float], e: int) -> float:
    """Relative improvement of the best validation loss over the last quarter of the first e epochs of ``val``."""
    if not 1 <= e <= len(val):
        raise ValueError(f"a run of {e} epochs is not within the {len(val)} recorded")
    start, end = min(val[:math.ceil(3 * e / 4)]), min(val[:e])
    return (start - end) / start if start > 0 else 0.0


def has_levelled(val: list[float], rule: float = RULE, min_epochs: int = MIN_EPOCHS) -> bool:
    """Whether the run recorded so far has levelled off by the rule (the trainer's online check)."""
    return len(val) >= max(min_epochs, MIN_EPOCHS) and quarter_gain(val, len(val)) < rule


def levelled_off(val: list[float], rule: float = RULE) -> int | None:
    """The first run length e >= MIN_EPOCHS from which on every longer run (up to len(val)) improved by less than
    ``rule`` over its last quarter: levelled off and staying so (a pause is not a plateau). None if there is none."""
    for e in range(MIN_EPOCHS, len(val) + 1):
        if all(quarter_gain(val, f) < rule for f in range(e, len(val) + 1)):
            return e
    return None
