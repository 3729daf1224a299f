"""Planted crossed studies: per-walk errors of two methods whose true ratio is known, in the real design
(every test walk scored under every training seed of both methods). For the coverage tests of
ckanio/study/stats.py and benchmarks/interval_coverage.py.

    log err[m, s, w] = mu_m + difficulty_w + (method x walk)_{m,w} + (method x seed)_{m,s} + resid_{m,s,w}

All effects are independent normals (sd in log error). Each method has the same variance components, so
the ratio of the population means E[a] / E[b] is exactly exp(mu_a - mu_b) = ``ratio``.
"""

from __future__ import annotations

import numpy as np


def planted_crossed(rng: np.random.Generator, seeds: int, walks: int, ratio: float = 1.0, sd_walk: float = 0.3,
                    sd_seed: float = 0.1, sd_difficulty: float = 0.5, sd_resid: float = 0.1,
                    base_m: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """(a, b): (seeds, walks) errors of two methods, E[a] / E[b] = ``ratio``."""
    difficulty = rng.normal(0, sd_difficulty, walks)

    def method(mu: float) -> np.ndarray:
        log = (mu + difficulty[None] + rng.normal(0, sd_walk, walks)[None] + rng.normal(0, sd_seed, seeds)[:, None]
               + rng.normal(0, sd_resid, (seeds, walks)))
        return np.exp(log)

    return method(np.log(base_m) + np.log(ratio)), method(np.log(base_m))


def coverage(n_studies: int, seeds: int, walks: int, ratio: float, method: str = "t", seed: int = 0,
             n_boot: int = 1000, **effects) -> dict:
    """Share of planted studies whose 95 % interval holds ``ratio``, and share whose interval excludes 1."""
    from ckanio.study.stats import paired_ratio
    rng = np.random.default_rng(seed)
    hold = excl = 0
    widths = []
    for i in range(n_studies):
        a, b = planted_crossed(rng, seeds, walks, ratio, **effects)
        c = paired_ratio(a, b, n_boot=n_boot, seed=i, method=method)
        hold += c.ci_low <= ratio <= c.ci_high
        excl += not (c.ci_low <= 1.0 <= c.ci_high)
        widths.append(c.half_width)
    return {"seeds": seeds, "walks": walks, "ratio": ratio, "method": method, "studies": n_studies,
            "coverage": hold / n_studies, "excludes_1": excl / n_studies, "median_half_width": float(np.median(widths))}


def planted_walks(rng: np.random.Generator, seeds: int, walk_ratios, fixed_b: bool = False, sd_seed: float = 0.1,
                  sd_resid: float = 0.1, sd_difficulty: float = 0.5, base_m: float = 2.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(a, b): (seeds, walks) errors whose ratio of seed-population means on walk w is exactly ``walk_ratios[w]``
    (each walk's own truth, for ckanio/study/per_walk.py). Per walk a difficulty shared by both methods; per seed
    and method a seed effect, per cell a residual (sd in log error). ``fixed_b``: b has no seed (a closed form):
    one row, its log error the walk's difficulty alone; a's log mean is then lowered by its lognormal bias
    (sd_seed^2 + sd_resid^2) / 2 so that E_s[a_w] / b_w is still the walk's truth."""
    r = np.asarray(walk_ratios, dtype=np.float64)
    walks = len(r)
    difficulty = np.log(base_m) + rng.normal(0, sd_difficulty, walks)

    def noisy() -> np.ndarray:
        return rng.normal(0, sd_seed, seeds)[:, None] + rng.normal(0, sd_resid, (seeds, walks))

    if fixed_b:
        bias = 0.5 * (sd_seed ** 2 + sd_resid ** 2)
        return np.exp(difficulty + np.log(r) - bias + noisy()), np.exp(difficulty)[None]
    return np.exp(difficulty + np.log(r) + noisy()), np.exp(difficulty + noisy())


def per_walk_coverage(n_studies: int, seeds: int, walk_ratios, fixed_b: bool = False, seed: int = 0,
                      **effects) -> dict:
    """Over planted studies: the share of per-walk 95 % intervals that hold their walk's truth, and the share of
    studies whose verdict is "win on every walk" (its false-claim rate where some truth is >= 1)."""
    from ckanio.study.per_walk import per_walk
    rng = np.random.default_rng(seed)
    truth = np.asarray(walk_ratios, dtype=np.float64)
    hold = claims = 0
    for _ in range(n_studies):
        a, b = planted_walks(rng, seeds, truth, fixed_b, **effects)
        pw = per_walk(a, b, fixed_b=fixed_b)
        hold += sum(c.ci_low <= t <= c.ci_high for c, t in zip(pw.comparisons, truth))
        claims += pw.every_walk == "win on every walk"
    return {"seeds": seeds, "walk_ratios": truth.tolist(), "fixed_b": fixed_b, "studies": n_studies,
            "coverage": hold / (n_studies * len(truth)), "win_on_every_walk": claims / n_studies}
