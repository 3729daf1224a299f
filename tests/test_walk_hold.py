"""One hold per walk (``--heading-fusion walk``, ckanio/eval/heading_fusion.py): on planted walks the hold is the
speed-weighted circular mean written out independently, the speeds and the vertical are kept, and its yaw-aligned ATE
is that of the speeds along the phone's heading with any constant hold (the trajectory turned about its start);
a grip that changes is what the causal hold is for; through the CLI it is recorded, named, scored into its own
folder, and refused by the stream with exit 2 and nothing written. Its causal form, the live hold (``live``): the
positions against a loop written out, causal, ending where one hold per walk ends, and streamed as in batch."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ckanio.eval.heading_fusion import LIVE, WALK, HoldFilter, fuse_heading, hold_name, parse_hold, walk_hold
from ckanio.eval.integrate import integrate_velocity
from ckanio.eval.metrics import trajectory_metrics

DT = 0.05


def _planted(k: int, hold, seed: int = 0, scatter_deg: float = 30.0):
    rng = np.random.default_rng(seed)
    psi = np.cumsum(rng.normal(0, 0.03, k))
    hold = np.broadcast_to(np.asarray(hold, float), (k,))
    theta = psi + hold + np.radians(scatter_deg) * rng.standard_normal(k)
    speed = rng.uniform(0.8, 1.4, k)
    return np.stack([speed * np.cos(theta), speed * np.sin(theta), rng.normal(0, 0.05, k)], 1), psi, np.arange(k) * DT


def _err_deg(a, b):
    return np.degrees(np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))))


def test_the_hold_is_the_speed_weighted_circular_mean_and_the_speeds_are_kept():
    v, psi, tau = _planted(4000, np.radians(-150))
    fused, h = fuse_heading(v, psi, tau, WALK)
    speed, d = np.hypot(v[:, 0], v[:, 1]), np.arctan2(v[:, 1], v[:, 0]) - psi
    want = np.arctan2(np.sum(speed * np.sin(d)), np.sum(speed * np.cos(d)))      # written out, not the module's
    assert np.all(h == h[0]) and abs(h[0] - want) < 1e-12 and _err_deg(h[0], np.radians(-150)) < 2
    np.testing.assert_allclose(np.arctan2(fused[:, 1], fused[:, 0]), np.angle(np.exp(1j * (psi + want))), atol=1e-9)
    np.testing.assert_allclose(np.hypot(fused[:, 0], fused[:, 1]), speed, rtol=1e-12)
    np.testing.assert_array_equal(fused[:, 2], v[:, 2])
    still, h0 = fuse_heading(np.zeros_like(v), psi, tau, WALK)
    assert walk_hold(np.zeros_like(v), psi) == 0.0 and (h0 == 0).all() and not still.any()


def test_its_yaw_aligned_ate_is_any_constant_hold_s():
    v, psi, tau = _planted(3000, 0.9, seed=1)
    n = 3000 * 10 + 200
    t, starts = np.arange(n) / 200.0, np.arange(3000) * 10
    rng = np.random.default_rng(5)
    gt = np.cumsum(rng.normal(0, 0.01, (n, 2)), axis=0)
    fused, _ = fuse_heading(v, psi, tau, WALK)
    speed = np.hypot(v[:, 0], v[:, 1])
    for hold in (0.0, 2.5):                       # the phone's heading as it is, and turned by another constant
        along = np.stack([speed * np.cos(psi + hold), speed * np.sin(psi + hold)], 1)
        frames, p_fused = integrate_velocity(t, starts, 200, fused[:, :2], gt[100])
        a = trajectory_metrics(p_fused, gt[frames], 200.0)
        b = trajectory_metrics(integrate_velocity(t, starts, 200, along, gt[100])[1], gt[frames], 200.0)
        assert abs(a["ate_yaw_aligned_m"] - b["ate_yaw_aligned_m"]) < 1e-9
        assert abs(a["path_ratio"] - b["path_ratio"]) < 1e-12


def test_a_changing_grip_needs_the_causal_hold():
    k = 8000
    hold = np.where(np.arange(k) < 4000, 0.0, np.radians(90))
    v, psi, tau = _planted(k, hold, seed=2)
    true_dir = psi + hold
    walk, _ = fuse_heading(v, psi, tau, WALK)
    causal, _ = fuse_heading(v, psi, tau, 15.0)
    after = np.arange(k) % 4000 > int(45 / DT)
    e_walk = _err_deg(np.arctan2(walk[:, 1], walk[:, 0]), true_dir)[after]
    e_causal = _err_deg(np.arctan2(causal[:, 1], causal[:, 0]), true_dir)[after]
    assert np.median(e_causal) < 5 < 30 < np.median(e_walk)


def test_the_setting_s_text_and_name_and_the_filter_refuses_it():
    assert parse_hold("walk") == WALK and parse_hold("15") == 15.0 and parse_hold("inf") == float("inf")
    assert parse_hold("live") == LIVE and hold_name(LIVE) == "live"
    assert hold_name(WALK) == "walk" and hold_name(15.0) == "15" and hold_name(float("inf")) == "inf"
    with pytest.raises(ValueError):
        parse_hold("hand")
    with pytest.raises(ValueError, match="positive"):
        HoldFilter(WALK)


def test_infer_and_eval_record_it_and_the_stream_refuses_it(tiny_run, tiny_dataset, tmp_path):
    import shutil

    from ckanio.storage.run_folder import read_config, read_predictions
    from ckanio.study.identity import method_labels, method_settings
    from workbench.cli import main
    out = tmp_path / "walk"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(out),
                 "--heading-fusion", "walk", "--quiet"]) == 0
    c = read_config(out)
    assert c["inference"]["heading_fusion_s"] == "walk"
    f = read_predictions(out)
    for name in f:
        assert np.all(f[name]["heading_hold"] == f[name]["heading_hold"][0])
    fifteen = tmp_path / "fifteen"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(fifteen),
                 "--heading-fusion", "15", "--quiet"]) == 0
    labels = method_labels({"a": method_settings(c), "b": method_settings(read_config(fifteen))})
    assert labels["a"] != labels["b"] and "heading_fusion_s=walk" in labels["a"], labels
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.streaming import write_imu_csv
    seq = load_dataset(f"ronin:{tiny_dataset}")[0]
    imu, streamed = write_imu_csv(seq, tmp_path / "imu.csv"), tmp_path / "streamed.csv"
    assert main(["infer", str(tiny_run), "--stream", str(imu), "--heading-fusion", "walk", "--out", str(streamed),
                 "--quiet"]) == 2
    assert not streamed.exists() and not list(tmp_path.glob("streamed*"))
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run, ignore=shutil.ignore_patterns("evaluations", "analysis*"))
    assert main(["eval", str(run), "--backend", "torch", "--heading-fusion", "walk", "--quiet"]) == 0
    ev = run / "evaluations" / "torch__test-split__fusionwalk"
    assert json.loads((ev / "evaluation.json").read_text())["heading_fusion_s"] == "walk"


def _live_walk(k: int = 2000, seed: int = 3):
    v, psi, tau = _planted(k, np.radians(40), seed=seed)
    n = k * 10 + 200
    return v, psi, tau, np.arange(n) / 200.0, np.arange(k) * 10


def test_the_live_positions_are_the_walk_so_far_turned_by_its_hold():
    v, psi, tau, t, starts = _live_walk()
    live, h = fuse_heading(v, psi, tau, LIVE)
    inf, h_inf = fuse_heading(v, psi, tau, float("inf"))
    np.testing.assert_array_equal(live, inf)
    np.testing.assert_array_equal(h, h_inf)                        # the hold of the walk so far
    p0 = np.array([1.0, -2.0, 0.5])
    frames, pos = integrate_velocity(t, starts, 200, live, p0, live_hold=h)
    knots = pos[starts - starts[0]]
    # written out: the walk so far along the phone's heading (hold 0), turned about the start by h_k
    q, want = p0.copy(), [p0.copy()]
    speed = np.hypot(v[:, 0], v[:, 1])
    u = np.stack([speed * np.cos(psi), speed * np.sin(psi), live[:, 2]], 1)
    for k in range(1, len(v)):
        q = q + 0.5 * (u[k] + u[k - 1]) * (tau[k] - tau[k - 1])
        d = q - p0
        c, s = np.cos(h[k]), np.sin(h[k])
        want.append(p0 + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], d[2]]))
    np.testing.assert_allclose(knots, np.array(want), atol=1e-9)
    walk, _ = fuse_heading(v, psi, tau, WALK)                     # where one hold per walk ends
    np.testing.assert_allclose(pos[-1], integrate_velocity(t, starts, 200, walk, p0)[1][-1], atol=1e-9)
    assert np.abs(pos[len(pos) // 2] - integrate_velocity(t, starts, 200, walk, p0)[1][len(pos) // 2]).max() > 1e-3
    w = v.copy()
    w[1500:] = -w[1500:]                                           # the future reversed: the past as it was
    live2, h2 = fuse_heading(w, psi, tau, LIVE)
    pos2 = integrate_velocity(t, starts, 200, live2, p0, live_hold=h2)[1]
    np.testing.assert_array_equal(pos2[:(1500 - 1) * 10], pos[:(1500 - 1) * 10])


def test_the_live_hold_streams_as_in_batch(tiny_run, tiny_dataset, tmp_path):
    from ckanio.data.dataset import load_dataset
    from ckanio.storage.run_folder import read_config, read_predictions
    from streamed import streamed_rows
    from workbench.cli import main
    out = tmp_path / "live"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(out),
                 "--heading-fusion", "live", "--quiet"]) == 0
    assert read_config(out)["inference"]["heading_fusion_s"] == "live"
    f = read_predictions(out)
    name = sorted(f)[0]
    seq = next(x for x in load_dataset(f"ronin:{tiny_dataset}") if x.name == name)
    rows = streamed_rows(tiny_run, seq, tmp_path, "live")
    p = np.array([[float(r["x"]), float(r["y"])] for r in rows])
    starts = f[name]["window_start"]
    batch = f[name]["p_pred"][starts - starts[0], :2]
    assert len(p) >= len(batch) > 3
    np.testing.assert_allclose(p[:len(batch)], batch - batch[0], atol=1e-3)
    assert np.abs(batch - batch[0]).max() > 0.1                   # it moved: the comparison means something
