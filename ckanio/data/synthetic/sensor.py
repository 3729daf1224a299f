"""The ideal IMU of a moving device, and a consumer-phone error model on top of it.

Ideal signals from true attitude q_world_device (N, 4) and body acceleration a_world (N, 3):
    gyro_device = angular velocity in the device frame, from q^-1(t-dt) * q(t+dt) (central, 2nd order)
    acc_device  = R_world_device^T (a_world + g z_up)   (specific force: +g up at rest)

Errors per device: constant bias, bias random walk, white noise; accelerometer scale error.
Orientation estimate: like Android's game rotation vector, the true attitude seen from an
arbitrary-yaw frame whose yaw drifts slowly (a constant rate plus a random walk).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ckanio.utils.geometry import (
    GRAVITY_M_S2,
    quat_conj,
    quat_from_yaw,
    quat_mul,
    quat_rotate,
    quat_to_rotvec,
)


@dataclass
class NoiseConfig:
    gyro_noise_rad_s: float = 0.004
    """White noise per sample (200 Hz), rad/s."""
    gyro_bias_rad_s: float = 0.005
    """Std of the constant gyro bias per axis, rad/s."""
    gyro_bias_walk_rad_s2: float = 2e-5
    """Bias random walk, rad/s per sqrt(s)."""
    acc_noise_m_s2: float = 0.04
    """White noise per sample, m/s^2."""
    acc_bias_m_s2: float = 0.05
    """Std of the constant accelerometer bias per axis, m/s^2."""
    acc_bias_walk_m_s3: float = 2e-4
    """Bias random walk, m/s^2 per sqrt(s)."""
    acc_scale_std: float = 0.005
    """Std of the accelerometer scale factor error per axis."""
    yaw_drift_deg_min: float = 0.5
    """Std of the orientation estimate's constant yaw drift rate, deg/min."""
    yaw_walk_deg_sqrt_s: float = 0.02
    """Yaw random walk of the orientation estimate, deg per sqrt(s)."""
    calib_error_frac: float = 0.1
    """The calibration written to info.json misses the true bias by this fraction."""


def ideal_gyro(q_world_device: np.ndarray, dt: float) -> np.ndarray:
    """(N, 4) -> (N, 3) device-frame angular velocity, rad/s."""
    q = q_world_device
    out = np.empty((q.shape[0], 3))
    out[1:-1] = quat_to_rotvec(quat_mul(quat_conj(q[:-2]), q[2:])) / (2 * dt)
    out[0] = quat_to_rotvec(quat_mul(quat_conj(q[0]), q[1])) / dt
    out[-1] = quat_to_rotvec(quat_mul(quat_conj(q[-2]), q[-1])) / dt
    return out


def ideal_acc(q_world_device: np.ndarray, a_world: np.ndarray) -> np.ndarray:
    """(N, 4), (N, 3) -> (N, 3) device-frame specific force, m/s^2."""
    f_world = a_world + np.array([0.0, 0.0, GRAVITY_M_S2])
    return quat_rotate(quat_conj(q_world_device), f_world)


def _random_walk(n: int, dt: float, sigma: float, rng: np.random.Generator) -> np.ndarray:
    return np.cumsum(rng.normal(0.0, sigma * np.sqrt(dt), size=(n, 3)), axis=0)


@dataclass
class SensorErrors:
    gyro_bias: np.ndarray     # (N, 3) rad/s, constant part + walk
    acc_bias: np.ndarray      # (N, 3) m/s^2
    acc_scale: np.ndarray     # (3,) measured = true / scale + bias
    gyro_bias0: np.ndarray    # (3,) constant part (what a calibration would estimate)
    acc_bias0: np.ndarray     # (3,)


def corrupt(gyro: np.ndarray, acc: np.ndarray, dt: float, cfg: NoiseConfig,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, SensorErrors]:
    """Apply the phone error model. Returns measured gyro, measured acc, and the errors used."""
    n = gyro.shape[0]
    gb0 = rng.normal(0.0, cfg.gyro_bias_rad_s, 3)
    ab0 = rng.normal(0.0, cfg.acc_bias_m_s2, 3)
    scale = 1.0 + rng.normal(0.0, cfg.acc_scale_std, 3)
    gb = gb0 + _random_walk(n, dt, cfg.gyro_bias_walk_rad_s2, rng)
    ab = ab0 + _random_walk(n, dt, cfg.acc_bias_walk_m_s3, rng)
    gyro_m = gyro + gb + rng.normal(0.0, cfg.gyro_noise_rad_s, (n, 3))
    acc_m = acc / scale + ab + rng.normal(0.0, cfg.acc_noise_m_s2, (n, 3))
    return gyro_m, acc_m, SensorErrors(gb, ab, scale, gb0, ab0)


def game_rotation_vector(q_true: np.ndarray, dt: float, cfg: NoiseConfig,
                         rng: np.random.Generator) -> np.ndarray:
    """An orientation estimate with arbitrary start yaw and slow yaw drift, (N, 4) wxyz."""
    n = q_true.shape[0]
    t = np.arange(n) * dt
    rate = np.deg2rad(rng.normal(0.0, cfg.yaw_drift_deg_min)) / 60.0
    walk = np.cumsum(rng.normal(0.0, np.deg2rad(cfg.yaw_walk_deg_sqrt_s) * np.sqrt(dt), n))
    yaw = rng.uniform(-np.pi, np.pi) + rate * t + walk
    return quat_mul(quat_from_yaw(yaw), q_true)
