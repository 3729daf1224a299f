"""ImuSequence: one recording, in the units and frames every other module assumes.

Frames: the *device* frame is the IMU's own; the *world* frame is gravity-aligned, z up, with an
arbitrary yaw per sequence. Orientation ``q_world_device`` is a unit quaternion in (w, x, y, z)
order that takes device-frame vectors into the world frame (see ``ckanio.utils.geometry``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ckanio.data.walk_amplitude import walk_scaled
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import GRAVITY_M_S2, device_heading, quat_rotate


@dataclass
class ImuSequence:
    """A time-synchronised IMU recording with ground truth.

    Shapes: N samples. All arrays float64.
    """

    name: str
    """Sequence name, unique within a dataset."""
    t: np.ndarray
    """(N,) timestamps in seconds, strictly increasing."""
    gyro: np.ndarray
    """(N, 3) angular velocity in the device frame, rad/s, calibrated."""
    acc: np.ndarray
    """(N, 3) specific force in the device frame, m/s^2, gravity included (reads +g up at rest)."""
    q_world_device: np.ndarray
    """(N, 4) orientation estimate used to rotate the IMU into the world frame, wxyz."""
    p_world: np.ndarray
    """(N, 3) ground-truth position in the world frame, metres."""
    v_world: np.ndarray | None = None
    """(N, 3) ground-truth velocity in the world frame, m/s, where the source provides it."""
    source: str = ""
    """Where it came from (file path), for error messages."""
    meta: dict = field(default_factory=dict)
    """Free-form extras (device, placement labels, ...); plain JSON types only."""

    @property
    def n(self) -> int:
        return int(self.t.shape[0])

    @property
    def rate_hz(self) -> float:
        """Median sample rate in Hz."""
        return float(1.0 / np.median(np.diff(self.t)))

    @property
    def duration_s(self) -> float:
        return float(self.t[-1] - self.t[0])

    def features(self, remove_gravity: bool = False, forward_axis: bool = False,
                 heading: bool = False, amplitude_horizon_s: float | None = None,
                 amplitude_axes: str = "all") -> np.ndarray:
        """The network input: (N, 6) float32 ``[gyro_world, acc_world]``.

        ``remove_gravity`` subtracts g from the world z axis of acc (the paper's "w/o gravity");
        ``forward_axis`` appends the device's y axis in the world frame, 3 channels (``WindowConfig.forward_axis``);
        ``heading`` then appends the device's heading (geometry.device_heading: its twist about z, as a horizontal
        unit vector), 3 channels (``WindowConfig.device_heading``); ``amplitude_horizon_s`` first takes the walker's
        own amplitude out of acc (``WindowConfig.amplitude_horizon_s``, ckanio/data/walk_amplitude.py; over the
        ``amplitude_axes``).
        """
        gyro_w = quat_rotate(self.q_world_device, self.gyro)
        acc_w = quat_rotate(self.q_world_device, self.acc)
        if amplitude_horizon_s is not None:
            acc_w = walk_scaled(acc_w, self.rate_hz, amplitude_horizon_s, amplitude_axes)
        if remove_gravity:
            acc_w[:, 2] -= GRAVITY_M_S2
        parts = [gyro_w, acc_w]
        if forward_axis:
            parts.append(quat_rotate(self.q_world_device, np.broadcast_to([0.0, 1.0, 0.0], (self.n, 3))))
        if heading:
            parts.append(device_heading(self.q_world_device))
        return np.concatenate(parts, axis=1).astype(np.float32)

    def validate(self, min_samples: int = 2) -> "ImuSequence":
        """Check shapes, finiteness, monotonic time and unit quaternions. Raises DataError."""
        where = self.source or self.name
        n = self.t.shape[0] if self.t.ndim == 1 else -1
        if n < 0:
            raise DataError(where, f"timestamps must be 1-D, got shape {self.t.shape}")
        shapes = {"gyro": (self.gyro, 3), "acc": (self.acc, 3), "q_world_device": (self.q_world_device, 4),
                  "p_world": (self.p_world, 3)}
        if self.v_world is not None:
            shapes["v_world"] = (self.v_world, 3)
        for key, (arr, k) in shapes.items():
            if arr.shape != (n, k):
                raise DataError(where, f"{key} has shape {arr.shape}, expected ({n}, {k})")
        if n < min_samples:
            raise DataError(where, f"sequence has {n} samples, fewer than the {min_samples} needed")
        for key, arr in [("t", self.t)] + [(k, a) for k, (a, _) in shapes.items()]:
            bad = ~np.isfinite(arr)
            if bad.any():
                first = int(np.argwhere(bad.reshape(n, -1).any(axis=1))[0, 0])
                raise DataError(where, f"{key} has {int(bad.sum())} NaN/Inf values (first at sample {first})")
        dt = np.diff(self.t)
        if (dt <= 0).any():
            i = int(np.argmax(dt <= 0))
            raise DataError(where, f"timestamps are not strictly increasing (sample {i + 1}: "
                                   f"{self.t[i + 1]:.6f} s after {self.t[i]:.6f} s)")
        norms = np.linalg.norm(self.q_world_device, axis=1)
        if np.abs(norms - 1.0).max() > 1e-3:
            i = int(np.argmax(np.abs(norms - 1.0)))
            raise DataError(where, f"orientation quaternion {i} has norm {norms[i]:.4g}, expected 1")
        return self
