"""Is an attention map attending, or averaging? A degeneracy diagnostic for any (..., L, L) map
whose rows are non-negative weights summing to 1.

Per row i (weights a_i1 .. a_iL):
    entropy    H_i / log L,  H_i = -sum_j a_ij log a_ij      1 = uniform (averaging), 0 = one key
    spread     max_j a_ij / min_j a_ij                        1 = uniform
    tv         0.5 sum_j |a_ij - 1/L|                         total-variation distance to uniform, 0..1
``summarize`` gives their mean, min and max over rows (and windows); ``label`` says it in words.
"""

from __future__ import annotations

import numpy as np

UNIFORM_ENTROPY = 0.999
"""Mean normalised entropy above which a map is called uniform ("this attention averages")."""


def row_stats(a) -> dict[str, np.ndarray]:
    """a (..., L, L) -> {entropy, spread, tv}, each (..., L)."""
    a = np.asarray(a, dtype=np.float64)
    length = a.shape[-1]
    p = np.clip(a, 1e-300, None)
    entropy = -(a * np.log(p)).sum(-1) / np.log(length)
    spread = a.max(-1) / np.clip(a.min(-1), 1e-300, None)
    tv = 0.5 * np.abs(a - 1.0 / length).sum(-1)
    return {"entropy": entropy, "spread": spread, "tv": tv}


def summarize(a) -> dict[str, float]:
    """Mean/min/max of each row statistic over every row of ``a`` (..., L, L)."""
    out: dict[str, float] = {}
    for key, v in row_stats(a).items():
        v = v.ravel()
        out[f"{key}_mean"], out[f"{key}_min"], out[f"{key}_max"] = float(v.mean()), float(v.min()), float(v.max())
    out["uniform"] = bool(out["entropy_mean"] > UNIFORM_ENTROPY)
    return out


def label(stats: dict[str, float]) -> str:
    """Plain words for a summary: the first thing a user reads beside an attention map."""
    e, s = stats["entropy_mean"], stats["spread_mean"]
    if stats.get("uniform", e > UNIFORM_ENTROPY):
        return f"uniform: this attention averages (entropy {e:.4f} of the maximum, rows vary x{s:.4f})"
    return f"attends: rows are not uniform (entropy {e:.3f} of the maximum, rows vary x{s:.2f})"


def short_label(stats: dict[str, float]) -> str:
    """A few words for a figure title: "uniform: averages (H 1.000)" or "attends (H 0.930)"."""
    e = stats["entropy_mean"]
    return f"uniform: averages (H {e:.3f})" if stats.get("uniform", e > UNIFORM_ENTROPY) else f"attends (H {e:.3f})"
