"""Paired comparison of two methods on the same test walks over several training seeds.

    paired_ratio(a, b) -> Comparison(ratio, ci_low, ci_high, n_walks, n_seeds_a, n_seeds_b, df, ...)

``a`` and ``b`` are (S, W) arrays: the metric (ATE, RTE, ...) of each training seed (rows) on each
test walk (columns), the SAME walks in the same order for both methods: walks and seeds are
crossed. The statistic is the ratio of means, mean(a) / mean(b) (< 1: a has the smaller error).

The design and its variance. With walk difficulty shared by both methods, a method x walk effect
(some walks suit one method), a method x seed effect (a lucky initialisation) and a residual, the
log ratio's variance has two parts that shrink with different counts,

    Var(log r) ~ V_walk / W + V_seed / S        (1)

V_walk from the walks (the same walks for every seed and both methods: the walk-to-walk variation
of a's advantage does NOT shrink with S) and V_seed from the seeds (paired when both methods were
trained with the same seed values). Drawing walks afresh for each seed slot, as this module's
bootstrap did until 2026-12-16, divides the first term by S as well: on planted crossed studies its
95 % interval covered the truth in 78 % of them.

Two intervals (``method``):
- "t" (the default, chosen by measurement: benchmarks/interval_coverage.py): (1) estimated from the
  linearised per-cell contributions z = a/mean(a) - b/mean(b) (delta method for the log of a ratio of
  means) by a two-way decomposition: walk means (W - 1 df), seed means (S - 1 df, or each method's own
  seeds when they are not paired), minus the residual counted in both; Welch-Satterthwaite degrees of
  freedom; log r +- t(df) * se. With 3 seeds the seed part has 2 df, which the t quantile (4.3) carries
  honestly; a percentile bootstrap cannot (3 seeds have 10 distinct resamples).
- "bootstrap": the corrected crossed bootstrap (walks drawn once per replicate and shared by every seed
  and both methods; seeds paired, stretched by sqrt(S/(S-1))). It under-covers with few seeds (88 % at
  3 seeds) and is kept for comparison.

A verdict needs ``MIN_SEEDS`` seeds on both sides: with one seed the seed-to-seed variation is unknown
(the interval then holds the walks' part only and the verdict is "undecided"). A ratio whose interval
holds 1 is a tie. tests/test_stats.py checks the coverage on planted crossed studies.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from ckanio.utils.errors import UsageError

N_BOOT = 2000
MIN_SEEDS = 3
"""Seeds each method needs for a verdict (coverage measured at 2, 3 and 5: benchmarks/interval_coverage.py; 2 seeds with 50 walks covered 91 %)."""
METHODS = ("t", "bootstrap")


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
    df: float = float("inf")
    """Degrees of freedom of the t interval (inf for the bootstrap)."""
    method: str = "t"
    paired_seeds: bool = True

    @property
    def decided(self) -> bool:
        return min(self.n_seeds_a, self.n_seeds_b) >= MIN_SEEDS or self.ci_low == self.ci_high == self.ratio == 1.0

    @property
    def verdict(self) -> str:
        """"win" (a's error is lower, the interval excludes 1), "loss", "tie", or "undecided" (too few seeds)."""
        if not self.decided:
            return "undecided"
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


def _betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta I_x(a, b) by its continued fraction (modified Lentz; Numerical Recipes
    6.4); scipy is not a dependency."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    if x > (a + 1) / (a + b + 2):
        return 1.0 - _betainc(b, a, 1.0 - x)
    lbeta = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
    front = math.exp(lbeta + a * math.log(x) + b * math.log1p(-x)) / a
    tiny = 1e-300
    f, c, d = 1.0, 1.0, 0.0
    for i in range(400):
        m = i // 2
        if i == 0:
            num = 1.0
        elif i % 2 == 0:
            num = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        else:
            num = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
        d = 1.0 + num * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + num / (c if abs(c) > tiny else tiny)
        f *= c * d
        if abs(1.0 - c * d) < 1e-14:
            break
    return front * (f - 1.0)


def t_cdf(t: float, df: float) -> float:
    """P(T <= t) for Student's t with ``df`` degrees of freedom (real df allowed)."""
    tail = 0.5 * _betainc(df / 2, 0.5, df / (df + t * t))
    return 1.0 - tail if t >= 0 else tail


def t_quantile(p: float, df: float) -> float:
    """Student t quantile, by bisection on ``t_cdf``; the normal quantile for df = inf."""
    if not math.isfinite(df) or df > 1e7:
        return math.sqrt(2) * _erfinv(2 * p - 1)
    lo, hi = -1.0, 1.0
    while t_cdf(lo, df) > p:
        lo *= 2
    while t_cdf(hi, df) < p:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if t_cdf(mid, df) < p else (lo, mid)
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


def _erfinv(y: float) -> float:
    lo, hi = -10.0, 10.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.erf(mid) < y else (lo, mid)
    return 0.5 * (lo + hi)


def _two_way(z: np.ndarray) -> tuple[float, float, float]:
    """(walk part, seed part, residual part) of Var(mean z) for a (S, W) array: var of the walk means / W,
    var of the seed means / S, and the residual mean square / (S W) that both of them hold."""
    s, w = z.shape
    walk_means, seed_means = z.mean(axis=0), z.mean(axis=1)
    vw = walk_means.var(ddof=1) / w if w > 1 else 0.0
    vs = seed_means.var(ddof=1) / s if s > 1 else 0.0
    if s > 1 and w > 1:
        resid = z - walk_means[None] - seed_means[:, None] + z.mean()
        ve = (resid ** 2).sum() / ((s - 1) * (w - 1)) / (s * w)
    else:
        ve = 0.0
    return float(vw), float(vs), float(ve)


def _satterthwaite(parts: list[tuple[float, float]]) -> float:
    """Welch-Satterthwaite df of a sum of variance parts [(v, df)]."""
    total = sum(v for v, _ in parts)
    denom = sum(v * v / d for v, d in parts if d > 0 and v > 0)
    return total * total / denom if denom > 0 else float("inf")


def log_ratio_variance(a: np.ndarray, b: np.ndarray, paired: bool) -> tuple[float, float]:
    """(variance of log(mean a / mean b), its df) by the two-way decomposition (module doc, (1))."""
    za, zb = a / a.mean(), b / b.mean()
    if paired:
        vw, vs, ve = _two_way(za - zb)
        seed_parts = [(vs, a.shape[0] - 1)]
    else:  # the walks are shared (their part is of the difference); each method's seeds are its own
        (sa, w), sb = a.shape, b.shape[0]
        walk_diff = za.mean(axis=0) - zb.mean(axis=0)
        vw = walk_diff.var(ddof=1) / w if w > 1 else 0.0
        _, vsa, vea = _two_way(za)
        _, vsb, veb = _two_way(zb)
        seed_parts, ve = [(vsa, sa - 1), (vsb, sb - 1)], vea + veb
    w = a.shape[1]
    seed_total = sum(v for v, _ in seed_parts)
    # the residual is in both parts; take it out once where that leaves the seed part non-negative
    correction = min(ve, seed_total) if seed_total > 0 else 0.0
    var = vw + seed_total - correction
    scale = (seed_total - correction) / seed_total if seed_total > 0 else 0.0
    df = _satterthwaite([(vw, w - 1)] + [(v * scale, d) for v, d in seed_parts])
    return max(var, 0.0), df


def paired_ratio(a, b, n_boot: int = N_BOOT, seed: int = 0, level: float = 0.95, pair_seeds: bool = True,
                 method: str = "t") -> Comparison:
    """Ratio of means a / b with its interval (module doc). ``pair_seeds`` (as many seeds on both sides, row i of
    a and b the same training seed value): the seed part is of the paired difference, so compare(A, A) is 1 [1, 1]."""
    if method not in METHODS:
        raise UsageError(f"unknown interval method {method!r}; choose from {', '.join(METHODS)}")
    a, b = _check(a, "a"), _check(b, "b")
    if a.shape[1] != b.shape[1]:
        raise UsageError(f"the methods were scored on different numbers of test walks ({a.shape[1]} vs {b.shape[1]})")
    if (a <= 0).any() or (b <= 0).any():
        raise UsageError("a ratio of errors needs positive errors (a zero or negative value was given)")
    (sa, w), sb = a.shape, b.shape[0]
    paired = pair_seeds and sa == sb
    ratio = float(a.mean() / b.mean())
    alpha = (1 - level) / 2
    if method == "bootstrap":
        lo, hi = _crossed_bootstrap(a, b, paired, n_boot, seed, alpha)
        return Comparison(ratio, lo, hi, w, sa, sb, n_boot, level, float("inf"), method, paired)
    var, df = log_ratio_variance(a, b, paired)
    if var == 0.0:
        return Comparison(ratio, ratio, ratio, w, sa, sb, 0, level, df, method, paired)
    half = t_quantile(1 - alpha, df) * math.sqrt(var)
    return Comparison(ratio, ratio * math.exp(-half), ratio * math.exp(half), w, sa, sb, 0, level, df, method, paired)


def _inflate_seeds(x: np.ndarray) -> np.ndarray:
    """Stretch each seed's deviation from the mean by sqrt(S/(S-1)) (Davison & Hinkley 1997, sec. 3.8)."""
    s = x.shape[0]
    if s < 2:
        return x
    m = x.mean(axis=1, keepdims=True)
    return x + (np.sqrt(s / (s - 1)) - 1) * (m - m.mean())


def _crossed_bootstrap(a, b, paired: bool, n_boot: int, seed: int, alpha: float) -> tuple[float, float]:
    """Percentile interval of the crossed bootstrap: per replicate one draw of W walks shared by every seed and
    both methods, and seed draws (one index for both methods when paired)."""
    (sa, w), sb = a.shape, b.shape[0]
    a, b = _inflate_seeds(a), _inflate_seeds(b)
    rng = np.random.default_rng(seed)
    walks = rng.integers(0, w, size=(n_boot, 1, w))
    seeds_a = rng.integers(0, sa, size=(n_boot, sa, 1))
    seeds_b = seeds_a if paired else rng.integers(0, sb, size=(n_boot, sb, 1))
    boot = a[seeds_a, walks].mean(axis=(1, 2)) / b[seeds_b, walks].mean(axis=(1, 2))
    lo, hi = np.quantile(boot, [alpha, 1 - alpha])
    return float(lo), float(hi)


def mean_interval(a, n_boot: int = N_BOOT, seed: int = 0, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high) of the mean of a (S, W) array: the t interval on the log of the mean with the same
    two-way variance (walk means and seed means, residual counted once)."""
    a = _check(a, "a")
    if (a <= 0).any():
        raise UsageError("a mean interval on the log scale needs positive values")
    s, w = a.shape
    vw, vs, ve = _two_way(a / a.mean())
    correction = min(ve, vs)
    var = vw + vs - correction
    m = float(a.mean())
    if var <= 0:
        return m, m, m
    df = _satterthwaite([(vw, w - 1), (vs - correction, s - 1)])
    half = t_quantile(1 - (1 - level) / 2, df) * math.sqrt(var)
    return m, m * math.exp(-half), m * math.exp(half)


def variance_parts(a, b) -> tuple[float, float]:
    """(V_walk, V_seed) of (1) for walks_needed, from a paired study (a, b: (S, W), the same seed values): W times the
    walk part and S times the seed part of paired_ratio's variance (the residual counted once, in the seed part)."""
    a, b = _check(a, "a"), _check(b, "b")
    if a.shape != b.shape:
        raise UsageError(f"variance_parts needs a paired study (same seeds and walks), got {a.shape} and {b.shape}")
    s, w = a.shape
    vw, vs, ve = _two_way(a / a.mean() - b / b.mean())
    return w * vw, s * max(vs - min(ve, vs), 0.0)


def walks_needed(rel_half_width: float, v_walk: float, v_seed: float, seeds: int, level: float = 0.95) -> int | None:
    """Test walks for an interval of +-``rel_half_width`` (0.1 = +-10 %) on the ratio at ``seeds`` seeds, from the
    per-walk and per-seed variances of (1) (``v_walk`` = W Var_walk-part, ``v_seed`` = S Var_seed-part). None when
    the seeds alone are too many (more walks cannot get there)."""
    target = math.log1p(rel_half_width)
    for w in range(2, 100001):
        df = _satterthwaite([(v_walk / w, w - 1), (v_seed / seeds, seeds - 1)])
        if t_quantile(1 - (1 - level) / 2, df) * math.sqrt(v_walk / w + v_seed / seeds) <= target:
            return w
        if w > 50 and t_quantile(1 - (1 - level) / 2, max(df, 1.0)) * math.sqrt(v_seed / seeds) > target:
            return None
    return None
