"""Generator v9 (walkers.py, motion.py; issue "Real phones, round two", round fourteen): version 6's walkers who change
their speed within a walk by their step length more than their cadence, f = f_pref (v / v_pref)^gamma. Checked
against version 6 drawn from the same seed (every other draw kept) and against the formula, and on the within-walk
cues benchmarks/within_walk_cues.py reads (the cadence follows the speed less than in version 6, the bounce as much)."""

import sys
from pathlib import Path

import numpy as np
import pytest

from ckanio.data.synthetic.motion import STEP_EXPONENT_V3, MotionConfig, walker_motion
from ckanio.data.synthetic.walkers import CADENCE_EXPONENT

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import within_walk_cues  # noqa: E402

RATE = 200.0


def _v6_and_v9(seed: int, duration_s: float = 120.0):
    return [walker_motion(duration_s, RATE, MotionConfig(), np.random.default_rng(seed), version=v) for v in (6, 9)]


def test_version_9_is_version_6_with_its_cadence_exponent():
    """The same walker but for gamma, the same path and speeds walked; only the steps' timing and length differ."""
    b6, b9 = _v6_and_v9(5)
    g = b9.walker.cadence_exponent
    assert CADENCE_EXPONENT[0] <= g <= CADENCE_EXPONENT[1] and b6.walker.cadence_exponent is None
    assert "cadence_exponent" not in b6.walker.to_dict()
    assert {**b9.walker.to_dict(), "cadence_exponent": None} == {**b6.walker.to_dict(), "cadence_exponent": None}
    np.testing.assert_array_equal(b6.heading, b9.heading)
    np.testing.assert_array_equal(b6.speed, b9.speed)
    np.testing.assert_array_equal(b6.walking, b9.walking)
    assert not np.array_equal(b6.step_phase, b9.step_phase)
    gs = [walker_motion(5.0, RATE, MotionConfig(), np.random.default_rng(s), version=9).walker.cadence_exponent
          for s in range(60)]
    assert min(gs) < 0.02 and max(gs) > 0.13


def test_the_cadence_goes_as_the_formula_against_version_6s():
    """Version 6 steps at f6 = v / L(v) with L ~ v^0.7; version 9 at f_pref (v / v_pref)^gamma with f_pref version 6's
    cadence at v_pref. So f9 / f6 = (v / v_pref)^(gamma - 0.3) exactly, at every frame where the walker walks (v the
    gait's speed, read here back from version 6's cadence: v^0.3 = f6 * const, the const from f6 at v_pref)."""
    for seed in (1, 7):
        b6, b9 = _v6_and_v9(seed)
        f6, f9 = (np.gradient(b.step_phase, 1 / RATE) / (2 * np.pi) for b in (b6, b9))
        v_pref, g = b9.walker.preferred_speed_m_s, b9.walker.cadence_exponent
        e = 1 - STEP_EXPONENT_V3
        ok = b6.walking > 0.99
        # f6 = c v^e and f9 = c v_pref^e (v / v_pref)^g  =>  f9 = f6^(g/e) (c v_pref^e)^(1 - g/e)
        c_pref = (f9[ok] / f6[ok] ** (g / e)) ** (1 / (1 - g / e))   # c v_pref^e, one constant for the walk
        assert c_pref.std() / c_pref.mean() < 1e-3
        v = v_pref * (f6[ok] / c_pref.mean()) ** (1 / e)          # the gait's speed at each frame
        np.testing.assert_allclose(f9[ok] / f6[ok], (v / v_pref) ** (g - e), rtol=2e-3)
        assert np.ptp(v) > 0.2                                     # the walk does change speed


def _planted_walk(cadence_follows: bool):
    """A straight walk of 60 s in blocks of 5 s at speeds 0.6-1.0 m/s whose vertical bounce grows with the speed;
    its cadence follows the speed too or keeps 1.6 Hz."""
    from ckanio.data.sequence import ImuSequence
    t = np.arange(int(60 * RATE)) / RATE
    speeds = np.random.default_rng(0).uniform(0.6, 1.0, 12)
    v = speeds[np.minimum((t // 5).astype(int), 11)]
    f = 1.2 + 0.5 * v if cadence_follows else np.full_like(v, 1.6)
    phase = 2 * np.pi * np.cumsum(f) / RATE
    acc = np.zeros((len(t), 3))
    acc[:, 2] = 9.80665 + 2.0 * v * np.sin(phase)
    p = np.zeros((len(t), 3))
    p[:, 0] = np.cumsum(v) / RATE
    q = np.tile([1.0, 0, 0, 0], (len(t), 1))
    return ImuSequence("planted", t, np.zeros((len(t), 3)), acc, q, p, meta={"placement": "handheld"}), speeds


def test_within_walk_cues_read_a_planted_walk():
    for follows in (False, True):
        seq, speeds = _planted_walk(follows)
        rows = within_walk_cues.block_rows(seq, 5.0)
        assert len(rows) == 12
        np.testing.assert_allclose([r["speed_m_s"] for r in rows], speeds, atol=0.02)
        c = within_walk_cues.correlations(rows)
        assert c["vertical_m_s2"] > 0.99 and c["amplitude_m_s2"] > 0.99
        if follows:
            assert c["cadence_hz"] > 0.9
        else:
            assert np.isnan(c["cadence_hz"]) or abs(c["cadence_hz"]) < 0.3   # one cadence: nothing to follow
        assert np.isnan(c["horizontal_vs_turn"]) or abs(c["horizontal_vs_turn"]) < 0.3   # a straight walk
        # the bounce is 2 v sin: its log std changes with the speed as log v does (a slope fitted apart)
        assert c["vertical_log_slope"] == pytest.approx(np.polyfit(speeds, np.log(speeds), 1)[0], rel=0.05)
        assert np.isnan(c["horizontal_log_slope"]) and np.isnan(c["horizontal_turn_log_slope"])   # none at all
    rows = [{"placement": p, "speed_m_s": 1.0, **dict.fromkeys(within_walk_cues.CUES, 1.0)} for p in "aabba"]
    assert [len(s) for s in within_walk_cues.segments(rows)] == [2, 2, 1]


def test_version_9s_cadence_follows_the_speed_less_than_version_6s():
    from ckanio.data.sequence import ImuSequence
    from ckanio.data.synthetic.generate import SynthConfig, synthesize
    out = {}
    for v in (6, 9):
        corr = []
        for seed in range(6):   # hand-held walks, noise free, the body's path (the ground truth a dataset gets)
            r = synthesize(seed, SynthConfig.of(v, duration_s=120.0, placements=("handheld",)))
            seq = ImuSequence(f"w{seed}", r.t, r.gyro_true, r.acc_true, r.q_world_device, r.body.p_world,
                              meta={"placement": "handheld"})
            rows = within_walk_cues.block_rows(seq, 5.0)
            corr.append(within_walk_cues.correlations(rows))
        out[v] = {k: float(np.nanmedian([c[k] for c in corr])) for k in ("vertical_m_s2", "cadence_hz")}
    assert out[9]["cadence_hz"] < out[6]["cadence_hz"] - 0.2
    assert out[9]["vertical_m_s2"] == pytest.approx(out[6]["vertical_m_s2"], abs=0.2)
