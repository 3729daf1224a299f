"""Streaming inference: IMU samples in as they arrive, a velocity and a position out per new window.

    odo = StreamingOdometry(model, window=200, stride=10)
    for t, gyro, acc, q in samples:            # device-frame gyro rad/s, acc m/s^2 (+g up), q wxyz world<-device
        for est in odo.push(t, gyro, acc, q):  # one Estimate every `stride` samples once a window is full
            print(est.t, est.v, est.p)

Memory is bounded: a ring of ``history * window + 1`` feature rows (6 float32 each) and nothing per
sample else. The features are built exactly as ``ImuSequence.features`` builds them (rotated
into the world frame by q; g subtracted from world z when the run was trained without gravity), and
the positions are the trapezoid integration of ckanio/eval/integrate.py between window centres,
starting at ``p0``. The same model on the same samples therefore gives the velocities of the
batch path: identical to predicting one window at a time, and within 1e-4 m/s of batches of 1024
(float32 convolutions sum in another order per batch size; measured 2.3e-5; tests/test_speed.py).

``read_imu_csv(path)`` reads an IMU log incrementally (one row at a time, never the whole file):
columns ``t, gx, gy, gz, ax, ay, az, qw, qx, qy, qz`` (header line required).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import torch

from ckanio.data.walk_amplitude import RunningWalkGain, apply_gain
from ckanio.data.windows import input_channels
from ckanio.eval.grip import device_up
from ckanio.eval.heading_fusion import Hold
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import GRAVITY_M_S2, device_heading, quat_rotate, turn_xy

CSV_COLUMNS = ("t", "gx", "gy", "gz", "ax", "ay", "az", "qw", "qx", "qy", "qz")


@dataclass
class Estimate:
    t: float
    """Time of the window's centre sample, s."""
    v: np.ndarray
    """(D,) mean world-frame velocity of the window, m/s."""
    p: np.ndarray
    """(D,) integrated position at the window's centre, m (from p0)."""


