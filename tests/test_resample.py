"""The one rate rule (ckanio/data/resample.py) against closed forms: tones, straight lines, a constant-rate
turn; a tone above the new Nyquist frequency does not fold back; older runs keep their native rate."""

import numpy as np

from ckanio.config.experiment import ExperimentConfig, migrate
from ckanio.data.resample import to_rate
from ckanio.data.sequence import ImuSequence
from ckanio.utils.geometry import quat_conj, quat_from_yaw, quat_mul, quat_to_rotvec


def _seq(rate, seconds=4.0, tone_hz=2.0):
    t = np.arange(int(seconds * rate)) / rate
    tone = np.sin(2 * np.pi * tone_hz * t)
    gyro = np.stack([tone, 0 * t, 0.3 + 0 * t], 1)
    acc = np.stack([0 * t, tone, 9.81 + 0 * t], 1)
    p = np.stack([0.8 * t, -0.2 * t, 0 * t], 1)
    return ImuSequence("s", t, gyro, acc, quat_from_yaw(0.3 * t), p, source="mem")


def test_up_100_to_200_keeps_the_signals_the_line_and_the_turn():
    s = to_rate(_seq(100.0), 200.0)
    assert abs(s.rate_hz - 200.0) < 1e-6 and s.t[0] == 0.0 and s.t[-1] <= 3.99 + 1e-9
    # a 2 Hz tone at 100 Hz: linear interpolation's error is below (2 pi f dt)^2 / 8 = 0.5 %
    assert np.max(np.abs(s.gyro[:, 0] - np.sin(2 * np.pi * 2.0 * s.t))) < 0.005
    np.testing.assert_allclose(s.p_world[:, :2], np.stack([0.8 * s.t, -0.2 * s.t], 1), atol=1e-12)
    rel = quat_mul(quat_conj(quat_from_yaw(0.3 * s.t)), s.q_world_device)
    assert np.max(np.linalg.norm(quat_to_rotvec(rel), axis=1)) < 1e-9  # slerp is exact for a constant rate
    assert "100 Hz -> 200 Hz" in s.meta["resampled"]


def test_down_200_to_100_low_passes_first():
    kept = to_rate(_seq(200.0, 8.0, tone_hz=2.0), 100.0)
    folded = to_rate(_seq(200.0, 8.0, tone_hz=70.0), 100.0)  # above the new Nyquist (50 Hz): would alias to 30 Hz
    mid = slice(100, -100)
    assert np.std(kept.gyro[mid, 0]) > 0.95 * np.sqrt(0.5)
    assert np.std(folded.gyro[mid, 0]) < 0.02 * np.sqrt(0.5)
    assert "low-pass" in folded.meta["resampled"]


def test_same_rate_or_none_is_untouched():
    s = _seq(200.0)
    assert to_rate(s, 200.0) is s and to_rate(s, None) is s and to_rate(s, 201.0) is s


def test_format_2_runs_keep_their_native_rate():
    old = {"format_version": 2, "model": {"name": "ckanio"}, "windows": {"window": 100}}
    cfg = ExperimentConfig.from_dict(migrate(old))
    assert cfg.windows.rate_hz is None and cfg.windows.window == 100
    assert ExperimentConfig().windows.rate_hz == 200.0
