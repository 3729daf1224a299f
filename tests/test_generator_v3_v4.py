"""Generator v3 and v4 (walkers.py, turning.py, hand.py; issue "Real phones, round two"): the older worlds stay
the same (tests/walk_fingerprint.py), v3 is physically smooth (no attitude jumps), its population and paths are what the modules say, v4's
hand absorbs the trunk's sway as hand.py says, and, with ../shared, the realism distances of v3 and v4 to the four
real OxIOD handheld walks are below v2's on every figure, with the step-band |gyro| power within 2x of the real
walks' and the turn-rate p90 within 25 %; v4 covers every real walker's |acc| std, v3 does not."""

from pathlib import Path

import numpy as np
import pytest

from ckanio.data.gait import dataset_gait, gait_windows
from ckanio.data.realism import DISTANCES, distances, matching_placements
from ckanio.data.synthetic.generate import SynthConfig, synthesize, write_dataset
from ckanio.data.synthetic.walkers import POSTURES, draw_walker
from walk_fingerprint import assert_same_walk

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "oxiod_handheld"

OLD_WORLDS = {(1, 0): [-0.345659312615, -0.143694782177, 0.289251142282, 12.97952549],
              (1, 7): [0.467690961746, -0.568811386935, -0.298330406521, -0.904483466965],
              (2, 0): [1.54844116701, -4.48614616638, -0.107750055344, 10.8982111376],
              (2, 7): [-0.396768995679, -5.48158947032, -0.0466012474398, -4.99957195001],
              (3, 0): [0.414288502056, -1.89557740902, -0.105442721072, 8.01286541935],
              (3, 7): [-0.407890609772, -2.36822854228, 0.206370940122, 4.99967335725],
              (4, 0): [0.625119146611, -6.56971545763, -0.0472882492724, 9.57021676646],
              (4, 7): [0.00888234265801, 0.217490364974, 0.0343672746807, 0.0341874327515],
              (5, 0): [0.625119146611, -5.70821425168, -0.0472882492724, 9.55466337051],
              (5, 7): [0.00888234265801, 1.26825920124, 0.0343672746807, 0.0531615257354]}
"""The fingerprint (tests/walk_fingerprint.py) of a 30-s walk's logged gyro, acc, orientation and ground-truth
positions. Until 2026-12-18 these were sha256s of the bytes, taken before version 3 was added (versions 1 and 2),
before version 4 was (version 3) and before version 6 was (versions 4 and 5); on 2026-12-24 another CPU rounded
numpy's vectorised math otherwise and every byte hash differed, with the generator unchanged since (its v8 walks
written by 3c6757d and by 35a6f75 are byte-identical on that machine). Fingerprints taken then, on that code: each
version must write the same walks, within walk_fingerprint's tolerance."""


@pytest.mark.parametrize("version, seed", sorted(OLD_WORLDS))
def test_older_versions_write_the_same_walks(version, seed):
    assert_same_walk(synthesize(seed, SynthConfig.of(version, duration_s=30.0)), OLD_WORLDS[(version, seed)])


def test_no_attitude_jumps_at_placement_changes():
    """Version 2's per-sample slerp switched its way round when the relative rotation passed 180 deg (up to
    200 rad/s for one sample); version 3's keeps one way (placement._blend_continuous)."""
    worst = max(np.abs(synthesize(i, SynthConfig.of(3, duration_s=120.0)).gyro_true).max() for i in range(12))
    assert worst < 15.0, worst


def test_the_population_holds_both_postures_and_the_real_speed_band():
    rng = np.random.default_rng(0)
    walkers = [draw_walker(rng) for _ in range(400)]
    assert {w.posture for w in walkers} == set(POSTURES)
    speeds = np.array([w.preferred_speed_m_s for w in walkers])
    assert 0.8 <= np.median(speeds) <= 0.9 and np.mean((speeds > 0.6) & (speeds < 0.9)) > 0.4
    assert speeds.max() > 1.2  # the spread stays: brisk walkers too
    tilts = np.rad2deg([w.tilt_rad for w in walkers if w.posture == "upright"])
    assert tilts.min() >= 65 and tilts.max() <= 90


def test_paths_curve_most_of_the_time():
    """Version 2: half of the 4-s windows turn under 5 deg/s; version 3's paths curve continuously."""
    def turn(version):
        return np.concatenate([gait_windows(synthesize(i, SynthConfig.of(version)).true_sequence()).turn_deg_s
                               for i in range(6)])
    v2, v3 = turn(2), turn(3)
    assert np.median(v2) < 6 and np.median(v3) > 10
    assert 30 <= np.percentile(v3, 90) <= 50


def test_v4_walkers_carry_a_transmissibility_and_v3_walkers_none():
    from ckanio.data.synthetic.walkers import TRANSMISSIBILITY
    v3 = draw_walker(np.random.default_rng(3))
    assert v3.transmissibility is None and "transmissibility" not in v3.to_dict()
    k = np.array([draw_walker(np.random.default_rng(i), 4).transmissibility for i in range(300)])
    assert TRANSMISSIBILITY[0] <= k.min() < 0.35 and 0.95 < k.max() <= TRANSMISSIBILITY[1]
    # the seventh draw comes last: a v4 walker is a v3 walker plus its transmissibility
    v4 = draw_walker(np.random.default_rng(3), 4)
    assert {**v4.to_dict(), "transmissibility": None} == {**v3.to_dict(), "transmissibility": None}


