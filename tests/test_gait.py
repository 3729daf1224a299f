"""Gait statistics (ckanio/data/gait.py) on planted walks whose step frequency, speed, shake and turn rate
are known in closed form, at 100 and 200 Hz."""

import numpy as np
import pytest

from ckanio.data.gait import (
    GaitWindows,
    cadence_line,
    gait_windows,
    placement_labels,
    summary,
)
from ckanio.data.sequence import ImuSequence
from ckanio.utils.geometry import GRAVITY_M_S2, quat_from_yaw


def planted(rate=100.0, seconds=60.0, step_hz=1.7, speed=0.9, amp=1.0, turn=0.1, standing_s=0.0):
    t = np.arange(int(seconds * rate)) / rate
    moving = t >= standing_s
    acc = np.zeros((t.size, 3))
    acc[:, 2] = GRAVITY_M_S2 + amp * np.sin(2 * np.pi * step_hz * t) * moving
    gyro = np.zeros((t.size, 3))
    gyro[:, 2] = turn
    p = np.zeros((t.size, 3))
    p[:, 0] = speed * np.clip(t - standing_s, 0, None)
    return ImuSequence("w", t, gyro, acc, quat_from_yaw(np.zeros(t.size)), p, source="mem",
                       meta={"placement": "handheld"})


@pytest.mark.parametrize("rate", [100.0, 200.0])
def test_planted_walk_is_measured_as_planted(rate):
    g = gait_windows(planted(rate))
    assert len(g.speed_m_s) == 29  # 4-s windows every 2 s over 60 s
    np.testing.assert_allclose(g.speed_m_s, 0.9, atol=1e-9)
    assert np.all(np.abs(g.step_hz - 1.7) <= 1 / 32 + 1e-9)  # the 32-s zero-padded grid
    np.testing.assert_allclose(g.acc_std_m_s2, 1 / np.sqrt(2), rtol=0.02)
    np.testing.assert_allclose(g.turn_deg_s, np.degrees(0.1), rtol=1e-6)
    assert g.walking.all() and not g.standing.any() and set(g.placement) == {"handheld"}
    peak = np.argmax(np.median(g.acc_psd, axis=0))
    assert abs(np.arange(g.acc_psd.shape[1])[peak] * 0.125 - 1.7) <= 0.125


def test_standing_windows_have_no_step_frequency():
    g = gait_windows(planted(standing_s=20.0))
    standing = g.t_center_s + 2.0 <= 20.0
    assert g.standing[standing].all() and np.isnan(g.step_hz[standing]).all()
    s = summary(g)
    assert s["standing_fraction"] == pytest.approx(standing.mean())
    assert s["walking_windows"] == int((~standing & g.walking).sum())


def test_cadence_line_recovers_a_planted_line():
    rng = np.random.default_rng(0)
    speed = rng.uniform(0.5, 1.5, 400)
    k = len(speed)
    g = GaitWindows(np.full(k, "w", dtype=object), np.arange(k) * 2.0, speed, 0.9 + 0.75 * speed + rng.normal(0, 0.02, k),
                    np.ones(k), np.ones(k), np.zeros(k), np.full(k, "", dtype=object), np.zeros((k, 3)), np.zeros((k, 3)))
    a, b = cadence_line(g)
    assert a == pytest.approx(0.9, abs=0.02) and b == pytest.approx(0.75, abs=0.02)
    assert summary(g)["cadence_line"]["at_0.8_m_s_hz"] == pytest.approx(1.5, abs=0.01)


def test_placement_labels_from_a_schedule_or_the_walk():
    seq = planted()
    seq.meta = {"placements": [{"placement": "pocket", "start_s": 0, "end_s": 10}, {"placement": "swing", "start_s": 10, "end_s": 20}]}
    assert list(placement_labels(seq, np.array([1.0, 12.0, 50.0]))) == ["pocket", "swing", "swing"]
    seq.meta = {}
    assert list(placement_labels(seq, np.array([1.0]))) == [""]
