"""Why it drifts: the heading/scale split on planted predictions, the motion context against known
motion, the worst segments, the analysis of real runs, `workbench analyze` and its refusals."""

import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from ckanio.explain.drift import decompose, integrate_error, worst_segments
from ckanio.explain.motion_context import window_context

ROOT = Path(__file__).resolve().parents[1]


def walk(n=600, dt=0.05, seed=0):
    """A walk that speeds up, slows down and turns: window velocities (n, 2)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    speed = 0.6 + 0.8 * (1 + np.sin(t / 4)) / 2
    yaw = np.cumsum(rng.normal(0, 0.02, n)) + 0.3 * np.sin(t / 3)
    return t, np.stack([speed * np.cos(yaw), speed * np.sin(yaw)], axis=1)


def rot(v, deg):
    a = np.radians(deg)
    return np.stack([np.cos(a) * v[:, 0] - np.sin(a) * v[:, 1], np.sin(a) * v[:, 0] + np.cos(a) * v[:, 1]], axis=1)


def test_a_constant_heading_error_is_all_heading():
    t, v = walk()
    d = decompose(t, v, rot(v, 7.0))
    s = d.summary()
    assert s["share_heading"] == pytest.approx(1.0, abs=0.01) and s["ate_scale_m"] < 1e-9
    np.testing.assert_allclose(d.heading_error_deg, 7.0, atol=1e-9)
    np.testing.assert_allclose(d.speed_error, 0.0, atol=1e-12)


def test_a_scaled_prediction_is_all_scale():
    t, v = walk(seed=1)
    s = decompose(t, v, 0.9 * v).summary()
    assert s["share_scale"] == pytest.approx(1.0, abs=0.01) and s["ate_heading_m"] < 1e-9
    assert s["speed_error_mean_m_s"] == pytest.approx(-0.1 * np.linalg.norm(v, axis=1).mean())


def test_zero_velocity_while_walking_is_all_along_track():
    t, v = walk(seed=2)
    d = decompose(t, v, np.zeros_like(v))
    assert d.summary()["share_scale"] == pytest.approx(1.0, abs=0.01)
    np.testing.assert_allclose(d.e_heading, 0.0)
    np.testing.assert_allclose(d.e_scale, -v)                      # the whole error, along the true direction
    np.testing.assert_allclose(d.p_scale[-1], -integrate_error(t, v)[-1])


def test_the_parts_and_their_second_order_term_add_up_to_the_error():
    t, v = walk(seed=3)
    rng = np.random.default_rng(3)
    vp = rot(v * rng.uniform(0.7, 1.3, (len(v), 1)), rng.normal(0, 20, len(v)))
    d = decompose(t, v, vp)
    s = np.linalg.norm(vp, axis=1) / np.linalg.norm(v, axis=1)
    second = (s - 1)[:, None] * (rot(v, d.heading_error_deg) - v)  # elementwise angle: rot per window below
    second = (s - 1)[:, None] * np.stack([rot(v[i:i + 1], d.heading_error_deg[i])[0] - v[i] for i in range(len(v))])
    np.testing.assert_allclose(d.e_scale + d.e_heading + second, vp - v, atol=1e-12)
    # the cross-track part of the error is the heading part's (the scale part has none)
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    cross = lambda e: e[:, 0] * -u[:, 1] + e[:, 1] * u[:, 0]  # noqa: E731
    np.testing.assert_allclose(cross(d.e_scale), 0.0, atol=1e-12)


def test_integrate_error_is_the_cumulative_trapezoid():
    t = np.cumsum(np.random.default_rng(4).uniform(0.04, 0.06, 50))
    e = np.random.default_rng(5).normal(size=(50, 2))
    want = np.array([[np.trapezoid(e[:k + 1, j], t[:k + 1]) for j in range(2)] for k in range(50)])
    np.testing.assert_allclose(integrate_error(t, e), want, atol=1e-12)


def test_standing_windows_are_false_motion_not_drift_parts():
    t, v = walk(seed=6)
    v[100:200] = 0.0                                                  # 5 s standing
    vp = v.copy()
    vp[100:200] = [0.2, 0.0]                                          # creeping 0.2 m/s while standing
    d = decompose(t, v, vp)
    s = d.summary()
    assert s["standing_s"] == pytest.approx(5.0, abs=0.06) and s["false_motion_m_s"] == pytest.approx(0.2)
    assert s["false_motion_m"] == pytest.approx(1.0, abs=0.02) and s["ate_scale_m"] < 1e-9
    assert np.isnan(d.heading_error_deg[100:200]).all()


def test_worst_segments_find_a_planted_bad_stretch():
    t = np.arange(0, 120, 0.05)
    err = np.full(len(t), 0.1)
    err[(t >= 70) & (t < 80)] = 1.0
    segs = worst_segments(t, err, length_s=10.0, k=3)
    assert segs[0][0] == pytest.approx(70.0) and segs[0][2] == pytest.approx(1.0)
    assert all(b[0] >= a[1] or b[1] <= a[0] for a, b in zip(segs, segs[1:]))  # non-overlapping


def test_context_of_a_circle_walk():
    t = np.arange(0, 30, 0.05)
    w = np.radians(20.0)                                              # 20 deg/s turn at 1.2 m/s
    v = 1.2 * np.stack([np.cos(w * t), np.sin(w * t)], axis=1)
    info = {"synthetic": {"placements": [{"placement": "pocket", "start_s": 0, "end_s": 10},
                                         {"placement": "swing", "start_s": 10, "end_s": 30}],
                          "segments": [{"type": "smooth curve", "start_s": 0, "end_s": 30}]}}
    c = window_context(t, v, info)
    np.testing.assert_allclose(c["turn_rate_deg_s"], 20.0, rtol=1e-3)
    np.testing.assert_allclose(c["speed_m_s"], 1.2)
    np.testing.assert_allclose(c["accel_m_s2"][1:-1], 1.2 * w, rtol=1e-3)   # centripetal
    assert c["placement"][t < 10].tolist() == ["pocket"] * int((t < 10).sum()) and c["placement"][-1] == "swing"
    assert set(c["segment"]) == {"smooth curve"} and not c["stationary"].any()


def test_the_generator_stores_segments_that_cover_the_walk():
    from ckanio.data.synthetic.generate import SynthConfig, synthesize
    rec = synthesize(11, SynthConfig(duration_s=60.0))
    segs = rec.body.segments
    assert segs[0] == {"type": "stop", "start_s": 0.0, "end_s": 2.0}
    assert {s["type"] for s in segs} <= {"stop", "straight", "smooth curve", "sharp turn"}
    assert all(a["end_s"] == b["start_s"] for a, b in zip(segs, segs[1:])) and segs[-1]["end_s"] == 60.0
    for s in segs:  # the walker stands during stops (after the smoothing has settled)
        if s["type"] == "stop" and s["end_s"] - s["start_s"] > 2.5:
            mid = (rec.body.t > s["start_s"] + 1.0) & (rec.body.t < s["end_s"] - 1.0)
            assert rec.body.speed[mid].max() < 0.35


def _rotated_copy(run: Path, out: Path, deg: float) -> Path:
    shutil.copytree(run, out)
    with h5py.File(out / "predictions.h5", "r+") as f:
        for g in f.values():
            g["v_pred"][...] = rot(g["v_gt"][()], deg)
    return out


def test_analysis_of_runs_and_the_cli(tiny_run, resnet_run, tmp_path):
    from ckanio.explain.analysis import analyze
    rotated = _rotated_copy(tiny_run, tmp_path / "rotated", 10.0)
    a = analyze([tiny_run, resnet_run, rotated])
    assert a.models == ["ckanio", "ronin-resnet", "ckanio (rotated)"]
    r = a.walks[a.walks["model"] == "ckanio (rotated)"]
    assert (r["share_heading"] > 0.99).all()                          # the planted heading error, read back
    assert "placement" in a.windows and "segment" in a.windows        # the tiny walks are synthetic
    assert len(a.worst) == 3 * min(10, len(a.worst[a.worst["model"] == "ckanio"]))
    out = tmp_path / "report"
    res = subprocess.run([sys.executable, "-m", "workbench", "analyze", str(tiny_run), str(resnet_run),
                          "--out", str(out)], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert (out / "report.html").stat().st_size > 1e6 and "## Velocity error by segment" in (out / "summary.md").read_text()
    from ckanio.explain.health import read_health, verdicts
    summary, report = (out / "summary.md").read_text(), (out / "report.html").read_text()
    first = verdicts(read_health(tiny_run))[0]
    assert "## Training health" in summary and f"**ckanio**: {first}" in summary and "<h2>Training health</h2>" in report
    assert first in res.stdout  # analyze prints the summary, verdicts included
    # what the ATE rewards (ckanio/eval/ate_scale.py): at s = 1 each walk's own yaw-aligned ATE (metrics.csv)
    import pandas as pd
    own = pd.read_csv(tiny_run / "metrics.csv").set_index("sequence")["ate_yaw_aligned_m"]
    mine = a.walks[a.walks["model"] == "ckanio"].set_index("walk")
    np.testing.assert_allclose(mine["ate_yaw_m"], own[mine.index], rtol=1e-6)
    assert (mine["ate_yaw_at_best_scale_m"] <= mine["ate_yaw_m"] + 1e-12).all() and mine["best_scale"].between(0, 2).all()
    assert "## What the ATE rewards" in summary and "id='ate-scale'" in report


def test_analyze_refuses_bad_input_with_one_line(tiny_run, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(tiny_run, other)
    with h5py.File(other / "predictions.h5", "r+") as f:
        f.move(next(iter(f.keys())), "another_walk")
    (tmp_path / "empty").mkdir()
    cases = [([str(tmp_path / "empty")], "is neither a finished run folder"),
             ([str(tiny_run), str(other)], "was scored on other test walks"),
             ([str(tmp_path / "nope")], "does not exist")]
    for args, msg in cases:
        r = subprocess.run([sys.executable, "-m", "workbench", "analyze", *args, "--out", str(tmp_path / "o")],
                           capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 2 and msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)
        assert not (tmp_path / "o").exists()


@pytest.mark.browser
def test_the_report_draws_every_figure_in_chromium(tiny_run, resnet_run, tmp_path):
    from ckanio.explain.analysis import analyze
    from workbench.browser import browser_page
    from workbench.reports.drift_report import figures, write_report
    a = analyze([tiny_run, resnet_run])
    paths = write_report(a, tmp_path)
    names = [n for n, _ in figures(a)]
    with browser_page(1300, 1000) as page:
        page.goto(paths["html"].as_uri())
        page.wait_for_function(f"document.querySelectorAll('.js-plotly-plot .main-svg').length >= {len(names)}",
                               timeout=30_000)
        for n in names:  # each figure drew its traces
            assert page.locator(f"#plot-{n} .main-svg").count() >= 1, n
            assert page.locator(f"#plot-{n} .trace, #plot-{n} .scatterlayer path, #plot-{n} .barlayer path").count() > 0, n
        assert page.locator("table.worst tr").count() > 2
        assert page.locator("#ate-scale").count() == 1 and page.get_by_text("What the ATE rewards").count() == 1


@pytest.mark.shared
@pytest.mark.parametrize("spec", ["euroc:euroc_v101_40s", "foot:foot_walk_38s"])
def test_analysis_of_a_real_recording_uses_ground_truth_context_only(tiny_run, tmp_path, spec):
    from conftest import SHARED

    from ckanio.deploy.infer import infer_dataset
    from ckanio.explain.analysis import analyze
    kind, name = spec.split(":")
    if not (SHARED / "data" / name).is_dir():
        pytest.skip(f"../shared/data/{name} is absent")
    infer_dataset(tiny_run, f"{kind}:{SHARED / 'data'}", tmp_path / "real", quiet=True) if kind == "foot" else \
        infer_dataset(tiny_run, f"{kind}:{SHARED / 'data' / name}", tmp_path / "real", quiet=True)
    a = analyze([tmp_path / "real"])
    assert "placement" not in a.windows and any("ground truth only" in n for n in a.notes)
    w = a.walks.iloc[0]
    assert np.isfinite(w["ate_heading_m"]) and np.isfinite(w["ate_scale_m"]) and 0 <= w["share_heading"] <= 1
    assert np.isfinite(a.windows["turn_rate_deg_s"]).any() and (a.windows["speed_m_s"] > 0).all()