def _step_band_rms(x: np.ndarray, step_hz: float, rate_hz: float) -> float:
    """RMS of x (N,) within 0.35-1.3 x the step frequency (the stride and the step), by FFT."""
    f = np.fft.rfftfreq(len(x), 1 / rate_hz)
    X = np.fft.rfft(x - x.mean())
    sel = (f > 0.35 * step_hz) & (f < 1.3 * step_hz)
    return float(np.sqrt(2 * np.sum(np.abs(X[sel]) ** 2)) / len(x))


@pytest.mark.parametrize("k", [0.0, 0.5])
def test_v4_hand_passes_on_the_fraction_k_of_the_trunks_sway(k):
    """An independent reading of hand.py's e_xy = k s - (1 - k) d: with the hand's own sway switched off, the phone's
    walker-frame horizontal acceleration at the stride and step frequencies is k times the trunk's (d's rate of change
    is the gait's surge and lateral sway to first order: motion.BodyMotion.trunk_sway)."""
    from dataclasses import replace as dc_replace

    from ckanio.data.synthetic import hand
    from ckanio.data.synthetic.generate import _with_offset
    from ckanio.data.synthetic.motion import MotionConfig, walker_motion
    rate = 200.0
    rng = np.random.default_rng(5)
    body = walker_motion(40.0, rate, MotionConfig(), rng, 4)
    walker = dc_replace(body.walker, transmissibility=k)
    sway, hand.hand_sway = hand.hand_sway, lambda phase, walking, rng: np.zeros((len(phase), 2))
    try:
        _, offset = hand.handheld_v3(body.step_phase, body.walking, walker, rng, body.bounce_z, body.trunk_sway)
    finally:
        hand.hand_sway = sway
    device = _with_offset(body, offset, 1 / rate)

    def walker_frame(a):  # world -> walker frame horizontal (x forward, y left)
        c, s = np.cos(body.heading), np.sin(body.heading)
        return np.stack([c * a[:, 0] + s * a[:, 1], -s * a[:, 0] + c * a[:, 1]], axis=1)
    keep = slice(int(8 * rate), None)  # past the start's standing and first steps
    step_hz = float(np.median(np.gradient(body.step_phase, 1 / rate)[keep]) / (2 * np.pi))
    a_body, a_dev = walker_frame(body.a_world)[keep], walker_frame(device.a_world)[keep]
    for axis in (0, 1):
        trunk = _step_band_rms(a_body[:, axis], step_hz, rate)
        assert trunk > 0.1
        # within 20 % of the trunk's: the offset turns with the heading, and a walk that turns at 20-35 deg/s adds
        # 2 psi' e' (0.05-0.07 m/s^2 here) that the walker frame does not take out
        assert _step_band_rms(a_dev[:, axis], step_hz, rate) == pytest.approx(k * trunk, abs=0.2 * trunk)


@pytest.fixture(scope="module")
def realism(tmp_path_factory):
    if not REAL.is_dir():
        pytest.skip("../shared/data/oxiod_handheld is absent")
    tmp = tmp_path_factory.mktemp("realism")
    ref, _ = dataset_gait(f"oxiod:{REAL}")
    out = {}
    for v in (2, 3, 4, 6, 7, 8):  # the demo's world: 30 walks of 120 s, seed 0 (benchmarks/realism.py)
        root = write_dataset(tmp / f"v{v}", 30, 0, SynthConfig.of(v))
        g, _ = dataset_gait(f"synthetic:{root}")
        out[v] = (g, distances(g, ref))
    return ref, out


@pytest.mark.shared
@pytest.mark.parametrize("version", [3, 4, 6, 7, 8])
def test_v3_and_v4_and_v6_to_v8_are_closer_to_the_real_walks_than_v2_on_every_figure(realism, version):
    _, out = realism
    (_, d2), (_, d) = out[2], out[version]
    assert d["placements"] == d2["placements"] == "handheld"
    worse = {k: (d2[k], d[k]) for k in DISTANCES if not d[k] < d2[k]}
    assert not worse, worse


@pytest.mark.shared
@pytest.mark.parametrize("version", [3, 4, 6, 7])  # v8 is outside (0.30x: walkers.py says why; not a default)
def test_v3_v4_v6_and_v7_step_band_gyro_and_turn_rate_meet_the_issues_bounds(realism, version):
    ref, out = realism
    g, d = out[version]
    assert 0.5 <= d["step_power_gyro_ratio"] <= 2.0, d["step_power_gyro_ratio"]
    hand, _ = matching_placements(g, ref)
    p90, p90_real = np.percentile(hand.turn_deg_s, 90), np.percentile(ref.turn_deg_s, 90)
    assert abs(p90 / p90_real - 1) <= 0.25, (p90, p90_real)


@pytest.mark.shared
def test_v4_covers_every_real_walkers_acc_std_and_v3_misses_the_steady_one(realism):
    """OxIOD user 1 holds the phone steadily (median walking |acc| std 0.8-0.9 m/s^2): below v3's 5 % point, inside
    v4's band (walkers.py says why that mattered)."""
    _, out = realism
    assert out[4][1]["acc_std_walks_outside"] == 0, out[4][1]["acc_std_band_m_s2"]
    assert out[3][1]["acc_std_walks_outside"] >= 2, out[3][1]["acc_std_band_m_s2"]


def test_the_default_data_is_the_folder_data_synth_writes():
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.data.synthetic.generate import SyntheticSpec
    from workbench.cli import parse
    assert ExperimentConfig.data == f"synthetic:sessions/_data/{SyntheticSpec().folder_name()}"
    assert parse("data", ["synth", "--out", "x"]).command.version == SyntheticSpec().version == 4


def test_the_demo_refuses_an_unknown_generator_version(tmp_path, capsys):
    from workbench.cli import main
    assert main(["demo", "--synthetic.version", "99", "--no-view", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--synthetic.version" in err[0] and not (tmp_path / "run").exists()
