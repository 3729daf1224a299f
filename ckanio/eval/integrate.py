"""Velocity -> trajectory.

Window k starts at frame s_k and its velocity v_k (m/s) is the mean over the W-sample window, so
it belongs to the window's centre frame c_k = s_k + W/2 (time tau_k). The trajectory is

    P_0     = p_gt[c_0]                                     (start at the ground truth)
    P_{k+1} = P_k + (v_k + v_{k+1}) / 2 * (tau_{k+1} - tau_k)   (trapezoid rule)

at the window rate, then linearly interpolated to every frame c_0 .. c_{K-1}. RoNIN uses the
rectangle rule on window start times; the trapezoid on centres removes its half-window lag.

With a live hold h_k (rad; heading fusion's LIVE, ckanio/eval/heading_fusion.py) each knot is the walk so far with the
hold taken out, turned about the start by the hold of that moment (what a phone shows as it walks):

    Q_{k+1} = Q_k + (R(-h_k) v_k + R(-h_{k+1}) v_{k+1}) / 2 * (tau_{k+1} - tau_k),   Q_0 = P_0
    P_k     = P_0 + R(h_k) (Q_k - P_0)                  R: a rotation about z (x, y turned; z as it is)
"""

from __future__ import annotations

import numpy as np

from ckanio.utils.arrays import cumulative_trapezoid
from ckanio.utils.geometry import turn_xy


def window_centres(starts: np.ndarray, window: int) -> np.ndarray:
    """(K,) start frames -> (K,) centre frames."""
    return np.asarray(starts) + window // 2


def integrate_velocity(t: np.ndarray, starts: np.ndarray, window: int, v: np.ndarray,
                       p_start: np.ndarray, live_hold: np.ndarray | None = None,
                       shown_xy: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Integrate window velocities (K, D) into per-frame positions.

    t: (N,) s, every frame of the sequence; starts: (K,) window start frames, increasing;
    p_start: (D,) position at the first window's centre; live_hold: (K,) rad, the knots as a phone shows them
    (module doc); shown_xy: (K, 2) m from the start, the knots' x, y as given (the live hold per grip,
    ckanio/eval/grip_hold.py; the rest integrated). Returns (frames (M,), positions (M, D)) for frames
    c_0 .. c_{K-1}."""
    centres = window_centres(starts, window)
    tau = t[centres]
    if live_hold is None:
        knots = p_start + cumulative_trapezoid(v, tau)
    else:
        h = np.asarray(live_hold, dtype=np.float64)
        knots = p_start + turn_xy(cumulative_trapezoid(turn_xy(v, -h), tau), h)
    if shown_xy is not None:
        knots[:, :2] = p_start[:2] + np.asarray(shown_xy, dtype=np.float64)
    frames = np.arange(centres[0], centres[-1] + 1)
    pos = np.stack([np.interp(t[frames], tau, knots[:, d]) for d in range(v.shape[1])], axis=1)
    return frames, pos
