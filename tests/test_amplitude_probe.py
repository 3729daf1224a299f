"""benchmarks/amplitude_probe.py's changes to a walk, on a planted phone: the scale probes, the turn taken out of the
gyro, the acceleration scaled in the turns only."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import amplitude_probe  # noqa: E402

from ckanio.data.sequence import ImuSequence  # noqa: E402
from ckanio.utils.geometry import GRAVITY_M_S2, quat_from_yaw, quat_rotate  # noqa: E402

RATE = 100.0


def _phone():
    """40 s: straight for 20 s, then turning at 60 deg/s; the phone flat, yawing with the walker; it rocks about x."""
    t = np.arange(0, 40, 1 / RATE)
    wz = np.where(t >= 20, np.radians(60), 0.0)
    yaw = np.cumsum(wz) / RATE
    rock = 0.3 * np.sin(2 * np.pi * 1.5 * t)
    gyro = np.stack([rock, 0 * t, wz], 1)                       # flat phone: device z is world z
    acc = np.stack([0.8 * np.sin(2 * np.pi * 1.5 * t), 0 * t, GRAVITY_M_S2 + 1.0 * np.sin(2 * np.pi * 3 * t)], 1)
    return ImuSequence("w", t, gyro, acc, quat_from_yaw(yaw), np.zeros((len(t), 3)))


def test_turn_out_leaves_the_rocking_and_takes_the_turn():
    s = _phone()
    out = amplitude_probe.turn_out(s)
    inner = slice(int(21 * RATE), None)                         # a second after the turn starts
    world = quat_rotate(s.q_world_device, out.gyro)
    np.testing.assert_allclose(world[inner, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(out.gyro[:, 0], s.gyro[:, 0])   # the rocking as recorded
    np.testing.assert_array_equal(out.acc, s.acc)


def test_acc_in_turns_scales_the_deviation_where_it_turns_only():
    s = _phone()
    out = amplitude_probe.acc_in_turns(s, 1.5)
    straight, turning = slice(0, int(19 * RATE)), slice(int(21 * RATE), None)
    np.testing.assert_array_equal(out.acc[straight], s.acc[straight])
    dev = s.acc[turning] - [0, 0, GRAVITY_M_S2]
    np.testing.assert_allclose(out.acc[turning], [0, 0, GRAVITY_M_S2] + 1.5 * dev, atol=1e-9)
    np.testing.assert_array_equal(out.gyro, s.gyro)


@pytest.mark.parametrize("name, a, g", [("acc x 2", 2.0, 1.0), ("gyro x 0", 1.0, 0.0)])
def test_the_scale_probes(name, a, g):
    s = _phone()
    out = amplitude_probe.TRANSFORMS[name](s)
    np.testing.assert_allclose(out.acc - [0, 0, GRAVITY_M_S2], a * (s.acc - [0, 0, GRAVITY_M_S2]), atol=1e-9)
    np.testing.assert_allclose(out.gyro, g * s.gyro)


def test_lever_out_takes_the_centripetal_pull_of_a_phone_held_ahead():
    s = _phone()
    out = amplitude_probe.lever_out(s, 0.2, "+y")
    steady = slice(int(21 * RATE), int(39 * RATE))
    change = quat_rotate(s.q_world_device, out.acc - s.acc)[steady]
    # a phone 0.2 m ahead along its y axis, turning at 60 deg/s, is pulled back by w^2 r: taking it out adds w^2 r
    forward = quat_rotate(s.q_world_device, np.tile([0.0, 1.0, 0.0], (s.n, 1)))[steady]
    np.testing.assert_allclose(change, np.radians(60) ** 2 * 0.2 * forward, atol=1e-9)
    straight = slice(0, int(19 * RATE))
    np.testing.assert_allclose(out.acc[straight], s.acc[straight], atol=1e-12)
