"""The ideal IMU of a moving device, and a consumer-phone error model on top of it.

Ideal signals from true attitude q_world_device (N, 4) and body acceleration a_world (N, 3):
    gyro_device = angular velocity in the device frame, from q^-1(t-dt) * q(t+dt) (central, 2nd order)
    acc_device  = R_world_device^T (a_world + g z_up)   (specific force: +g up at rest)

Errors per device: constant bias, bias random walk, white noise; accelerometer scale error. White noise is
given per sample at 200 Hz and scaled by sqrt(rate / 200) at other rates (the same noise density).
Version 2's white noise is twice the datasheet density of a common phone IMU (Bosch BMI160: gyro
0.007 deg/s/sqrt(Hz), accelerometer 180 ug/sqrt(Hz)), for the phone's own vibration and mounting:
gyro 2.4e-4 rad/s/sqrt(Hz) -> 0.0025 rad/s, acc 3.5e-3 m/s^2/sqrt(Hz) -> 0.035 m/s^2 per sample at 200 Hz.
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
    gyro_noise_rad_s: float = 0.0025
    """White noise per sample at 200 Hz, rad/s (version 1: 0.004)."""
    gyro_bias_rad_s: float = 0.005
    """Std of the constant gyro bias per axis, rad/s."""
    gyro_bias_walk_rad_s2: float = 2e-5
    """Bias random walk, rad/s per sqrt(s)."""
    acc_noise_m_s2: float = 0.035
    """White noise per sample at 200 Hz, m/s^2 (version 1: 0.04)."""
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
    vibration_acc_m_s2: float = 1.0
    """Version 2: std of the phone's broadband shake while walking (3-15 Hz), m/s^2 (``walking_vibration``)."""
    vibration_gyro_rad_s: float = 0.3
    """The same for the gyro, rad/s (version 2: 0.18; versions 3 and 4: 0.3, versions.py says why)."""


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
    white = np.sqrt(1.0 / (200.0 * dt))  # the same noise density at any rate
    gyro_m = gyro + gb + rng.normal(0.0, cfg.gyro_noise_rad_s * white, (n, 3))
    acc_m = acc / scale + ab + rng.normal(0.0, cfg.acc_noise_m_s2 * white, (n, 3))
    return gyro_m, acc_m, SensorErrors(gb, ab, scale, gb0, ab0)


VIBRATION_BAND_HZ = (3.0, 15.0)


def _band_noise(n: int, dt: float, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) Gaussian noise band-limited to VIBRATION_BAND_HZ (FFT mask), unit std per axis."""
    x = rng.normal(size=(n, 3))
    spec = np.fft.rfft(x, axis=0)
    f = np.fft.rfftfreq(n, dt)
    spec[(f < VIBRATION_BAND_HZ[0]) | (f > VIBRATION_BAND_HZ[1])] = 0.0
    y = np.fft.irfft(spec, n=n, axis=0)
    return y / max(float(y.std()), 1e-12)


def walking_vibration(walking: np.ndarray, dt: float, cfg: NoiseConfig, rng: np.random.Generator,
                      acc_gain: np.ndarray | None = None,
                      gyro_gain: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Version 2: the broadband shake of a carried phone while its carrier walks, (N, 3) gyro and acc to add.

    Real handheld walks (the realism report: OxIOD) show a floor of about 0.05 (m/s^2)^2/Hz in the |acc|
    spectrum from 3 to 10 Hz and 0.002 (rad/s)^2/Hz in the gyro's, four orders of magnitude above the
    sensor's own noise: heel strikes, the hand's tremor and grip. It is modelled as band-limited noise of
    the configured std, times a per-walker factor U(0.5, 1.5), fading with the gait. Its displacement is
    under a millimetre, so the ground truth does not carry it (the one place signals and positions are
    not integrated from each other; tests/test_synthetic_physics.py's tolerance covers it)."""
    n = walking.shape[0]
    k = rng.uniform(0.5, 1.5) * walking[:, None]  # ``walking`` may carry the placement's gain (placement.SHAKE_GAIN)
    gyro, acc = k * cfg.vibration_gyro_rad_s * _band_noise(n, dt, rng), k * cfg.vibration_acc_m_s2 * _band_noise(n, dt, rng)
    # version 4: a steady hand passes on only a part of the shake's translation, its rotation all of it (hand.py);
    # version 8: the hand's own factor on the rotation (walkers.py)
    gyro = gyro if gyro_gain is None else gyro * gyro_gain[:, None]
    return gyro, acc if acc_gain is None else acc * acc_gain[:, None]


def game_rotation_vector(q_true: np.ndarray, dt: float, cfg: NoiseConfig,
                         rng: np.random.Generator) -> np.ndarray:
    """An orientation estimate with arbitrary start yaw and slow yaw drift, (N, 4) wxyz."""
    n = q_true.shape[0]
    t = np.arange(n) * dt
    rate = np.deg2rad(rng.normal(0.0, cfg.yaw_drift_deg_min)) / 60.0
    walk = np.cumsum(rng.normal(0.0, np.deg2rad(cfg.yaw_walk_deg_sqrt_s) * np.sqrt(dt), n))
    yaw = rng.uniform(-np.pi, np.pi) + rate * t + walk
    return quat_mul(quat_from_yaw(yaw), q_true)
