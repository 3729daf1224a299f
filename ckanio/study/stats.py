"""Paired comparison of two methods on the same test walks over several training seeds.

    paired_ratio(a, b) -> Comparison(ratio, ci_low, ci_high, n_walks, n_seeds_a, n_seeds_b, ...)

``a`` and ``b`` are (S, W) arrays: the metric (ATE, RTE, ...) of each training seed (rows) on each
test walk (columns), the SAME walks in the same order for both methods. The statistic is the
ratio of means, mean(a) / mean(b) (< 1: a has the smaller error). Its 95 % interval is a
hierarchical, paired percentile bootstrap (``n_boot`` >= 2,000 resamples, seeded): each resample
draws, for each of max(S_a, S_b) seed slots, one seed of a and one of b (the same seed value for
both when both have the same seeds, ``pair_seeds``; otherwise independently) and then, within that slot, W walks with replacement that
both methods share (the pairing: a hard walk is hard for both). Before resampling, each seed's
deviation from the mean is stretched by sqrt(S/(S-1)) (see ``_inflate_seeds``): with 3 seeds the
plain bootstrap covered the truth in 90 % of planted studies, this one in ~95 %. A ratio whose
interval holds 1 is a tie. tests/test_stats.py checks the coverage on planted studies whose true ratio is known.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ckanio.utils.errors import UsageError

N_BOOT = 2000


@dataclass
class Comparison:
    ratio: float
    ci_low: float
    ci_high: float
    n_walks: int
    n_seeds_a: int
    n_seeds_b: int
    n_boot: int
    level: float

    @property
    def verdict(self) -> str:
        """"win" (a's error is lower, the interval excludes 1), "loss", or "tie"."""
        if self.ci_high < 1.0:
            return "win"
        if self.ci_low > 1.0:
            return "loss"
        return "tie"

    @property
    def half_width(self) -> float:
        """Half the interval's width relative to the ratio (0.1 = +-10 %)."""
        return 0.5 * (self.ci_high - self.ci_low) / self.ratio if self.ratio else float("inf")

    def to_dict(self) -> dict:
        return {**asdict(self), "verdict": self.verdict, "half_width": self.half_width}


def _check(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim == 1:
        x = x[None]
    if x.ndim != 2 or x.size == 0:
        raise UsageError(f"{name}: expected a (seeds, walks) array of the metric, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise UsageError(f"{name}: holds NaN or Inf")
    return x


def _inflate_seeds(x: np.ndarray) -> np.ndarray:
    """Resampling S seeds with replacement gives their means a variance (S-1)/S too small (2/3 at
    3 seeds, where most of the uncertainty lies); stretching each seed's deviation from the mean
    by sqrt(S/(S-1)) first restores it (Davison & Hinkley 1997, sec. 3.8, the two-stage bootstrap)."""
    s = x.shape[0]
    if s < 2:
        return x
    m = x.mean(axis=1, keepdims=True)
    return x + (np.sqrt(s / (s - 1)) - 1) * (m - m.mean())


def paired_ratio(a, b, n_boot: int = N_BOOT, seed: int = 0, level: float = 0.95, pair_seeds: bool = True) -> Comparison:
    """Ratio of means a / b with its hierarchical paired bootstrap interval (see module doc).
    ``pair_seeds`` (with as many seeds on both sides, row i of a and b being the same training seed
    value): draw one seed index for both methods in each slot, so compare(A, A) is exactly 1."""
    a, b = _check(a, "a"), _check(b, "b")
    if a.shape[1] != b.shape[1]:
        raise UsageError(f"the methods were scored on different numbers of test walks ({a.shape[1]} vs {b.shape[1]})")
    (sa, w), sb = a.shape, b.shape[0]
    ratio = float(a.mean() / b.mean())
    a, b = _inflate_seeds(a), _inflate_seeds(b)
    rng = np.random.default_rng(seed)
    slots = max(sa, sb)
    seeds_a = rng.integers(0, sa, size=(n_boot, slots))
    seeds_b = seeds_a if (pair_seeds and sa == sb) else rng.integers(0, sb, size=(n_boot, slots))
    walks = rng.integers(0, w, size=(n_boot, slots, w))
    boot_a = a[seeds_a[:, :, None], walks].mean(axis=(1, 2))
    boot_b = b[seeds_b[:, :, None], walks].mean(axis=(1, 2))
    boot = boot_a / boot_b
    alpha = (1 - level) / 2
    lo, hi = np.quantile(boot, [alpha, 1 - alpha])
    return Comparison(ratio, float(lo), float(hi), w, sa, sb, n_boot, level)


def mean_interval(a, n_boot: int = N_BOOT, seed: int = 0, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high) of the mean of a (S, W) array: the same hierarchical bootstrap (seeds,
    stretched as in ``paired_ratio``, then walks within each)."""
    a = _check(a, "a")
    s, w = a.shape
    x = _inflate_seeds(a)
    rng = np.random.default_rng(seed)
    seeds = rng.integers(0, s, size=(n_boot, s))
    walks = rng.integers(0, w, size=(n_boot, s, w))
    boot = x[seeds[:, :, None], walks].mean(axis=(1, 2))
    alpha = (1 - level) / 2
    lo, hi = np.quantile(boot, [alpha, 1 - alpha])
    return float(a.mean()), float(lo), float(hi)
