"""Heading fusion (ckanio/eval/heading_fusion.py): on planted walks (a phone heading that turns, a constant or a
changing hold, model directions with an unbiased 30-deg scatter) the fused directions find the hold and follow the
turns; causal; the speed kept; the phone's window heading against an independent mean; through `workbench infer`
it is recorded, another method for `compare`, refused with a bad time constant, and streamed as in batch."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ckanio.eval.heading_fusion import fuse_heading, window_phone_heading
from ckanio.utils.geometry import quat_from_rotvec, quat_mul

DT = 0.05                                                   # windows every 10 samples at 200 Hz


def _planted(k: int, hold, seed: int = 0, scatter_deg: float = 30.0):
    rng = np.random.default_rng(seed)
    psi = np.cumsum(rng.normal(0, 0.03, k))                 # the phone's heading: a walker who keeps turning
    hold = np.broadcast_to(np.asarray(hold, float), (k,))
    theta = psi + hold + np.radians(scatter_deg) * rng.standard_normal(k)
    speed = rng.uniform(0.8, 1.4, k)
    v = np.stack([speed * np.cos(theta), speed * np.sin(theta), rng.normal(0, 0.05, k)], 1)
    return v, psi, np.arange(k) * DT, hold


def _angle_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.abs(np.angle(np.exp(1j * (a - b)))))


def test_a_constant_hold_is_found_and_the_turns_follow_the_phone():
    v, psi, tau, hold = _planted(6000, np.radians(-150))
    fused, h = fuse_heading(v, psi, tau, 15.0)
    after = slice(int(45 / DT), None)                        # three time constants in
    assert np.median(_angle_err(h[after], hold[after])) < 3
    true_dir = psi + hold
    model_err = _angle_err(np.arctan2(v[:, 1], v[:, 0]), true_dir)[after]
    fused_err = _angle_err(np.arctan2(fused[:, 1], fused[:, 0]), true_dir)[after]
    assert np.median(fused_err) < 3 < 15 < np.median(model_err)
    np.testing.assert_allclose(np.linalg.norm(fused[:, :2], axis=1), np.linalg.norm(v[:, :2], axis=1), rtol=1e-12)
    np.testing.assert_array_equal(fused[:, 2], v[:, 2])


def test_a_new_hold_is_taken_up_within_a_few_time_constants():
    k = 8000
    hold = np.where(np.arange(k) < 4000, 0.0, np.radians(90))
    v, psi, tau, _ = _planted(k, hold, seed=1)
    _, h = fuse_heading(v, psi, tau, 10.0)
    assert _angle_err(h[4000 + int(40 / DT):], np.radians(90)).max() < 12
    assert _angle_err(h[int(30 / DT):4000], 0.0).max() < 12


def test_it_is_causal_and_standing_windows_do_not_turn_it():
    v, psi, tau, _ = _planted(3000, 0.7, seed=2)
    fused, h = fuse_heading(v, psi, tau)
    w = v.copy()
    w[2000:] = -w[2000:]                                     # the future reversed
    fused2, h2 = fuse_heading(w, psi, tau)
    np.testing.assert_array_equal(fused2[:2000], fused[:2000])
    np.testing.assert_array_equal(h2[:2000], h[:2000])
    still = v.copy()
    still[:500] = 0.0                                         # standing first: no direction, the hold waits
    fused3, h3 = fuse_heading(still, psi, tau)
    assert (h3[:500] == 0).all() and np.abs(fused3[:500]).max() == 0
    with pytest.raises(ValueError, match="positive"):
        fuse_heading(v, psi, tau, 0.0)


def test_the_window_heading_is_the_circular_mean_of_the_phone_s_twist():
    rng = np.random.default_rng(3)
    n = 1000
    yaw = np.cumsum(rng.normal(0, 0.01, n)) + 3.0            # crosses +-pi
    tilt = rng.uniform(0.2, 1.5, n)
    q = quat_mul(quat_from_rotvec(np.stack([np.zeros(n), np.zeros(n), yaw], 1)),
                 quat_from_rotvec(np.stack([tilt, np.zeros(n), np.zeros(n)], 1)))
    starts = np.arange(0, n - 200, 10)
    got = window_phone_heading(q, starts, 200)
    face = yaw + np.pi / 2                                    # the top of the phone: yaw applied to y
    want = np.array([np.angle(np.mean(np.exp(1j * face[s:s + 200]))) for s in starts])
    assert _angle_err(got, want).max() < 1e-9


def test_infer_records_it_compare_names_it_and_the_stream_refuses_it(tiny_run, tiny_dataset, tmp_path):
    from ckanio.storage.run_folder import read_config, read_predictions
    from ckanio.study.identity import method_labels, method_settings
    from workbench.cli import main
    plain, fused = tmp_path / "plain", tmp_path / "fused"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(plain), "--quiet"]) == 0
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(fused),
                 "--heading-fusion", "15", "--quiet"]) == 0
    c = read_config(fused)
    assert c["inference"]["heading_fusion_s"] == 15.0
    p, f = read_predictions(plain), read_predictions(fused)
    name = sorted(p)[0]
    np.testing.assert_allclose(f[name]["v_model"], p[name]["v_pred"], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(f[name]["v_pred"][:, :2], axis=1),
                               np.linalg.norm(p[name]["v_pred"][:, :2], axis=1), atol=1e-6)
    assert f[name]["heading_hold"].shape == (len(f[name]["v_pred"]),)
    assert json.loads((fused / "metrics.json").read_text())["mean"] != json.loads((plain / "metrics.json").read_text())["mean"]
    labels = method_labels({"a": method_settings(read_config(plain)), "b": method_settings(c)})
    assert labels["a"] != labels["b"] and "heading_fusion_s=15" in labels["b"], labels
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(tmp_path / "bad"),
                 "--heading-fusion", "-1", "--quiet"]) == 2
    assert not (tmp_path / "bad").exists()
    # causal, so the stream runs it: a walk streamed sample by sample gives the batch's fused velocities
    from ckanio.data.dataset import load_dataset
    from streamed import streamed_rows
    seq = next(x for x in load_dataset(f"ronin:{tiny_dataset}") if x.name == name)
    rows = streamed_rows(tiny_run, seq, tmp_path, "15")
    v = np.array([[float(r["vx"]), float(r["vy"])] for r in rows])
    batch = f[name]["v_pred"][:, :2]
    assert len(v) >= len(batch) > 3
    np.testing.assert_allclose(v[:len(batch)], batch, atol=1e-4)


def test_score_walks_and_the_demo_s_real_walk_lines_give_both_from_one_pass(tiny_run, capsys):
    from ckanio.data.dataset import DataSpec
    from ckanio.deploy.infer import score_walks
    from workbench.cli.train import REAL_DATA, real_walk_lines
    if not Path(DataSpec.parse(REAL_DATA).path).is_dir():
        pytest.skip("../shared/data/oxiod_handheld is absent")
    walk = ["handheld_data1_imu3"]
    plain, both = score_walks(tiny_run, REAL_DATA, walk)[0], score_walks(tiny_run, REAL_DATA, walk, 15.0)[0]
    assert both["metrics"] == plain["metrics"] and "heading_fusion" not in plain   # the model's own, unchanged
    assert both["heading_fusion"]["ate_yaw_aligned_m"] != plain["metrics"]["ate_yaw_aligned_m"]
    text = real_walk_lines(tiny_run, REAL_DATA, walk[0], 15.0, quiet=False, rotations=1)
    shown = capsys.readouterr()                # long work shows progress: what it reads (then the walks' bar, past 1 s)
    assert f"reading the real phone walks of {DataSpec.parse(REAL_DATA).path} ({walk[0]}; the model read once)" in shown.out
    assert "(--heading-fusion 15)" in text.splitlines()[1], text
    line = [x for x in text.splitlines() if x.startswith("real phone walk ")]
    assert len(line) == 1 and walk[0] in line[0] and "x the distance" in line[0], text
    assert f"heading {both['heading_fusion']['path_ratio']:.2f} x, {both['heading_fusion']['ate_yaw_aligned_m']:.1f} m" in line[0]
    assert f"standing still: {both['zero_velocity']['ate_yaw_aligned_m']:.1f} m" in line[0]
    hint = text.splitlines()[-1]                                       # the command that writes them for the viewer
    assert hint.startswith(f"to look at them: workbench infer {tiny_run} --data {REAL_DATA} --heading-fusion 15 ")
    from ckanio.config.demo import DEMO_ROTATIONS as K
    every = real_walk_lines(tiny_run, REAL_DATA, "")   # the demo's default: every walk, one hold each, read at K turns
    rows = [x for x in every.splitlines() if x.startswith("real phone walk ")]
    assert len(rows) == 4 and sum(walk[0] in x for x in rows) == 1, every
    assert f"the model read at {K} turns about gravity" in every and "(--heading-fusion walk)" in every
    turned = score_walks(tiny_run, REAL_DATA, walk, "walk", rotations=K)[0]["heading_fusion"]
    assert f"heading {turned['path_ratio']:.2f} x, {turned['ate_yaw_aligned_m']:.1f} m" in next(
        x for x in rows if walk[0] in x), every
    hint = every.splitlines()[-1]                      # the folder of those numbers: the run at K turns, inferred
    assert hint.startswith(f"to look at them: workbench ensemble {tiny_run} --rotations {K} --out {tiny_run}-rot{K} && "
                           f"workbench infer {tiny_run}-rot{K} --data {REAL_DATA} --heading-fusion walk --out "
                           f"{tiny_run}-rot{K}-oxiod-fusedwalk && workbench view {tiny_run}-rot{K}-oxiod-fusedwalk"), hint
    assert K > 1                                       # the demo reads its real walks at turns, not once


def test_eval_scores_the_test_split_fused_into_its_own_folder(tiny_run, tmp_path):
    import shutil

    from ckanio.storage.run_folder import read_predictions
    from workbench.cli import main
    run = tmp_path / "run"                                     # the shared run stays as it is
    shutil.copytree(tiny_run, run, ignore=shutil.ignore_patterns("evaluations", "analysis*"))
    tiny_run = run
    assert main(["eval", str(tiny_run), "--backend", "torch", "--quiet"]) == 0
    assert main(["eval", str(tiny_run), "--backend", "torch", "--heading-fusion", "15", "--quiet"]) == 0
    plain, fused = tiny_run / "evaluations" / "torch__test-split", tiny_run / "evaluations" / "torch__test-split__fusion15s"
    assert json.loads((fused / "evaluation.json").read_text())["heading_fusion_s"] == 15.0
    assert "heading_fusion_s" not in json.loads((plain / "evaluation.json").read_text())
    p, f = read_predictions(plain), read_predictions(fused)
    name = sorted(p)[0]
    np.testing.assert_allclose(f[name]["v_model"], p[name]["v_pred"], atol=1e-6)
    assert json.loads((fused / "metrics.json").read_text())["mean"] != json.loads((plain / "metrics.json").read_text())["mean"]
    assert main(["eval", str(tiny_run), "--heading-fusion", "0", "--quiet"]) == 2
