"""Two array helpers used across the core: evenly spaced indices, and the cumulative trapezoid integral."""

from __future__ import annotations

import numpy as np


def evenly_spaced(n: int, k: int, interior: bool = False) -> np.ndarray:
    """Up to ``k`` distinct indices spread evenly over range(n), first and last included (sorted, int).
    ``interior=True``: ``k`` indices strictly inside, the ends left out (k + 2 points, ends dropped)."""
    if n <= 0 or k <= 0:
        return np.zeros(0, dtype=int)
    if interior:
        return np.unique(np.linspace(0, n - 1, k + 2)[1:-1].round().astype(int))
    return np.unique(np.linspace(0, n - 1, min(k, n)).round().astype(int))


def cumulative_trapezoid(y: np.ndarray, t: np.ndarray | None = None, dt: float | None = None) -> np.ndarray:
    """Cumulative trapezoid integral of ``y`` (K, ...) along axis 0, from 0 at the first sample, same shape:
    out[k] = sum_{j<k} (y[j] + y[j+1]) / 2 * (t[j+1] - t[j]); sample times ``t`` (K,) or a constant step ``dt``."""
    y = np.asarray(y, dtype=np.float64)
    out = np.zeros_like(y)
    if len(y) < 2:
        return out
    if (t is None) == (dt is None):
        raise ValueError("cumulative_trapezoid takes one of t or dt")
    step = np.diff(np.asarray(t, dtype=np.float64)) if t is not None else np.full(len(y) - 1, float(dt))
    step = step.reshape((-1,) + (1,) * (y.ndim - 1))
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * step, axis=0)
    return out
