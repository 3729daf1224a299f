"""ckanio/data/gait_phase.py on planted walks: the phase by which the forward acceleration leads the vertical, in any
walking direction; walking backwards shifts it by 180 deg; standing windows are left out."""

import numpy as np
import pytest

from ckanio.data.gait_phase import surge_phase


def _walk(theta_deg: float, heading_deg: float, speed: float = 0.9, f: float = 1.7, rate: float = 200.0, n: int = 4000):
    t = np.arange(n) / rate
    u = np.array([np.cos(np.radians(heading_deg)), np.sin(np.radians(heading_deg))])
    up = 2.0 * np.cos(2 * np.pi * f * t)
    fwd = 1.0 * np.cos(2 * np.pi * f * t + np.radians(theta_deg))
    acc = np.zeros((n, 3))
    acc[:, :2] = fwd[:, None] * u
    acc[:, 2] = 9.81 + up
    v = np.tile(speed * u, (n, 1))
    return acc, v, rate


@pytest.mark.parametrize("theta", [80.0, -146.0, 10.0])
@pytest.mark.parametrize("heading", [0.0, 123.0])
def test_the_planted_phase_is_recovered_in_any_direction(theta, heading):
    got = surge_phase(*_walk(theta, heading))
    assert got["phase_deg"] == pytest.approx(theta, abs=1.0) and got["coherence"] > 0.99 and got["windows"] == 9


def test_walking_backwards_shifts_it_by_half_a_turn_and_standing_is_left_out():
    acc, v, rate = _walk(80.0, 30.0)
    back = surge_phase(acc, -v, rate)["phase_deg"]
    assert abs(((back - 80.0) + 180.0) % 360.0 - 180.0) == pytest.approx(180.0, abs=1.0)
    assert surge_phase(acc, 0.1 * v, rate)["windows"] == 0


def test_version_5_is_version_4_with_the_real_walks_phase():
    """The same walkers, paths and speeds as version 4 (every random draw in the same order); only the surge's phase
    moves, from a lag of about 146 deg to a lead of about 80 deg (the real walks': benchmarks/gait_phase.json)."""
    from ckanio.data.synthetic.motion import MotionConfig, walker_motion
    from ckanio.data.gait_phase import surge_phase
    b4, b5 = (walker_motion(120.0, 200.0, MotionConfig(), np.random.default_rng(3), version=v) for v in (4, 5))
    np.testing.assert_array_equal(b4.speed, b5.speed)
    np.testing.assert_array_equal(b4.heading, b5.heading)
    np.testing.assert_array_equal(b4.step_phase, b5.step_phase)
    assert not np.array_equal(b4.v_world, b5.v_world)
    p4, p5 = (surge_phase(b.a_world + [0.0, 0.0, 9.81], b.v_world[:, :2], 200.0) for b in (b4, b5))
    assert p4["windows"] >= 5 and -170 < p4["phase_deg"] < -120
    assert 70 < p5["phase_deg"] < 90 and p5["coherence"] > 0.95
