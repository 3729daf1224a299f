"""Realism as numbers (ckanio/data/realism.py): each distance against an independent formula or a planted shift,
and `workbench data realism` printing and storing them against the reference dataset."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ckanio.data.gait import GaitWindows, spectrum_hz
from ckanio.data.realism import DISTANCES, band_power, distances, log_spectral_distance, reference_label, wasserstein_1


def test_wasserstein_1_against_the_sorted_difference_and_hand_cases():
    rng = np.random.default_rng(0)
    a, b = rng.normal(0, 1, 500), rng.gamma(2.0, 1.0, 500)
    assert wasserstein_1(a, b) == pytest.approx(np.mean(np.abs(np.sort(a) - np.sort(b))), rel=1e-12)  # equal sizes
    assert wasserstein_1([0.0], [1.0]) == 1.0 and wasserstein_1([0.0, 1.0], [0.5]) == 0.5
    assert wasserstein_1(a, a + 3.0) == pytest.approx(3.0) and wasserstein_1(a, a) == 0.0
    # unequal sizes, by the CDFs: |1/3 - 1/2| on [1, 2) + |2/3 - 1| on [2, 3) = 1/6 + 1/3
    assert wasserstein_1([1.0, 2.0, 3.0], [1.0, 2.0]) == pytest.approx(0.5)
    assert math.isnan(wasserstein_1([], [1.0]))


def test_spectral_distance_and_band_power():
    f = spectrum_hz()
    ref = np.exp(-f)
    assert log_spectral_distance(ref, ref) == 0.0
    assert log_spectral_distance(10 * ref, ref) == pytest.approx(10.0)          # 10x the power: 10 dB everywhere
    flat = np.ones_like(f)
    assert band_power(4 * flat) / band_power(flat) == pytest.approx(4.0)
    assert band_power(flat, (1.2, 1.8)) == pytest.approx(0.625)                 # 5 bins of 0.125 Hz


def _windows(rng, n=400, turn_shift=0.0, gyro_gain=1.0) -> GaitWindows:
    f = spectrum_hz()
    psd = np.exp(-f)[None].repeat(n, 0) * rng.uniform(0.9, 1.1, (n, 1))
    return GaitWindows(walk=np.full(n, "w", dtype=object), t_center_s=np.arange(n) * 2.0,
                       speed_m_s=rng.uniform(0.5, 1.5, n), step_hz=rng.uniform(1.5, 2.0, n),
                       acc_std_m_s2=rng.uniform(1.5, 2.5, n), gyro_rms_rad_s=rng.uniform(0.5, 1.5, n),
                       turn_deg_s=rng.exponential(10.0, n) + turn_shift, placement=np.full(n, "handheld", dtype=object),
                       acc_psd=psd.copy(), gyro_psd=psd * gyro_gain)


def test_distances_are_zero_to_itself_and_see_planted_differences():
    rng = np.random.default_rng(1)
    g = _windows(rng)
    same = distances(g, g)
    assert all(same[k] == pytest.approx(0.0, abs=1e-12) for k in DISTANCES) and same["placements"] == "handheld"
    assert same["step_power_gyro_ratio"] == pytest.approx(1.0)
    moved = _windows(np.random.default_rng(1), turn_shift=12.0, gyro_gain=0.25)  # same draws, planted changes
    d = distances(moved, g)
    assert d["w1_turn_deg_s"] == pytest.approx(12.0) and d["w1_speed_m_s"] == pytest.approx(0.0)
    assert d["step_power_gyro_ratio"] == pytest.approx(0.25) and d["step_power_gyro_log2"] == pytest.approx(2.0)
    assert d["lsd_gyro_db"] == pytest.approx(-10 * math.log10(0.25)) and d["lsd_acc_db"] == pytest.approx(0.0)
    mixed = _windows(np.random.default_rng(1), turn_shift=12.0)
    mixed.placement[::2] = "pocket"                                  # the reference is handheld only
    mixed.turn_deg_s[::2] += 100.0                                    # pockets far off: not compared
    like = distances(mixed, g)
    assert like["placements"] == "handheld"
    assert like["w1_turn_deg_s"] == pytest.approx(wasserstein_1(mixed.turn_deg_s[1::2], g.turn_deg_s))
    assert reference_label({"v2": "synthetic:a", "oxiod": "oxiod:b", "x": "ronin:c"}) == "oxiod"
    assert reference_label({"v1": "synthetic:a", "v2": "synthetic:b"}) == "v1"


def test_the_realism_command_prints_and_stores_the_distances(tiny_dataset, tmp_path, capsys):
    from workbench.cli import main
    out = tmp_path / "realism"
    assert main(["data", "realism", f"ronin:{tiny_dataset}", f"synthetic:{tiny_dataset}", "--label", "real", "synth",
                 "--out", str(out), "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "| distance from real | real | synth |" in text and "Wasserstein-1" in text
    d = json.loads((out / "summary.json").read_text())["distances"]
    assert d["reference"] == "real" and all(d["synth"][k] == pytest.approx(0.0, abs=1e-9) for k in DISTANCES)
    assert "Realism as numbers" in (out / "realism.html").read_text()
    assert main(["data", "realism", f"ronin:{tiny_dataset}", "--reference", "nope", "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()
