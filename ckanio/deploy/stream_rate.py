"""The rate rule for streams (ckanio/data/resample.py's rule, sample by sample): a stream of IMU samples is brought
to the run's ``WindowConfig.rate_hz`` before it reaches the streaming estimator, in bounded memory.

    at_rate(samples, rate_hz, where) -> samples at rate_hz     samples: (t s, gyro (3,), acc (3,), q wxyz) tuples

The stream's own rate is the median sample interval of its first ``PROBE`` samples. Within 1 % of the run's rate
(RATE_TOLERANCE) the samples pass unchanged. Below it, the stream is interpolated onto the clock t0 + k / rate_hz:
gyro and acc linearly, the orientation by slerp between neighbouring samples (exactly ``to_rate``'s interpolation;
upsampling adds samples but no information). Above it, the stream is refused with one line: going down needs the
low-pass filter of ``to_rate`` over the signal, which a stream estimator does not hold; resample the log first.
A run trained before the rate rule (``rate_hz`` None) gets its stream unchanged.
"""

from __future__ import annotations

import itertools
from typing import Iterable, Iterator

import numpy as np

from ckanio.data.resample import RATE_TOLERANCE
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import quat_slerp

PROBE = 50
"""Samples that measure the stream's rate (0.25 s at 200 Hz, 0.5 s at 100 Hz)."""


def stream_rate(times: list[float]) -> float:
    dt = np.diff(np.asarray(times, np.float64))
    dt = dt[dt > 0]
    return float(1.0 / np.median(dt)) if len(dt) else float("nan")


def at_rate(samples: Iterable, rate_hz: float | None, where: str = "stream") -> Iterator[tuple]:
    """``samples`` on the run's clock (module doc); DataError naming ``where`` when the stream's rate is too high."""
    it = iter(samples)
    head = list(itertools.islice(it, PROBE))
    if rate_hz is None or len(head) < 2:
        yield from head
        yield from it
        return
    native = stream_rate([s[0] for s in head])
    if not np.isfinite(native):
        raise DataError(where, "the first samples' timestamps do not increase: no sample rate can be read")
    if abs(native - rate_hz) <= RATE_TOLERANCE * rate_hz:
        yield from head
        yield from it
        return
    if native > rate_hz:
        raise DataError(where, f"the stream runs at {native:.4g} Hz, above the model's {rate_hz:g} Hz: going down in "
                               "rate needs a low-pass over the whole signal; resample the log first "
                               "(ckanio/data/resample.py to_rate)")
    yield from _upsample(itertools.chain(head, it), rate_hz)


def _upsample(samples: Iterator[tuple], rate_hz: float) -> Iterator[tuple]:
    prev = next(samples)
    t0, k = float(prev[0]), 0
    for cur in samples:
        ta, tb = float(prev[0]), float(cur[0])
        if tb <= ta:
            prev = cur
            continue
        while t0 + k / rate_hz <= tb + 1e-12:
            t = t0 + k / rate_hz
            w = (t - ta) / (tb - ta)
            gyro = (1 - w) * np.asarray(prev[1], np.float64) + w * np.asarray(cur[1], np.float64)
            acc = (1 - w) * np.asarray(prev[2], np.float64) + w * np.asarray(cur[2], np.float64)
            q = quat_slerp(np.array([t]), np.array([ta, tb]), np.stack([np.asarray(prev[3], np.float64),
                                                                        np.asarray(cur[3], np.float64)]))[0]
            yield t, gyro, acc, q
            k += 1
        prev = cur
