"""The walker's own step amplitude taken out, its changes within the walk kept: ``--amplitude-horizon-s T``
(``WindowConfig.amplitude_horizon_s``; None, the default, leaves the input as recorded).

Why (issue "Real phones, round two"; docs/the-walkers-own-amplitude.md): the per-window amplitude normalisation
(ckanio/models/amplitude.py, the demo's method) scales every window to one amplitude, so a walker who carries the
phone steadily is not read as slow (OxIOD's user 1), but it also takes away how one walker's amplitude changes with
their speed. On the four OxIOD walks, 5-s blocks, the vertical acceleration's std follows the walker's speed on
every walk (correlation 0.40-0.84), the cadence hardly (0.22-0.33; benchmarks/within_walk_cues.json): user 2 walks
faster with longer steps at one cadence, which the per-window normalisation cannot see. This map divides the world-frame specific force's
deviation from gravity by the walker's RMS deviation over the last T seconds instead of the window's:

    a_w (N, 3)  world-frame specific force, m/s^2 (+g up at rest);  d_i = a_w,i - g e_z;  e_i = |d_i|^2
    sample i counts (walking) where the mean of e over (i - m, i] exceeds FLOOR^2   m = round(1 s * rate)
    r_i^2 = mean of e_j over the counted j in (i - n, i]                      n = round(T * rate): causal
    k_i = REF / sqrt(r_i^2 + FLOOR^2)       (REF / FLOOR before any sample counts)
    a_w,i' = g e_z + k_i d_i

A whole second is walking or not (standing, e is the sensor's noise, about 0.05^2), so every sample of a step
counts, its low points too, and k d does not depend on the hand's scale; standing samples do not count, so a stop
keeps the walking gain.

It is causal (the stream computes the same k from the samples it has seen: ``RunningWalkGain``), needs nothing but
the IMU, and commutes with every rotation about z (e is a norm). Gyro and the other channels are untouched. Gravity
subtracted afterwards where the run was trained without it (``remove_gravity``). Our choice: no paper does this; the
horizon (30 s) spans a few dozen strides and is shorter than every synthetic walk; REF and FLOOR are declared here
and are the per-window normalisation's too.

The bounce's form (``--amplitude-axes vertical``, ``WindowConfig.amplitude_axes``): the same gate (a sample walks by
its 3-axis e), the RMS over the vertical deviation only, e_z,i = d_i,z^2:

    r_i^2 = mean of e_z,j over the counted j in (i - n, i];   k_i = REF / sqrt(r_i^2 + FLOOR^2)

so the walk's vertical deviation comes out at REF and the horizontal keeps its ratio to it. Why (round fifteen,
docs/read-at-every-heading.md): within a walk the bounce's log std follows the speed on every OxIOD walk (0.43-0.99 per
m/s) and in the world (hand-held 0.79), where the horizontal acceleration does not on user 1's walks (-0.38, 0.00;
user 2 0.44-0.48): read against the walk's bounce, a window's amplitude means the same speed change for both users.
ckanio/models/amplitude.py's ``bounce`` reads it per window.
"""

from __future__ import annotations

import numpy as np

from ckanio.utils.geometry import GRAVITY_M_S2

REF_M_S2 = 1.5
"""The amplitude a step is scaled to, m/s^2: this map's and the per-window normalisation's (ckanio/models/amplitude.py
explains the value)."""
FLOOR_M_S2 = 0.3
"""Below this RMS deviation a sample (here) or a window (there) is standing still: the sensor's noise is about 0.05."""

GATE_S = 1.0
"""Seconds of the causal mean that says whether a sample is walking."""
DEFAULT_HORIZON_S = 30.0
"""The horizon the benchmarks train with (benchmarks/sim_to_real.py ``--walk-amplitude-polar``)."""
AXES = ("all", "vertical")
"""``--amplitude-axes``: the walker's RMS over the three axes' deviation (the default) or over the vertical's (the
bounce)."""


def horizon_samples(horizon_s: float, rate_hz: float) -> int:
    """n: the samples of one horizon (at least 1). ValueError for a horizon that is not a positive number."""
    if not np.isfinite(horizon_s) or horizon_s <= 0:
        raise ValueError(f"the amplitude horizon must be a positive number of seconds, got {horizon_s!r}")
    return max(1, int(round(float(horizon_s) * float(rate_hz))))


def check_axes(axes: str) -> None:
    """ValueError unless ``axes`` is one of AXES."""
    if axes not in AXES:
        raise ValueError(f"the amplitude axes must be one of {', '.join(AXES)}, got {axes!r}")


