"""The yaw drift of a phone's orientation, read from its magnetometer: a steady drift rate about the vertical, the
part of an attitude without a magnetic reference ("z vertical, yaw arbitrary", as CoreMotion's and Android's game
rotation vector) that a gyro's leftover bias leaves. Between the dataset file and the sequence: the reader corrects
the orientation before anything else sees it (``oxiod-mag``, ckanio/data/formats/oxiod.py).

Per sample k of one walk (time t_k s from its first sample):

    m_k      the magnetometer, device frame (uT; any constant scale)
    R_k      the attitude, device to its world (z up, yaw arbitrary)
    h_k      = (R_k m_k)_x + i (R_k m_k)_y              the field's horizontal part in that world
    A        = arg sum_{k < n_ref} g_k h_k              the field's azimuth over the reference (alignment) seconds
    e_k      = arg(h_k exp(-iA)), unwrapped over the kept samples     how far the world has turned since then   rad
    g_k      = 1 where | |m_k| / median_{k < n_ref} |m_k| - 1 | < GATE, else 0 (a disturbed field says nothing)
    w_k      = g_k |h_k|                                                 (a weak horizontal field says little)
    tau_k    = t_k - ref_s / 2                          the reference's mid-time, where the alignment holds
    b_k      = sum_{j <= k} w_j e_j tau_j / (sum_{j <= k} w_j tau_j^2 + lambda)      the drift rate        rad/s
    lambda   = median_{k < n_ref}(w) rate_hz prior_s^3 / 3   a prior of zero drift worth prior_s seconds of field
    d_k      = b_k tau_k                                the drift at k                                      rad
    R'_k     = Rz(-d_k) R_k                             the corrected attitude

Causal (d_k reads samples 0..k and the reference seconds; the alignment reads the same seconds) and one-parameter
(the prior's weight; the drift model is a constant rate, not a compass). The model is ours, chosen on the four OxIOD walks (the only
walks here with a magnetometer) before any model was scored on it, so its figures there are not out of sample
(docs/speed-without-the-hand.md): indoors the field's azimuth is disturbed by tens
of degrees from place to place, so a compass that follows it (a low-pass of e_k) trades a slow drift for a fast
wander, while a rate fitted over the whole walk so far averages the places out. On the four walks
(benchmarks/device_heading.json) CoreMotion's heading drifts against the walking direction at 0.65, 0.21, -0.10 and
0.03 deg/s; the rates read here by each walk's end are -0.72, -0.15, +0.25 and +0.05 (the attitude's turn, the
opposite sign): right on user 1's walks, a drift that is not there on user 2's first.
"""

from __future__ import annotations

import numpy as np

from ckanio.utils.geometry import rot_z

GATE = 0.2
"""Samples whose field strength is off the reference's median by more than this fraction are not read."""
PRIOR_S = 30.0
"""Seconds of field the zero-drift prior is worth (the estimate starts at zero and settles over about this long)."""


def field_drift(R_world_device: np.ndarray, mag_device: np.ndarray, n_ref: int) -> tuple[np.ndarray, np.ndarray]:
    """(e (N,) rad, w (N,)): how far the field's horizontal azimuth has turned in the attitude's world since the first
    ``n_ref`` samples, and each sample's weight (module doc; w = 0 where the sample is not read)."""
    R, m = np.asarray(R_world_device, dtype=np.float64), np.asarray(mag_device, dtype=np.float64)
    if R.shape != (len(m), 3, 3) or m.shape[1:] != (3,):
        raise ValueError(f"need R (N, 3, 3) and the magnetometer (N, 3), got {R.shape} and {m.shape}")
    n_ref = int(np.clip(n_ref, 1, len(m)))
    mw = np.einsum("nij,nj->ni", R, m)
    h = mw[:, 0] + 1j * mw[:, 1]
    strength = np.linalg.norm(m, axis=1)
    ref = np.median(strength[:n_ref])
    kept = (np.abs(strength / ref - 1.0) < GATE) & (np.abs(h) > 0) if ref > 0 else np.zeros(len(m), bool)
    w = np.where(kept, np.abs(h), 0.0)
    e = np.zeros(len(m))
    if w[:n_ref].sum() > 0:
        turned = np.angle(h * np.exp(-1j * np.angle(np.sum(h[:n_ref][kept[:n_ref]]))))  # sum g h: weights |h|
        idx = np.flatnonzero(kept)
        e[idx] = np.unwrap(turned[idx])
        # the samples not read carry the last kept value (their weight is 0: it only keeps e readable)
        last = np.maximum.accumulate(np.where(kept, np.arange(len(m)), 0))
        e = np.where(kept, e, e[last])
    else:
        w[:] = 0.0
    return e, w


def drift_rate(R_world_device: np.ndarray, mag_device: np.ndarray, rate_hz: float, ref_s: float,
               prior_s: float = PRIOR_S) -> tuple[np.ndarray, np.ndarray]:
    """(d (N,) rad, b (N,) rad/s): the attitude's yaw drift at each sample and the drift rate read so far, for a walk
    at ``rate_hz`` whose alignment reads its first ``ref_s`` seconds (module doc)."""
    n = len(mag_device)
    n_ref = int(round(ref_s * rate_hz))
    e, w = field_drift(R_world_device, mag_device, n_ref)
    tau = np.arange(n) / rate_hz - min(ref_s, n / rate_hz) / 2.0
    ref = w[:n_ref][w[:n_ref] > 0]
    lam = (np.median(ref) if len(ref) else 1.0) * rate_hz * prior_s ** 3 / 3.0
    b = np.cumsum(w * e * tau) / (np.cumsum(w * tau * tau) + lam)
    return b * tau, b


def corrected(R_world_device: np.ndarray, drift: np.ndarray) -> np.ndarray:
    """Rz(-d_k) R_k: the attitude with its yaw drift taken out."""
    return rot_z(-np.asarray(drift)) @ np.asarray(R_world_device)


__all__ = ["GATE", "PRIOR_S", "corrected", "drift_rate", "field_drift"]
