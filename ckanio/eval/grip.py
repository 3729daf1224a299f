"""Grip changes: where a walk's phone is put somewhere else (the hand, a pocket, a bag, a swinging arm), read from
its orientation alone, so that heading fusion can take one hold per grip (``--heading-fusion grip``,
ckanio/eval/heading_fusion.py). Between the windows and the fused velocities: orientation -> grip segments -> holds.

Per window k of one walk (K windows, centres tau_k s):

    u_k = the mean over the window of the world's up in the device's frame, R_k^T z, made unit    (the phone's tilt)
    a_k = the angle (deg) between the mean of u over the windows in [tau_k - HALF_S, tau_k) and over [tau_k,
          tau_k + HALF_S): how much the tilt changed at tau_k; 0 where either side is shorter than HALF_S
    cuts: the largest a_k above THRESHOLD_DEG first, each at least 2 HALF_S from every cut already taken

Segment j is the windows between cut j and cut j + 1. A grip change that keeps the tilt (a phone turned about the
vertical in a flat hand) is not seen; the causal hold (a time constant) follows it instead.

THRESHOLD_DEG = 30 by design from round nine's measurements (benchmarks/grip_changes.py, docs/one-hold-per-walk.md):
over the four real OxIOD walks (one grip each) a_k stays under 12.4 deg, away from the placement changes of
generator v6's 30 walks under 17.6, and 92 of their 102 placement changes exceed 30.
"""

from __future__ import annotations

import numpy as np

from ckanio.eval.heading_fusion import hold_terms
from ckanio.utils.geometry import quat_conj, quat_rotate

THRESHOLD_DEG = 30.0
HALF_S = 2.0


def device_up(q_world_device: np.ndarray) -> np.ndarray:
    """(N, 3): the world's up seen from the device, R^T z, for orientations ``q_world_device`` (N, 4)."""
    return quat_rotate(quat_conj(np.asarray(q_world_device, np.float64)), np.array([[0.0, 0.0, 1.0]]))


def window_up(q_world_device: np.ndarray, starts: np.ndarray, window: int) -> np.ndarray:
    """(K, 3) unit: u_k of the module doc, the mean of ``device_up`` over each window [s_k, s_k + window)."""
    c = np.concatenate([np.zeros((1, 3)), np.cumsum(device_up(q_world_device), axis=0)])
    u = c[np.asarray(starts) + window] - c[np.asarray(starts)]
    return u / np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-12)


def tilt_change(q_world_device: np.ndarray, starts: np.ndarray, window: int, tau: np.ndarray) -> np.ndarray:
    """(K,) deg: a_k of the module doc, for windows starting at ``starts`` (K,) of ``window`` samples, centred at
    ``tau`` (K,) s, on a walk with orientation ``q_world_device`` (N, 4)."""
    u = window_up(q_world_device, starts, window)
    cu = np.concatenate([np.zeros((1, 3)), np.cumsum(u, axis=0)])
    tau = np.asarray(tau, np.float64)
    lo, hi = np.searchsorted(tau, tau - HALF_S), np.searchsorted(tau, tau + HALF_S)
    k = np.arange(len(tau))
    full = (tau - HALF_S >= tau[0]) & (tau + HALF_S <= tau[-1])
    before, after = cu[k] - cu[lo], cu[hi] - cu[k]
    cos = np.sum(before * after, axis=1) / np.maximum(np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1),
                                                      1e-12)
    return np.where(full, np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))), 0.0)


def grip_segments(q_world_device: np.ndarray, starts: np.ndarray, window: int, tau: np.ndarray,
                  threshold_deg: float = THRESHOLD_DEG) -> np.ndarray:
    """(K,) int: each window's grip segment, 0, 1, ... in time order (module doc)."""
    a = tilt_change(q_world_device, starts, window, tau)
    tau = np.asarray(tau, np.float64)
    cuts: list[int] = []
    for k in np.argsort(-a, kind="stable"):
        if a[k] <= threshold_deg:
            break
        if all(abs(tau[k] - tau[c]) >= 2 * HALF_S for c in cuts):
            cuts.append(int(k))
    segment = np.zeros(len(tau), dtype=np.int64)
    for c in cuts:
        segment[c:] += 1
    return segment


def hold_change(v_model: np.ndarray, psi: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """(K,) deg: the tilt change's halves applied to the hold instead of the tilt: the angle between the
    speed-weighted mean of the model's direction against the phone's heading (heading_fusion.py's terms
    s_k exp(i (theta_k - psi_k)), from window velocities ``v_model`` (K, D >= 2) and headings ``psi`` (K,) rad) over
    [tau_k - HALF_S, tau_k) and over [tau_k, tau_k + HALF_S); 0 where either side is shorter or holds no speed. A
    measurement (benchmarks/grip_changes.py --run): whether the model's own directions show a grip change that the
    tilt does not; no cut reads it."""
    tau = np.asarray(tau, np.float64)
    c = np.concatenate([[0j], np.cumsum(hold_terms(v_model, psi))])
    lo, hi = np.searchsorted(tau, tau - HALF_S), np.searchsorted(tau, tau + HALF_S)
    k = np.arange(len(tau))
    before, after = c[k] - c[lo], c[hi] - c[k]
    ok = (tau - HALF_S >= tau[0]) & (tau + HALF_S <= tau[-1]) & (np.abs(before) > 0) & (np.abs(after) > 0)
    return np.where(ok, np.degrees(np.abs(np.angle(after * np.conj(np.where(ok, before, 1.0))))), 0.0)
