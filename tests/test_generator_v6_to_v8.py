"""Generators v6, v7 and v8 (motion.py, walkers.py; issue "Real phones, round two", round seven). v6: version 5's walkers,
paths and placements, who slow in turns as 1 / (1 + c w^2) while their steps keep the cadence, bounce and intensity of
the full speed; on hand-held walks that gives the real walks' speed by turn rate and leaves the step's |acc| as it was.
v7: v6's walkers with the hand's transmissibility times a log-uniform 0.5-2, and nothing else changed. v8: v6's walkers
(not v7's) with the hand's rocking and its shake's rotation times a log-uniform 0.35-1.4."""


import numpy as np
import pytest

from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.data.synthetic.motion import MotionConfig, walker_motion
from ckanio.data.synthetic.walkers import HAND_SPREAD, ROTATION_SPREAD, TURN_SLOWING
from walk_fingerprint import assert_same_walk

RATE = 200.0


def _bodies(seed: int, duration_s: float = 120.0):
    return [walker_motion(duration_s, RATE, MotionConfig(), np.random.default_rng(seed), version=v) for v in (5, 6)]


def test_version_6_is_version_5_slowed_by_its_turn_rate():
    """Every draw of v5 is kept: the same walker, heading and steps; the speed walked is v5's times
    1 / (1 + c w^2), w read here from the heading itself, the factor smoothed by a Gaussian of 0.3 s (motion.py)."""
    b5, b6 = _bodies(3)
    np.testing.assert_array_equal(b5.heading, b6.heading)
    np.testing.assert_array_equal(b5.step_phase, b6.step_phase)
    np.testing.assert_array_equal(b5.walking, b6.walking)
    np.testing.assert_array_equal(b5.bounce_z, b6.bounce_z)
    assert b5.walker.turn_slowing is None and "turn_slowing" not in b5.walker.to_dict()
    c = b6.walker.turn_slowing
    assert TURN_SLOWING[0] <= c <= TURN_SLOWING[1]
    assert {**b6.walker.to_dict(), "turn_slowing": None} == {**b5.walker.to_dict(), "turn_slowing": None}
    w = np.gradient(b6.heading, 1 / RATE)
    sigma = 0.3 * RATE
    x = np.arange(-4 * sigma, 4 * sigma + 1)
    kernel = np.exp(-0.5 * (x / sigma) ** 2)
    factor = np.convolve(np.pad(1 / (1 + c * w ** 2), len(x) // 2, mode="edge"), kernel / kernel.sum(), "valid")
    moving = b5.speed > 0.3
    ratio = b6.speed[moving] / b5.speed[moving]
    np.testing.assert_allclose(ratio, factor[moving], rtol=0.01)
    turning = moving & (np.abs(w) > np.radians(45))
    assert turning.sum() > 200 and ratio[turning[moving]].max() < 0.97  # the walker slows where it turns


def test_the_body_goes_the_slowed_speed():
    """The ground truth is the slowed walk: the horizontal velocity, averaged over each step, is the slowed speed."""
    _, b6 = _bodies(4)
    v = np.linalg.norm(b6.v_world[:, :2], axis=1)
    k = int(RATE)  # one second (about 1.4 steps) averages the surge out to a few per cent
    for a in range(int(10 * RATE), len(v) - k, k):
        if b6.speed[a:a + k].min() > 0.4:
            assert v[a:a + k].mean() == pytest.approx(b6.speed[a:a + k].mean(), rel=0.08)


def test_different_walkers_slow_differently_and_straight_stretches_keep_their_speed():
    cs = [walker_motion(10.0, RATE, MotionConfig(), np.random.default_rng(s), version=6).walker.turn_slowing
          for s in range(60)]
    assert min(cs) < 0.05 and max(cs) > 0.35
    b5, b6 = _bodies(11)
    w = np.abs(np.gradient(b6.heading, 1 / RATE))
    half = int(1.2 * RATE)  # four sigmas of the factor's smoothing: no turn within reach
    near = np.array([w[max(0, i - half):i + half + 1].max() for i in range(len(w))])
    straight = (near < np.radians(5)) & (b5.speed > 0.3)
    assert straight.sum() > 2 * RATE
    np.testing.assert_allclose(b6.speed[straight], b5.speed[straight], rtol=0.01)


def test_hand_held_walks_slow_in_turns_as_the_real_walks_and_step_as_hard():
    """1-s windows of 10 hand-held v6 walks: the median speed at 45-100 deg/s is under 0.9 of the straight one (the
    four OxIOD walks: 0.84, user 2 0.77-0.83), v5's is not (1.05); the |acc| std by turn rate is v5's."""
    def windows(version):
        rows = []
        for seed in range(10):
            rec = synthesize(seed, SynthConfig.of(version, duration_s=120.0, placements=("handheld",)))
            seq = rec.true_sequence()
            w = np.gradient(rec.body.heading, 1 / RATE)
            v = np.linalg.norm(rec.body.v_world[:, :2], axis=1)
            acc = np.linalg.norm(seq.acc, axis=1)
            for a in range(int(4 * RATE), len(w) - int(RATE), int(RATE)):
                s = slice(a, a + int(RATE))
                rows.append((abs(np.degrees(w[s].mean())), v[s].mean(), acc[s].std()))
        r = np.array(rows)
        walking = r[:, 1] > 0.3
        straight, turning = walking & (r[:, 0] < 20), walking & (r[:, 0] >= 45) & (r[:, 0] < 100)
        return (np.median(r[turning, 1]) / np.median(r[straight, 1]),
                np.median(r[turning, 2]) / np.median(r[straight, 2]), turning.sum())
    speed6, acc6, n = windows(6)
    speed5, acc5, _ = windows(5)
    assert n > 40
    assert speed6 < 0.9 and speed5 > 0.95, (speed6, speed5)
    assert acc6 == pytest.approx(acc5, rel=0.1)


V6_HANDHELD = [0.0132429272157, 3.24616846963, 0.731310061805, 9.19389215813]
"""The fingerprint (tests/walk_fingerprint.py) of v6's 30-s hand-held walk of seed 0 (logged gyro, acc, orientation,
positions): a sha256 of its bytes when version 7 was added (2026-12-18), a fingerprint since 2026-12-24 (another CPU
rounds numpy's math otherwise; tests/test_generator_v3_v4.py): v6 must keep writing it."""


def test_version_6_writes_its_hand_held_walk():
    assert_same_walk(synthesize(0, SynthConfig.of(6, duration_s=30.0, placements=("handheld",))), V6_HANDHELD)


def _v6_and(version: int):
    """The bodies of one walk in v6 and in ``version``, checked to be the same body (path, slowing, steps)."""
    b6, b = (walker_motion(60.0, RATE, MotionConfig(), np.random.default_rng(9), version=v) for v in (6, version))
    for f in ("v_world", "heading", "step_phase", "speed"):
        np.testing.assert_array_equal(getattr(b6, f), getattr(b, f))
    return b6, b


def test_version_7_is_version_6_with_a_wider_spread_of_hands():
    """The same walker but for the factor m on the transmissibility; the same body (path, slowing, steps); a phone in
    the hand passes on m times the trunk's translation (its step-band |acc| scales with m, the gyro not at all)."""
    b6, b7 = _v6_and(7)
    m = b7.walker.hand_spread
    assert HAND_SPREAD[0] <= m <= HAND_SPREAD[1] and b6.walker.hand_spread is None
    assert b7.walker.transmissibility == pytest.approx(b6.walker.transmissibility * m)
    assert b7.walker.turn_slowing == b6.walker.turn_slowing
    ms = [walker_motion(5.0, RATE, MotionConfig(), np.random.default_rng(s), version=7).walker.hand_spread
          for s in range(80)]
    assert min(ms) < 0.6 and max(ms) > 1.7 and 0.8 < np.exp(np.mean(np.log(ms))) < 1.25  # log-uniform about 1
    r6, r7 = (synthesize(2, SynthConfig.of(v, duration_s=40.0, placements=("handheld",))) for v in (6, 7))
    np.testing.assert_array_equal(r6.gyro_true, r7.gyro_true)
    assert not np.array_equal(r6.acc_true, r7.acc_true)


def test_the_hands_spread_reaches_the_device_as_m_times_the_trunks_translation():
    """An independent reading of hand.py with k -> k m: the phone's vertical acceleration is k m g times the bounce's
    (g the bounce gain), so its ratio between v7 and v6 is m (the hand's own sway is horizontal)."""
    r6, r7 = (synthesize(4, SynthConfig.of(v, duration_s=40.0, placements=("handheld",))) for v in (6, 7))
    keep = slice(int(8 * RATE), None)
    a6, a7 = r6.device.a_world[keep, 2], r7.device.a_world[keep, 2]
    m = r7.body.walker.hand_spread
    assert np.std(a7) / np.std(a6) == pytest.approx(m, rel=0.02)


def test_version_8_is_version_6_with_a_wider_spread_of_hands_in_rotation():
    """v6's walker and body, the steadiness times r; the translation (transmissibility, body) is v6's, not v7's."""
    b6, b8 = _v6_and(8)
    r = b8.walker.rotation_spread
    assert ROTATION_SPREAD[0] <= r <= ROTATION_SPREAD[1] and b6.walker.rotation_spread is None
    assert b8.walker.steadiness == pytest.approx(b6.walker.steadiness * r)
    assert b8.walker.transmissibility == b6.walker.transmissibility and b8.walker.hand_spread is None
    assert b8.walker.turn_slowing == b6.walker.turn_slowing
    assert "rotation_spread" not in b6.walker.to_dict() and b8.walker.to_dict()["rotation_spread"] == r


def test_the_rotation_spread_scales_the_hands_rocking_and_its_shake():
    """An independent reading: with the phone in the hand, the rotation about the walker's frame (the rocking) is r
    times v6's, and so is the shake (what the logged gyro adds to the noise-free one, less the sensor's errors)."""
    r6, r8 = (synthesize(5, SynthConfig.of(v, duration_s=40.0, placements=("handheld",))) for v in (6, 8))
    r = r8.body.walker.rotation_spread
    keep = slice(int(8 * RATE), None)
    turn = np.stack([np.zeros_like(r6.body.heading), np.zeros_like(r6.body.heading),
                     np.gradient(r6.body.heading, 1 / RATE)], axis=1)  # the body's own turn, world z
    from ckanio.utils.geometry import quat_conj, quat_rotate
    rock6 = r6.gyro_true - quat_rotate(quat_conj(r6.q_world_device), turn)
    rock8 = r8.gyro_true - quat_rotate(quat_conj(r8.q_world_device), turn)
    ratio = np.linalg.norm(rock8[keep], axis=1).std() / np.linalg.norm(rock6[keep], axis=1).std()
    assert ratio == pytest.approx(r, rel=0.15)  # small rotations: the rate scales with the amplitude
    shake6 = np.linalg.norm(r6.gyro_meas - r6.gyro_true, axis=1)[keep]
    shake8 = np.linalg.norm(r8.gyro_meas - r8.gyro_true, axis=1)[keep]
    assert np.sqrt((shake8 ** 2).mean()) / np.sqrt((shake6 ** 2).mean()) == pytest.approx(r, rel=0.05)
