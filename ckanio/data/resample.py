"""One rate rule for every reader: a run's sequences are brought to its ``WindowConfig.rate_hz`` before
windowing, so a window of W samples is always W / rate_hz seconds, whatever the dataset's native rate
(RoNIN, RIDI, TLIO at 200 Hz; OxIOD and RNIN at 100 Hz; the synthetic generator at either).

How (``to_rate``), on the new clock t' = t0 + k / rate_hz over the sequence's span:
    gyro, acc, p_world, v_world   linear interpolation (np.interp, per channel)
    q_world_device                slerp between neighbouring samples (shortest arc)
Going down in rate, gyro and acc are first low-passed (windowed sinc, cutoff 0.4 x the new rate), so what
lies above the new Nyquist frequency does not fold back. Going up adds samples but no information:
a 100 Hz walk at 200 Hz holds what it held at 100 Hz, with straight lines between the old samples; a model
trained at 200 Hz sees smoother signals than its training data had (said in the sequence's meta, and the
sim-to-real study measures both ways: docs/real-walks.md).
A sequence already within 1 % of the rate is returned unchanged; ``rate_hz = None`` keeps native rates.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ckanio.data.sequence import ImuSequence
from ckanio.utils.geometry import quat_slerp

RATE_TOLERANCE = 0.01


CUTOFF = 0.4
"""Low-pass cutoff before going down in rate, as a fraction of the new rate (Nyquist is 0.5)."""


def _lowpass(x: np.ndarray, native_hz: float, rate_hz: float) -> np.ndarray:
    """Windowed-sinc FIR (Hamming, 8 new-rate periods each side) with cutoff CUTOFF * rate_hz, per channel."""
    fc = CUTOFF * rate_hz / native_hz  # cycles per native sample
    r = int(np.ceil(8 * native_hz / rate_hz))
    n = np.arange(-r, r + 1)
    k = 2 * fc * np.sinc(2 * fc * n) * np.hamming(2 * r + 1)
    k /= k.sum()
    xp = np.concatenate([np.repeat(x[:1], r, 0), x, np.repeat(x[-1:], r, 0)])
    return np.stack([np.convolve(xp[:, j], k, mode="valid") for j in range(x.shape[1])], axis=1)


def to_rate(seq: ImuSequence, rate_hz: float | None) -> ImuSequence:
    """``seq`` on a uniform clock at ``rate_hz`` (module doc); unchanged when already there or rate_hz is None."""
    if rate_hz is None:
        return seq
    native = seq.rate_hz
    if abs(native - rate_hz) <= RATE_TOLERANCE * rate_hz:
        return seq
    t_new = seq.t[0] + np.arange(int(np.floor((seq.t[-1] - seq.t[0]) * rate_hz)) + 1) / rate_hz
    gyro, acc = seq.gyro, seq.acc
    if rate_hz < native:
        gyro, acc = _lowpass(gyro, native, rate_hz), _lowpass(acc, native, rate_hz)

    def lin(x: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(t_new, seq.t, x[:, j]) for j in range(x.shape[1])], axis=1)

    meta = {**seq.meta, "resampled": f"{native:.4g} Hz -> {rate_hz:g} Hz (linear; slerp for the orientation"
                                     + (f"; low-passed at {CUTOFF * rate_hz:g} Hz first" if rate_hz < native else "") + ")"}
    return replace(seq, t=t_new, gyro=lin(gyro), acc=lin(acc), q_world_device=quat_slerp(t_new, seq.t, seq.q_world_device),
                   p_world=lin(seq.p_world), v_world=None if seq.v_world is None else lin(seq.v_world), meta=meta)
