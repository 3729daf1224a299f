"""Generator v2's calibration (motion.py, placement.py, sensor.py): its cadence follows the published
step-length power law, the measured step frequency is the generator's own, amplitude differs per placement,
version 1 is still written as before, the 100 Hz option reads back; and, with ../shared, v2 against the four
real OxIOD handheld walks (the issue's goals: 0.15 Hz at 0.8 m/s, |acc| std within 30 %)."""

import json
from pathlib import Path

import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.gait import GaitWindows, dataset_gait, gait_windows, summary
from ckanio.data.synthetic.generate import SynthConfig, synthesize, write_dataset
from ckanio.data.synthetic.motion import L_REF_M, STEP_EXPONENT

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "oxiod_handheld"


def _walks(tmp_path, n=8, **kw):
    root = write_dataset(tmp_path / "v2", n, 3, SynthConfig.of(2, duration_s=90.0, **kw))
    return root, GaitWindows.concat([gait_windows(s) for s in load_dataset(f"synthetic:{root}")])


def test_step_length_law_gives_normal_adult_cadence():
    # a 1.70 m walker: 1.3 m/s at 1.8-2.0 Hz (about 110-120 steps/min, normal adult walking), 0.8 m/s near 1.45 Hz
    def cadence(v):
        return v / (L_REF_M * v ** STEP_EXPONENT)
    assert 1.8 <= cadence(1.3) <= 2.0 and 1.38 <= cadence(0.8) <= 1.5
    assert STEP_EXPONENT == pytest.approx(0.42)


def test_measured_step_frequency_is_the_generators(tmp_path):
    rec = synthesize(11, SynthConfig.of(2, duration_s=90.0, placements=("handheld",)))
    true_hz = np.gradient(rec.body.step_phase, rec.t) / (2 * np.pi)
    g = gait_windows(rec.true_sequence())
    ok = g.walking & np.isfinite(g.step_hz)
    idx = np.searchsorted(rec.t, g.t_center_s[ok])
    assert ok.sum() > 20
    assert np.median(np.abs(g.step_hz[ok] - true_hz[idx])) < 0.1


def test_cadence_speed_line_and_placement_amplitudes(tmp_path):
    _, g = _walks(tmp_path)
    s = summary(g)
    assert 1.35 <= s["cadence_line"]["at_0.8_m_s_hz"] <= 1.65
    assert s["cadence_line"]["slope_hz_per_m_s"] > 0.3  # faster walking, faster steps
    by = {}
    for placement in ("handheld", "pocket", "swing"):
        recs = [synthesize(40 + i, SynthConfig.of(2, duration_s=60.0, placements=(placement,))) for i in range(3)]
        # the sensor's shake is added after the ideal signals: measure what the phone logs
        logged = GaitWindows.concat([gait_windows(_logged(r)) for r in recs])
        assert logged.walking.sum() > 30
        by[placement] = float(np.median(logged.acc_std_m_s2[logged.walking]))
    assert by["handheld"] < by["swing"] and by["handheld"] < by["pocket"]  # held in front is the gentle one
    assert 1.3 <= by["handheld"] <= 2.5


def _logged(rec):
    seq = rec.true_sequence()
    seq.acc, seq.gyro = rec.acc_meas, rec.gyro_meas
    return seq


def test_version_1_is_written_as_before(tmp_path):
    root = write_dataset(tmp_path / "v1", 2, 0, SynthConfig.v1(duration_s=10.0))
    m = json.loads((root / "synthetic.json").read_text())
    assert m["generator_version"] == 1 and "version" not in m["config"]
    assert "preferred_speed_m_s" not in m["config"]["motion"] and "vibration_acc_m_s2" not in m["config"]["noise"]
    assert m["config"]["noise"]["gyro_noise_rad_s"] == 0.004
    info = json.loads((root / "synth_000" / "info.json").read_text())
    assert info["synthetic"]["generator_version"] == 1
    v2 = synthesize(0, SynthConfig.of(2, duration_s=10.0))
    v1 = synthesize(0, SynthConfig.v1(duration_s=10.0))
    assert not np.allclose(v1.acc_meas, v2.acc_meas)


def test_100_hz_option_reads_back_at_100_hz(tmp_path):
    root = write_dataset(tmp_path / "h", 2, 0, SynthConfig.of(2, duration_s=20.0, rate_hz=100.0))
    seqs = load_dataset(f"synthetic:{root}")
    assert all(abs(s.rate_hz - 100.0) < 1e-6 for s in seqs)
    assert all(abs(s.rate_hz - 200.0) < 1e-6 for s in load_dataset(f"synthetic:{root}", rate_hz=200.0))


@pytest.mark.shared
@pytest.mark.skipif(not REAL.is_dir(), reason="../shared/data/oxiod_handheld is absent")
def test_v2_against_the_real_handheld_walks(tmp_path):
    root, _ = _walks(tmp_path, n=12)
    _, synth = dataset_gait(f"synthetic:{root}")
    _, real = dataset_gait(f"oxiod:{REAL}")
    gap = abs(synth["cadence_line"]["at_0.8_m_s_hz"] - real["cadence_line"]["at_0.8_m_s_hz"])
    assert gap <= 0.15, (synth["cadence_line"], real["cadence_line"])
    ratio = synth["acc_std_by_placement_m_s2"]["handheld"] / real["acc_std_by_placement_m_s2"]["handheld"]
    assert 0.7 <= ratio <= 1.3, ratio
