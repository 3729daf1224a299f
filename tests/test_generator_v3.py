"""Generator v3 (walkers.py, turning.py, hand.py; issue "Real phones, round two"): the older worlds stay bit-identical,
v3 is physically smooth (no attitude jumps), its population and paths are what the modules say, and, with ../shared,
its realism distances to the four real OxIOD handheld walks are below v2's on every figure, with the step-band
|gyro| power within 2x of the real walks' and the turn-rate p90 within 25 %."""

import hashlib
from pathlib import Path

import numpy as np
import pytest

from ckanio.data.gait import dataset_gait, gait_windows
from ckanio.data.realism import DISTANCES, distances, matching_placements
from ckanio.data.synthetic.generate import SynthConfig, synthesize, write_dataset
from ckanio.data.synthetic.walkers import POSTURES, draw_walker

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "oxiod_handheld"

OLD_WORLDS = {(1, 0): "3b991002412921b4", (1, 7): "0c4f28e03ff3b299",
              (2, 0): "4d86724a60893322", (2, 7): "b36d98978893b77d"}
"""sha256 (16 hex digits) of a 30-s walk's logged gyro, acc, orientation and ground-truth positions, measured on
2026-12-17 before version 3 was added: versions 1 and 2 must write the same walks, bit for bit."""


@pytest.mark.parametrize("version, seed", sorted(OLD_WORLDS))
def test_versions_1_and_2_write_the_same_walks_bit_for_bit(version, seed):
    rec = synthesize(seed, SynthConfig.of(version, duration_s=30.0))
    h = hashlib.sha256()
    for a in (rec.gyro_meas, rec.acc_meas, rec.q_game, rec.body.p_world):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    assert h.hexdigest()[:16] == OLD_WORLDS[(version, seed)]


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


@pytest.fixture(scope="module")
def realism(tmp_path_factory):
    if not REAL.is_dir():
        pytest.skip("../shared/data/oxiod_handheld is absent")
    tmp = tmp_path_factory.mktemp("realism")
    ref, _ = dataset_gait(f"oxiod:{REAL}")
    out = {}
    for v in (2, 3):  # the demo's world: 30 walks of 120 s, seed 0 (benchmarks/realism.py)
        root = write_dataset(tmp / f"v{v}", 30, 0, SynthConfig.of(v))
        g, _ = dataset_gait(f"synthetic:{root}")
        out[v] = (g, distances(g, ref))
    return ref, out


@pytest.mark.shared
def test_v3_is_closer_to_the_real_walks_than_v2_on_every_figure(realism):
    _, out = realism
    (_, d2), (_, d3) = out[2], out[3]
    assert d3["placements"] == d2["placements"] == "handheld"
    worse = {k: (d2[k], d3[k]) for k in DISTANCES if not d3[k] < d2[k]}
    assert not worse, worse


@pytest.mark.shared
def test_v3_step_band_gyro_and_turn_rate_meet_the_issues_bounds(realism):
    ref, out = realism
    g3, d3 = out[3]
    assert 0.5 <= d3["step_power_gyro_ratio"] <= 2.0, d3["step_power_gyro_ratio"]
    hand, _ = matching_placements(g3, ref)
    p90, p90_real = np.percentile(hand.turn_deg_s, 90), np.percentile(ref.turn_deg_s, 90)
    assert abs(p90 / p90_real - 1) <= 0.25, (p90, p90_real)


def test_the_default_data_is_the_folder_the_demo_generates():
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.data.synthetic.generate import SyntheticSpec
    assert ExperimentConfig.data == f"synthetic:sessions/_data/{SyntheticSpec().folder_name()}"


def test_the_demo_refuses_an_unknown_generator_version(tmp_path, capsys):
    from workbench.cli import main
    assert main(["demo", "--synthetic.version", "9", "--no-view", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--synthetic.version" in err[0] and not (tmp_path / "run").exists()
