"""Each test walk on its own, over the training seeds: is a method better than another ON THIS WALK?

    per_walk(a, b, walks, fixed_b=False) -> PerWalk(walks, comparisons, every_walk)

``a`` and ``b`` are (S, W) arrays as for stats.paired_ratio: the metric of each training seed (rows) on each test
walk (columns), the same walks in the same order.

The pooled comparison (stats.paired_ratio) asks whether a method is better on walks like these: the walk-to-walk
variation of its advantage is in its interval (V_walk / W), and with four walks it is wide however many seeds there
are. Here each walk is held fixed and only the training seeds vary: for walk w the ratio of its seed means,
mean_s a[s, w] / mean_s b[s, w], with paired_ratio's t interval on that one column (the seed part alone, S - 1 df).
What it covers is the walk's own ratio, the one the method's training would give on average over seeds on THIS walk
(planted: tests/test_per_walk.py, ckanio/study/planted.py ``planted_walks``). It says nothing of a walk not scored:
"better on each of these four walks" is not "better on a new walk", which only the pooled interval answers.

``fixed_b``: b has no training seed (a closed form such as PDR's K fitted in closed form, or standing still): one row,
the same for every seed of a; the interval is then a's seed variation alone. Without it, b needs its own seeds.

Better on every walk (``every_walk``): the intersection-union test (Berger 1982). The claim "a's ratio is below 1 on
every walk" is made when every walk's level-95 % interval lies below 1; its false-claim rate is at most 5 % with no
multiplicity correction, because the claim is false only when some walk's truth is >= 1, and then that walk's own
interval must miss its truth for the claim to be made (tests/test_per_walk.py measures it on planted data). It is
not a joint coverage statement for the W intervals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ckanio.study.stats import Comparison, paired_ratio
from ckanio.utils.errors import UsageError


@dataclass
class PerWalk:
    walks: list[str]
    comparisons: list[Comparison]
    """One per walk, in ``walks``' order: its ratio of seed means and the seeds-only interval."""

    @property
    def every_walk(self) -> str:
        """"win on every walk" (every interval below 1: the intersection-union test, module doc), "loss on every
        walk", "not on every walk", or "undecided" (fewer than MIN_SEEDS seeds)."""
        verdicts = {c.verdict for c in self.comparisons}
        if "undecided" in verdicts:
            return "undecided"
        if verdicts == {"win"}:
            return "win on every walk"
        if verdicts == {"loss"}:
            return "loss on every walk"
        return "not on every walk"

    def to_dict(self) -> dict:
        return {"every_walk": self.every_walk,
                "walks": {w: {k: v for k, v in c.to_dict().items() if k not in ("n_boot", "level", "method")}
                          for w, c in zip(self.walks, self.comparisons)}}


def per_walk(a, b, walks: list[str] | None = None, fixed_b: bool = False, level: float = 0.95,
             pair_seeds: bool = True) -> PerWalk:
    """Each walk's ratio of seed means a / b with its seeds-only t interval (module doc)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.ndim != 2 or b.ndim != 2:
        raise UsageError(f"expected (seeds, walks) arrays, got shapes {a.shape} and {b.shape}")
    if fixed_b:
        if not np.allclose(b, b[:1]):
            raise UsageError("fixed_b: the baseline varies across its rows; a baseline without a training seed has "
                             "one row (or the same row for every seed)")
        b = np.repeat(b[:1], a.shape[0], axis=0)
    walks = list(walks) if walks is not None else [f"walk {i}" for i in range(a.shape[1])]
    if len(walks) != a.shape[1] or a.shape[1] != b.shape[1]:
        raise UsageError(f"{len(walks)} walk names for {a.shape[1]} and {b.shape[1]} scored walks")
    return PerWalk(walks, [paired_ratio(a[:, [j]], b[:, [j]], level=level, pair_seeds=pair_seeds)
                           for j in range(a.shape[1])])
