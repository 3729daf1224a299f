"""The gait's forward-vertical phase: how far the forward acceleration leads the vertical at the step frequency.

It tells forward from backward: walking backwards turns the forward acceleration's sign, a 180 deg shift. Real walkers
are inverted pendulums, slowest at the top of each step, so the forward acceleration leads the vertical by about
90 deg (the four OxIOD walks: +78 to +80 deg); a world whose walkers differ teaches a network to walk real walks
backwards (ckanio/data/synthetic/motion.py, version 5; docs/walking-short.md, round five).

Per walking window (``WINDOW_S`` s every ``HOP_S`` s, mean ground-truth speed over ``WALKING_M_S``):

    u        the window's mean horizontal velocity direction (ground truth)
    a_fwd    the world-frame specific force along u, its window mean removed          (m/s^2)
    a_z      the vertical specific force, its mean removed                           (m/s^2)
    k        the peak of |A_z| (Hann window, zero-padded to NFFT_S s) in STEP_BAND_HZ
    c        A_fwd(k) conj(A_z(k)) / |A_fwd(k) A_z(k)|                              (unit complex)

``surge_phase`` gives the angle of the mean of c (deg; positive: the forward acceleration leads) and its length, the
phase coherence (1: every window has the same phase).
"""

from __future__ import annotations

import numpy as np

WINDOW_S = 4.0
HOP_S = 2.0
NFFT_S = 32.0
STEP_BAND_HZ = (1.0, 2.6)
WALKING_M_S = 0.5


def window_phases(acc_world: np.ndarray, v_xy: np.ndarray, rate_hz: float) -> np.ndarray:
    """(N, 3) world-frame specific force and (N, 2) ground-truth horizontal velocity -> (W,) unit complex c per
    walking window (module doc)."""
    win, hop = int(round(WINDOW_S * rate_hz)), int(round(HOP_S * rate_hz))
    nfft = int(round(NFFT_S * rate_hz))
    freqs = np.fft.rfftfreq(nfft, 1.0 / rate_hz)
    band = np.flatnonzero((freqs >= STEP_BAND_HZ[0]) & (freqs <= STEP_BAND_HZ[1]))
    taper = np.hanning(win)
    out = []
    for a in range(0, len(acc_world) - win + 1, hop):
        vm = v_xy[a:a + win].mean(axis=0)
        speed = float(np.linalg.norm(vm))
        if speed < WALKING_M_S:
            continue
        fwd = acc_world[a:a + win, :2] @ (vm / speed)
        up = acc_world[a:a + win, 2]
        f_fwd = np.fft.rfft((fwd - fwd.mean()) * taper, nfft)
        f_up = np.fft.rfft((up - up.mean()) * taper, nfft)
        k = band[np.argmax(np.abs(f_up[band]))]
        c = f_fwd[k] * np.conj(f_up[k])
        out.append(c / max(abs(c), 1e-12))
    return np.asarray(out, dtype=complex)


def surge_phase(acc_world: np.ndarray, v_xy: np.ndarray, rate_hz: float) -> dict:
    """{"phase_deg", "coherence", "windows"} of one walk (module doc); NaN phase where no window walks."""
    c = window_phases(acc_world, v_xy, rate_hz)
    if not len(c):
        return {"phase_deg": float("nan"), "coherence": float("nan"), "windows": 0}
    m = c.mean()
    return {"phase_deg": float(np.degrees(np.angle(m))), "coherence": float(abs(m)), "windows": int(len(c))}


def sequence_surge_phase(seq) -> dict:
    """``surge_phase`` of an ImuSequence: its world-frame acc and the gradient of its ground-truth positions."""
    v = np.gradient(seq.p_world[:, :2], seq.t, axis=0)
    return surge_phase(seq.features()[:, 3:6], v, 1.0 / float(np.median(np.diff(seq.t))))
