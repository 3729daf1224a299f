"""The synthetic generator is physically consistent, seeded, and has the advertised gait.

Measured (seed 3, 60 s, 200 Hz): strapdown integration of the noise-free specific force with the
true attitude reproduces the ground-truth position to 0.6 mm; integrating the noise-free gyro
reproduces the attitude to 0.02 deg. The tolerances below leave a factor of about 10.
"""

import numpy as np
import pytest

from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.utils.arrays import cumulative_trapezoid
from ckanio.utils.geometry import (
    GRAVITY_M_S2,
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_rotate,
    quat_to_rotvec,
)

POSITION_TOL_M = 5e-3      # over 60 s
ATTITUDE_TOL_DEG = 0.2     # over 60 s


@pytest.fixture(scope="module", params=[2, 3])
def rec(request):
    return synthesize(3, SynthConfig.of(request.param, duration_s=60.0))


def test_strapdown_with_true_attitude_reproduces_trajectory(rec):
    seq = rec.true_sequence()
    dt = 1.0 / 200.0
    a_world = quat_rotate(seq.q_world_device, seq.acc) - np.array([0, 0, GRAVITY_M_S2])
    v = seq.v_world[0] + cumulative_trapezoid(a_world, dt=dt)
    p = seq.p_world[0] + cumulative_trapezoid(v, dt=dt)
    err = np.linalg.norm(p - seq.p_world, axis=1)
    path = np.linalg.norm(np.diff(seq.p_world, axis=0), axis=1).sum()
    assert path > 25.0  # it really walked
    assert err.max() < POSITION_TOL_M


def test_gyro_integration_reproduces_attitude(rec):
    seq = rec.true_sequence()
    dt = 1.0 / 200.0
    q = np.empty_like(seq.q_world_device)
    q[0] = seq.q_world_device[0]
    for k in range(seq.n - 1):
        q[k + 1] = quat_mul(q[k], quat_from_rotvec(0.5 * (seq.gyro[k] + seq.gyro[k + 1]) * dt))
    ang = np.linalg.norm(quat_to_rotvec(quat_mul(quat_conj(q), seq.q_world_device)), axis=1)
    assert np.rad2deg(ang.max()) < ATTITUDE_TOL_DEG


def test_at_rest_the_accelerometer_reads_gravity_up(rec):
    seq = rec.true_sequence()
    still = slice(0, 50)  # every walk starts standing
    f_world = quat_rotate(seq.q_world_device[still], seq.acc[still])
    np.testing.assert_allclose(f_world.mean(0), [0, 0, GRAVITY_M_S2], atol=0.05)


def test_seeded_and_reproducible():
    a, b, c = synthesize(5, SynthConfig.of(2, duration_s=10)), synthesize(5, SynthConfig.of(2, duration_s=10)), synthesize(6, SynthConfig.of(2, duration_s=10))
    np.testing.assert_array_equal(a.acc_meas, b.acc_meas)
    assert not np.allclose(a.acc_meas, c.acc_meas)


@pytest.mark.parametrize("version", [1, 2, 3])
def test_gait_speed_stops_and_placements(version):
    cfg = SynthConfig.of(version, duration_s=120)
    recs = [synthesize(s, cfg) for s in range(4 if version < 3 else 8)]
    speeds = np.concatenate([r.body.speed for r in recs])
    # version 2 walks slower (motion.py), version 3 slower still (walkers.py: around the real walks' 0.8 m/s)
    fastest, slow_q05 = {1: (1.5, 0.6), 2: (1.2, 0.65), 3: (1.0, 0.6)}[version]
    assert speeds.max() > fastest and np.quantile(speeds[speeds > 0.05], 0.05) < slow_q05
    assert (speeds < 0.05).mean() > 0.01  # stops happen
    for r in recs:
        assert len({s["placement"] for s in r.schedule}) >= 2  # placement changes within a sequence
    # the vertical acceleration's dominant frequency while walking is the step frequency
    r = recs[0]
    walking = r.body.speed > (1.0 if version == 1 else 0.6)
    # (version 2: of the body's bounce; the device adds its placement's own motion, checked in test_generator_calibration)
    a_up = r.body.a_world[:, 2] if version == 1 else np.gradient(np.gradient(r.body.bounce_z, 1 / 200), 1 / 200)
    seg = a_up[np.flatnonzero(walking)[:2000]]
    freqs = np.fft.rfftfreq(len(seg), 1 / 200)
    peak = freqs[np.argmax(np.abs(np.fft.rfft(seg - seg.mean())))]
    assert 1.4 <= peak <= 2.4
    # and its size grows with speed, so speed is learnable from the signal
    amp = np.abs(a_up)
    slow, fast = (r.body.speed > 0.4) & (r.body.speed < 0.8), r.body.speed > (1.4 if version == 1 else 1.1)
    if slow.any() and fast.any():
        assert amp[fast].mean() > amp[slow].mean()


def test_noisy_signals_differ_by_the_error_model(rec):
    gyro_err = rec.gyro_meas - rec.gyro_true
    assert np.abs(gyro_err.mean(0) - rec.errors.gyro_bias0).max() < 0.003
    yaw_offset = quat_to_rotvec(quat_mul(rec.q_game, quat_conj(rec.q_world_device)))
    assert np.allclose(yaw_offset[:, :2], 0, atol=1e-9)  # the estimate errs in yaw only