def deviation_energy(acc_w: np.ndarray) -> np.ndarray:
    """(N,) e = |a_w - g e_z|^2 (m^2/s^4) of world-frame specific forces (N, 3)."""
    d = np.asarray(acc_w, dtype=np.float64).copy()
    d[:, 2] -= GRAVITY_M_S2
    return np.einsum("ij,ij->i", d, d)


def vertical_energy(acc_w: np.ndarray) -> np.ndarray:
    """(N,) e_z = (a_w,z - g)^2 (m^2/s^4): the bounce's part of ``deviation_energy``."""
    return (np.asarray(acc_w, dtype=np.float64)[:, 2] - GRAVITY_M_S2) ** 2


def walk_gain(acc_w: np.ndarray, rate_hz: float, horizon_s: float, axes: str = "all") -> np.ndarray:
    """(N,) k_i of the module doc for world-frame specific forces ``acc_w`` (N, 3) sampled at ``rate_hz``; ``axes``
    "vertical": the bounce's form (the gate still reads all three axes)."""
    check_axes(axes)
    e = deviation_energy(acc_w)
    measured = e if axes == "all" else vertical_energy(acc_w)
    n, m = horizon_samples(horizon_s, rate_hz), horizon_samples(GATE_S, rate_hz)
    hi = np.arange(1, len(e) + 1)
    s = np.concatenate([[0.0], np.cumsum(e)])
    recent = (s[hi] - s[np.maximum(0, hi - m)]) / np.minimum(hi, m)
    counted = recent > FLOOR_M_S2 ** 2
    s = np.concatenate([[0.0], np.cumsum(np.where(counted, measured, 0.0))])
    c = np.concatenate([[0], np.cumsum(counted)])
    lo = np.maximum(0, hi - n)
    count = c[hi] - c[lo]
    r2 = np.where(count > 0, (s[hi] - s[lo]) / np.maximum(count, 1), 0.0)
    return REF_M_S2 / np.sqrt(r2 + FLOOR_M_S2 ** 2)


def apply_gain(acc_w: np.ndarray, k: np.ndarray) -> np.ndarray:
    """a_w' = g e_z + k (a_w - g e_z): (N, 3) from (N, 3) and (N,)."""
    out = np.asarray(acc_w, dtype=np.float64).copy()
    out[:, 2] -= GRAVITY_M_S2
    out *= np.asarray(k, dtype=np.float64)[:, None]
    out[:, 2] += GRAVITY_M_S2
    return out


def walk_scaled(acc_w: np.ndarray, rate_hz: float, horizon_s: float, axes: str = "all") -> np.ndarray:
    """``acc_w`` (N, 3) with the walker's amplitude (``axes`` "vertical": bounce) over the last ``horizon_s`` taken
    out (module doc)."""
    return apply_gain(acc_w, walk_gain(acc_w, rate_hz, horizon_s, axes))


class RunningWalkGain:
    """k_i one sample at a time, as ``walk_gain`` computes it over the whole walk (to float64 rounding): rings of the
    last m samples' e (the gate) and of the last n samples' counted e, with their running sums. Memory: m + n floats
    and n flags."""

    def __init__(self, rate_hz: float, horizon_s: float, axes: str = "all") -> None:
        check_axes(axes)
        self.vertical = axes == "vertical"
        self.n, self.m = horizon_samples(horizon_s, rate_hz), horizon_samples(GATE_S, rate_hz)
        self.recent = np.zeros(self.m, np.float64)
        self.e = np.zeros(self.n, np.float64)
        self.counted = np.zeros(self.n, bool)
        self.i, self.recent_total, self.total, self.count = 0, 0.0, 0.0, 0

    def push(self, acc_w_row: np.ndarray) -> float:
        """The gain k of this sample (its world-frame specific force (3,)), itself included in the horizon."""
        row = np.asarray(acc_w_row, np.float64)[None]
        e = float(deviation_energy(row)[0])
        measured = float(vertical_energy(row)[0]) if self.vertical else e
        g = self.i % self.m
        self.recent_total += e - self.recent[g]
        self.recent[g] = e
        ok = self.recent_total / min(self.i + 1, self.m) > FLOOR_M_S2 ** 2
        slot = self.i % self.n
        if self.counted[slot]:                     # the sample leaving the horizon
            self.total -= self.e[slot]
            self.count -= 1
        self.e[slot], self.counted[slot] = (measured if ok else 0.0), ok
        if ok:
            self.total += measured
            self.count += 1
        self.i += 1
        r2 = self.total / self.count if self.count else 0.0
        return float(REF_M_S2 / np.sqrt(max(r2, 0.0) + FLOOR_M_S2 ** 2))
