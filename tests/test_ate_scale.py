"""ckanio/eval/ate_scale.py and benchmarks/ate_scale.py: a path scaled about its start, the speeds along the true
direction, the distance walked so far; checked against independent formulas and planted walks."""

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

from ckanio.eval.ate_scale import (
    along_true_direction,
    ate_against_scale,
    distance_error,
    scaled,
    true_directions,
)
from ckanio.eval.integrate import integrate_velocity

ROOT = Path(__file__).resolve().parents[1]
RATE, WINDOW, STRIDE = 100.0, 100, 10


def loop_walk(seconds: float = 200.0, speed: float = 1.0, radius: float = 3.0):
    """Laps of a circle at a constant speed: every frame's time, window starts, the true window velocities (the
    velocity at each window's centre, exact for a centred mean on a circle up to its chord) and positions."""
    t = np.arange(0, seconds, 1 / RATE)
    starts = np.arange(0, len(t) - WINDOW, STRIDE)
    w = speed / radius
    tau = t[starts + WINDOW // 2]
    v = speed * np.stack([-np.sin(w * tau), np.cos(w * tau)], 1)
    frames, p = integrate_velocity(t, starts, WINDOW, v, np.array([radius, 0.0]))
    return t, starts, v, p, tau


def test_a_path_integrated_from_scaled_velocities_is_the_path_scaled_about_its_start():
    t, starts, v, p, _ = loop_walk()
    rng = np.random.default_rng(0)
    est = v * (1 + 0.2 * rng.standard_normal((len(v), 1)))
    _, p1 = integrate_velocity(t, starts, WINDOW, est, p[0])
    _, p07 = integrate_velocity(t, starts, WINDOW, 0.7 * est, p[0])
    np.testing.assert_allclose(scaled(p1, 0.7), p07, atol=1e-9)


def test_scale_zero_is_standing_still_and_the_truth_is_best_unscaled():
    t, starts, v, p, _ = loop_walk()
    curve = ate_against_scale(p, p, [0.0, 0.9, 1.0, 1.1])
    standing = np.sqrt(np.mean((p - p[0]) ** 2))                  # RoNIN element-wise RMSE of the start point
    assert curve[0] == pytest.approx(standing, rel=1e-12)
    assert curve[2] == pytest.approx(0.0, abs=1e-9) and curve[1] > 0 and curve[3] > 0


def test_a_drifting_heading_is_scored_lower_when_the_path_is_shrunk():
    """Planted: the right speeds, the heading drifting by 1 deg/s (a phone's yaw drift): the yaw-aligned ATE falls
    below the right distance's when the path is shrunk; the same speeds along the true direction are best at 1."""
    t, starts, v, p, tau = loop_walk()
    drift = np.radians(1.0) * (tau - tau[0])
    c, s = np.cos(drift), np.sin(drift)
    v_drift = np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], 1)
    _, p_drift = integrate_velocity(t, starts, WINDOW, v_drift, p[0])
    scales = [round(0.1 * k, 1) for k in range(16)]
    own = ate_against_scale(p_drift, p, scales)
    assert scales[int(np.argmin(own))] < 0.8 and own.min() < own[scales.index(1.0)] - 0.2
    fixed = along_true_direction(v_drift, v, t, starts, WINDOW, p[0])
    true_dir = ate_against_scale(fixed, p, scales)
    assert scales[int(np.argmin(true_dir))] == 1.0 and true_dir.min() < 1e-6


def test_standing_windows_keep_the_last_walking_direction():
    v = np.array([[0.0, 0.0], [0.0, 1.0], [0.01, 0.0], [2.0, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(true_directions(v), [[0, 1], [0, 1], [0, 1], [1, 0], [1, 0]])
    with pytest.raises(ValueError, match="no window"):
        true_directions(np.zeros((3, 2)))


def test_the_distance_error_of_a_walker_at_half_speed():
    t, starts, v, p, tau = loop_walk(speed=1.2)
    d_true = 1.2 * (tau - tau[0])                                  # constant speed: the distance so far, exactly
    expected = np.sqrt(np.mean((0.5 * d_true) ** 2))
    assert distance_error(0.5 * v, v, t, starts, WINDOW) == pytest.approx(expected, rel=1e-9)
    assert distance_error(v, v, t, starts, WINDOW) == 0.0


def test_the_benchmark_scores_folders_pairs_methods_and_refuses_what_is_not_a_folder(tiny_run, tmp_path, capsys):
    mod = runpy.run_path(str(ROOT / "benchmarks" / "ate_scale.py"))
    out = tmp_path / "ate_scale.json"
    assert mod["main"](["--method", "a", str(tiny_run), str(tiny_run), "--method", "b", str(tiny_run),
                        "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    row = next(iter(d["methods"]["a"]["seeds"]["0"].values()))
    assert row["own"]["ate_m"][0] > 0 and len(row["own"]["ate_m"]) == len(d["scales"]) == 21
    assert row["truth"]["best_scale"] == 1.0 and row["truth"]["best_ate_m"] < row["own"]["best_ate_m"] + 1e-9
    means = d["methods"]["a"]["walks"][next(iter(d["methods"]["a"]["seeds"]["0"]))]
    assert means["ate_yaw_aligned_m"] == pytest.approx(row["ate_yaw_aligned_m"])   # two copies of one folder
    assert means["own_best_scale_min"] == means["own_best_scale_max"] == row["own"]["best_scale"]
    assert means["truth_ate_at_0.9_m"] == row["truth"]["ate_m"][9]
    a_vs_b = [c for c in d["comparisons"] if c["method"] == "a" and c["baseline"] == "b"]
    assert {c["metric"] for c in a_vs_b} == {"true_direction_ate_m", "distance_rms_m", "ate_yaw_aligned_m"}
    assert all(c["ratio"] == pytest.approx(1.0) and c["verdict"] == "tie" for c in a_vs_b)   # the same folder
    assert not [c for c in d["comparisons"] if c["method"] == "b"]  # one folder: no seeds to pair
    bad = tmp_path / "bad.json"
    assert mod["main"](["--method", "a", str(tmp_path / "nope"), "--out", str(bad)]) == 2
    assert "nope" in capsys.readouterr().err and not bad.exists()


def test_the_scaled_ate_matches_the_run_s_own_yaw_aligned_ate(tiny_run):
    """At s = 1 the curve is the evaluation's own figure (metrics.csv), so the benchmark scores what the tables score."""
    import pandas as pd
    mod = runpy.run_path(str(ROOT / "benchmarks" / "ate_scale.py"))
    rows = mod["folder_rows"](tiny_run)
    table = pd.read_csv(tiny_run / "metrics.csv").set_index("sequence")
    for name, r in rows.items():
        assert r["ate_yaw_aligned_m"] == pytest.approx(table.loc[name, "ate_yaw_aligned_m"], rel=1e-6)