class StreamingOdometry:
    def __init__(self, model: torch.nn.Module, window: int = 200, stride: int = 10, history: int = 1,
                 remove_gravity: bool = False, p0=None, backend=None, forward_axis: bool = False,
                 device_heading: bool = False, heading_fusion_s: Hold | None = None,
                 amplitude_horizon_s: float | None = None, rate_hz: float = 200.0,
                 amplitude_axes: str = "all") -> None:
        self.model, self.window, self.stride, self.history = model.eval(), window, stride, history
        self.remove_gravity, self.backend, self.forward_axis = remove_gravity, backend, forward_axis
        self.device_heading = device_heading
        self.gain = None                            # the walker's amplitude out (ckanio/data/walk_amplitude.py)
        if amplitude_horizon_s is not None:
            self.gain = RunningWalkGain(rate_hz, amplitude_horizon_s, amplitude_axes)
        self.size = history * window + 1          # a window is read one sample after it is full (as in batch)
        self.ring = np.zeros((self.size, input_channels(forward_axis, device_heading)), np.float32)
        self.times = np.zeros(window, np.float64)   # the last `window` timestamps (for the centre time)
        self.fusion = None                          # heading fusion (ckanio/eval/heading_fusion.py): the filter and
        self.live = False                           # the live hold: positions turned by it (ckanio/eval/integrate.py)
        self.grip = False                           # the live hold per grip (ckanio/eval/grip_hold.py): its positions
        if heading_fusion_s is not None:            # the phone's heading (and up) over the last `window + 1` samples
            from ckanio.eval.grip_hold import GripHoldFilter
            from ckanio.eval.heading_fusion import LIVE, LIVE_GRIP, HoldFilter
            self.grip = heading_fusion_s == LIVE_GRIP
            self.fusion = GripHoldFilter() if self.grip else HoldFilter(heading_fusion_s)
            self.headings = np.zeros((window + 1, 5 if self.grip else 2), np.float64)
            self.live = heading_fusion_s == LIVE
        self.count = 0                              # samples seen
        self.p0 = p0
        self.p: np.ndarray | None = None
        self.last: tuple[float, np.ndarray] | None = None

    def push(self, t: float, gyro, acc, q) -> list[Estimate]:
        """Add one sample; returns the estimates it completes (zero or one)."""
        q = np.asarray(q, np.float64)[None]
        parts = [quat_rotate(q, np.asarray(gyro, np.float64)[None])[0], quat_rotate(q, np.asarray(acc, np.float64)[None])[0]]
        if self.gain is not None:
            parts[1] = apply_gain(parts[1][None], np.array([self.gain.push(parts[1])]))[0]
        if self.forward_axis:
            parts.append(quat_rotate(q, np.array([[0.0, 1.0, 0.0]]))[0])
        if self.device_heading:
            parts.append(device_heading(q)[0])
        row = np.concatenate(parts)
        if self.remove_gravity:
            row[5] -= GRAVITY_M_S2
        self.ring[self.count % self.size] = row
        self.times[self.count % self.window] = t
        if self.fusion is not None:
            row = device_heading(q)[0, :2]
            if self.grip:
                row = np.concatenate([row, device_up(q)[0]])
            self.headings[self.count % (self.window + 1)] = row
        self.count += 1
        start = self.count - self.window - 1     # batch windows start at s with s + W < N: one sample beyond
        if start < 0 or start % self.stride:
            return []
        return [self._estimate(start)]

    def _input(self, start: int) -> np.ndarray:
        """(6, history * window) for the window starting at ``start`` (earlier rows repeat the first)."""
        idx = np.arange(start - (self.history - 1) * self.window, start + self.window)
        idx = np.maximum(idx, 0) % self.size
        return self.ring[idx].T

    @torch.no_grad()
    def _estimate(self, start: int) -> Estimate:
        x = torch.from_numpy(np.ascontiguousarray(self._input(start)))[None]
        v = (self.backend(x) if self.backend is not None else self.model(x)).numpy()[0].astype(np.float64)
        t_centre = float(self.times[(start + self.window // 2) % self.window])
        hold, shown_xy = 0.0, None
        if self.fusion is not None:  # the window's own samples, start .. start + window - 1 (its heading, as in batch)
            h = self.headings[(start + np.arange(self.window)) % (self.window + 1)].sum(axis=0)
            if self.grip:
                v, hold, shown_xy = self.fusion.step(v, float(np.arctan2(h[1], h[0])), t_centre,
                                                     h[2:] / max(float(np.linalg.norm(h[2:])), 1e-12))
            else:
                v, hold = self.fusion.step(v, float(np.arctan2(h[1], h[0])), t_centre)
        u = turn_xy(v, -hold) if self.live else v      # integrated: the live hold taken out (ckanio/eval/integrate.py)
        if self.p is None:
            self.start = np.zeros(len(v)) if self.p0 is None else np.asarray(self.p0, np.float64)[:len(v)].copy()
            self.p = self.start.copy()
        else:
            t_prev, u_prev = self.last
            self.p = self.p + 0.5 * (u + u_prev) * (t_centre - t_prev)
        self.last = (t_centre, u)
        shown = self.start + turn_xy(self.p - self.start, hold) if self.live else self.p.copy()
        if shown_xy is not None:
            shown[:2] = self.start[:2] + shown_xy
        return Estimate(t_centre, v, shown)


def read_imu_csv(path: str | Path) -> Iterator[tuple[float, np.ndarray, np.ndarray, np.ndarray]]:
    """Yield (t, gyro, acc, q) row by row from an IMU CSV (see module doc); DataError on bad rows."""
    path = Path(path)
    if not path.is_file():
        raise DataError(path, "IMU CSV does not exist")
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        missing = [c for c in CSV_COLUMNS if c not in header]
        if missing:
            raise DataError(path, f"IMU CSV lacks column(s) {', '.join(missing)} (needs {', '.join(CSV_COLUMNS)})")
        col = [header.index(c) for c in CSV_COLUMNS]
        last_t = -np.inf
        for line_no, row in enumerate(reader, start=2):
            try:
                v = np.array([float(row[i]) for i in col])
            except (ValueError, IndexError):
                raise DataError(path, f"line {line_no}: not {len(CSV_COLUMNS)} numbers") from None
            if not np.isfinite(v).all() or v[0] <= last_t:
                raise DataError(path, f"line {line_no}: NaN/Inf or a time not after the previous one")
            last_t = v[0]
            yield float(v[0]), v[1:4], v[4:7], v[7:11] / np.linalg.norm(v[7:11])


def write_imu_csv(seq, path: str | Path) -> Path:
    """An ImuSequence as an IMU CSV of CSV_COLUMNS (for tests and for feeding other tools)."""
    from ckanio.storage.atomic import atomic_write_bytes

    rows = np.column_stack([seq.t, seq.gyro, seq.acc, seq.q_world_device])
    body = "\n".join(",".join(repr(float(v)) for v in r) for r in rows)
    atomic_write_bytes(Path(path), (",".join(CSV_COLUMNS) + "\n" + body + "\n").encode())
    return Path(path)
