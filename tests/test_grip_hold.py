"""The live hold per grip (``--heading-fusion live-grip``, ckanio/eval/grip_hold.py): on a planted walk whose phone
is put elsewhere the cut is grip.py's, declared 4 s late, and each grip gets its own hold; the shown positions
against the walk so far integrated from scratch at every window (written out here, not the module's recursion); the
last position one hold per grip's; a walk in one grip is the live hold exactly; causal; fewer metres off than the
live hold where the grip changes; streamed as in batch through a real run; refusals and the CLI's folder."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ckanio.eval.grip import HALF_S, grip_segments
from ckanio.eval.grip_hold import fuse_live_grip, live_grip_walk
from ckanio.eval.heading_fusion import GRIP, LIVE, LIVE_GRIP, fuse_heading, window_phone_heading
from ckanio.eval.integrate import integrate_velocity
from ckanio.eval.metrics import trajectory_metrics
from ckanio.utils.geometry import quat_from_rotvec, quat_mul

RATE, W, STRIDE = 200.0, 200, 10


def _phone(n_s: float, tilt_deg, yaw, rock_deg: float = 8.0, seed: int = 0):
    """A phone's orientation (N, 4): tilted about x by ``tilt_deg`` (N,) plus a rocking at 1.8 Hz, turned by ``yaw``
    (N,) about the vertical; its windows' starts and centres."""
    rng = np.random.default_rng(seed)
    n = int(n_s * RATE)
    t = np.arange(n) / RATE
    tilt = np.radians(np.broadcast_to(tilt_deg, (n,)) + rock_deg * np.sin(2 * np.pi * 1.8 * t) + rng.normal(0, 1, n))
    q = quat_mul(quat_from_rotvec(np.stack([np.zeros(n), np.zeros(n), np.broadcast_to(yaw, (n,))], 1)),
                 quat_from_rotvec(np.stack([tilt, np.zeros(n), np.zeros(n)], 1)))
    starts = np.arange(0, n - W - 1, STRIDE)
    return q, starts, t[starts + W // 2], t


def _two_grips(change_s: float = 70.0, n_s: float = 120.0, seed: int = 1):
    """A walk whose phone goes from 80 deg of tilt and a hold of 10 deg to 20 deg and -150 at ``change_s``; the
    model's directions scattered 25 deg about the true ones."""
    t = np.arange(int(n_s * RATE)) / RATE
    q, starts, tau, t = _phone(n_s, np.where(t < change_s, 80.0, 20.0), np.cumsum(np.full(len(t), 0.002)))
    psi = window_phone_heading(q, starts, W)
    rng = np.random.default_rng(seed)
    hold = np.where(tau < change_s, np.radians(10), np.radians(-150))
    theta = psi + hold + np.radians(25) * rng.standard_normal(len(tau))
    speed = rng.uniform(0.8, 1.4, len(tau))
    v = np.stack([speed * np.cos(theta), speed * np.sin(theta), rng.normal(0, 0.05, len(tau))], 1)
    return v, q, starts, tau, t, hold


def _err_deg(a, b):
    return np.degrees(np.abs(np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))))


def test_the_cut_is_grips_declared_late_and_each_grip_gets_its_hold():
    v, q, starts, tau, t, hold = _two_grips()
    out, h, shown, cuts = live_grip_walk(v, q, starts, W, tau)
    seg = grip_segments(q, starts, W, tau)
    assert cuts == list(np.flatnonzero(np.diff(seg)) + 1) and len(cuts) == 1     # the offline rule's cut
    c = cuts[0]
    assert abs(tau[c] - 70.0) < 0.5
    # declared at the first window 2 HALF_S after it: until then the open grip's hold is the first grip's
    from ckanio.eval.grip_hold import GripHoldFilter
    f = GripHoldFilter()
    from ckanio.eval.grip import window_up
    psi, up = window_phone_heading(q, starts, W), window_up(q, starts, W)
    for k in range(len(v)):
        f.step(v[k], psi[k], tau[k], up[k])
        if f.declared:
            break
    assert f.declared == [k] and tau[k] >= tau[c] + 2 * HALF_S > tau[k - 1]
    settled = (tau > 20) & ((tau < 70) | (tau > 85))                              # after the first seconds of a grip
    assert _err_deg(h[settled], hold[settled]).max() < 4
    np.testing.assert_allclose(np.hypot(out[:, 0], out[:, 1]), np.hypot(v[:, 0], v[:, 1]), rtol=1e-12)
    np.testing.assert_array_equal(out[:, 2], v[:, 2])
    # the last position is one hold per grip's with these cuts
    g, _ = fuse_heading(v, psi, tau, GRIP, seg)
    p0 = np.array([1.0, -2.0, 0.3])
    end_grip = integrate_velocity(t, starts, W, g, p0)[1][-1]
    frames, pos = integrate_velocity(t, starts, W, out, p0, shown_xy=shown)
    np.testing.assert_allclose(pos[-1], end_grip, atol=1e-9)
    # where the grip changes, the live hold (one hold, the walk so far) is further off than the live hold per grip
    gt = integrate_velocity(t, starts, W, np.stack([np.hypot(v[:, 0], v[:, 1]) * np.cos(psi + hold),
                                                    np.hypot(v[:, 0], v[:, 1]) * np.sin(psi + hold)], 1),
                            p0[:2])[1]
    live, h_live = fuse_heading(v[:, :2], psi, tau, LIVE)
    p_live = integrate_velocity(t, starts, W, live, p0[:2], live_hold=h_live)[1]
    ate = {name: trajectory_metrics(p, gt, RATE)["ate_yaw_aligned_m"] for name, p in
           (("live", p_live), ("live-grip", pos[:, :2]))}
    assert ate["live-grip"] < 0.5 * ate["live"]


def test_the_shown_positions_are_the_walk_so_far_integrated_anew_at_each_window():
    v, q, starts, tau, t, _ = _two_grips(change_s=40.0, n_s=60.0, seed=2)
    psi = window_phone_heading(q, starts, W)
    from ckanio.eval.grip import window_up
    up = window_up(q, starts, W)
    _, h, shown, cuts = fuse_live_grip(v, psi, tau, up)
    speed = np.hypot(v[:, 0], v[:, 1])
    for k in (5, 600, len(v) // 2 + 30, cuts[0] + 50, cuts[0] + 90, len(v) - 1):
        known = [c for c in cuts if tau[k] >= tau[c] + 2 * HALF_S]     # the cuts declared by window k
        bounds = [0] + known + [k + 1]
        holds = np.zeros(k + 1)
        for lo, hi in zip(bounds[:-1], bounds[1:]):                      # each grip's hold over its windows so far
            d = np.arctan2(v[lo:hi, 1], v[lo:hi, 0]) - psi[lo:hi]
            holds[lo:hi] = np.arctan2(np.sum(speed[lo:hi] * np.sin(d)), np.sum(speed[lo:hi] * np.cos(d)))
        along = speed[:k + 1, None] * np.stack([np.cos(psi[:k + 1] + holds), np.sin(psi[:k + 1] + holds)], 1)
        p = np.zeros(2)
        for i in range(1, k + 1):                                        # the trapezoid between window centres
            p = p + 0.5 * (along[i] + along[i - 1]) * (tau[i] - tau[i - 1])
        np.testing.assert_allclose(shown[k], p, atol=1e-9)
        assert abs(np.angle(np.exp(1j * (h[k] - holds[k])))) < 1e-12


def test_one_grip_is_the_live_hold_and_the_past_does_not_read_the_future():
    t = np.arange(int(90 * RATE)) / RATE
    q, starts, tau, t = _phone(90.0, 80.0, np.cumsum(np.full(len(t), 0.002)), rock_deg=15.0, seed=3)
    psi = window_phone_heading(q, starts, W)
    rng = np.random.default_rng(3)
    theta = psi + np.radians(40) + np.radians(30) * rng.standard_normal(len(tau))
    speed = rng.uniform(0.8, 1.4, len(tau))
    v = np.stack([speed * np.cos(theta), speed * np.sin(theta)], 1)
    out, h, shown, cuts = live_grip_walk(v, q, starts, W, tau)
    live, h_live = fuse_heading(v, psi, tau, LIVE)
    assert cuts == []
    np.testing.assert_allclose(out, live, atol=1e-12)
    np.testing.assert_allclose(h, h_live, atol=1e-12)
    p0 = np.array([0.5, 0.5])
    np.testing.assert_allclose(integrate_velocity(t, starts, W, out, p0, shown_xy=shown)[1],
                               integrate_velocity(t, starts, W, live, p0, live_hold=h_live)[1], atol=1e-9)
    v2, q2, starts2, tau2, _, _ = _two_grips()
    w = v2.copy()
    w[1800:] = -w[1800:]                                                  # the future reversed: the past as it was
    a, b = live_grip_walk(v2, q2, starts2, W, tau2), live_grip_walk(w, q2, starts2, W, tau2)
    for x, y in zip(a[:3], b[:3]):
        np.testing.assert_array_equal(x[:1800], y[:1800])


def test_it_streams_as_in_batch_across_a_grip_change(tiny_run, tiny_dataset):
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.infer import infer_stream
    from ckanio.eval.evaluate import evaluate_model
    from ckanio.storage.run_folder import CHECKPOINT, CONFIG, load_model, read_config
    from ckanio.eval.grip import device_up
    seq = load_dataset(f"ronin:{tiny_dataset}")[0]
    up = device_up(seq.q_world_device).mean(axis=0)
    axis = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])   # a turn that tilts the phone
    turn = quat_from_rotvec(np.where(seq.t[:, None] < 10.0, 0.0, np.radians(70) * axis / np.linalg.norm(axis)))
    seq = replace(seq, q_world_device=quat_mul(seq.q_world_device, turn))  # the phone re-gripped at 10 s
    cfg = ExperimentConfig.from_dict(read_config(tiny_run), str(tiny_run / CONFIG))
    model = load_model(tiny_run, CHECKPOINT)
    batch = evaluate_model(model, [seq], cfg.windows, device="cpu", quiet=True, heading_fusion_s=LIVE_GRIP)[0]
    starts = batch["window_start"]
    _, _, _, cuts = live_grip_walk(batch["v_model"], seq.q_world_device, starts, cfg.windows.window,
                                   seq.t[starts + cfg.windows.window // 2])
    assert any(abs(seq.t[starts[c] + cfg.windows.window // 2] - 10.0) < 0.5 for c in cuts)   # the change is seen
    est = []
    infer_stream(tiny_run, zip(seq.t, seq.gyro, seq.acc, seq.q_world_device), quiet=True,
                 on_estimate=est.append, heading_fusion_s=LIVE_GRIP)
    p = np.array([e.p[:2] for e in est])
    knots = batch["p_pred"][starts - starts[0], :2]
    assert len(p) >= len(knots) > 100
    np.testing.assert_allclose(p[:len(knots)], knots - knots[0], atol=1e-3)
    np.testing.assert_allclose(np.array([e.v for e in est])[:len(knots)], batch["v_pred"], atol=1e-3)
    assert np.abs(knots - knots[0]).max() > 0.1
    live = evaluate_model(model, [seq], cfg.windows, device="cpu", quiet=True, heading_fusion_s=LIVE)[0]
    assert np.abs(live["p_pred"][-1] - batch["p_pred"][-1]).max() > 1e-2   # the cut moved the positions


def test_the_cli_names_it_and_the_plain_fusion_refuses_it(tiny_run, tiny_dataset, tmp_path):
    from ckanio.eval.heading_fusion import check_time_constant, hold_name, parse_hold
    from ckanio.storage.run_folder import read_config
    from workbench.cli import main
    assert parse_hold("live-grip") == LIVE_GRIP and hold_name(LIVE_GRIP) == "live-grip"
    check_time_constant(LIVE_GRIP, stream=True)                          # causal: the stream takes it
    with pytest.raises(ValueError, match="tilt"):
        fuse_heading(np.ones((3, 2)), np.zeros(3), np.arange(3.0), LIVE_GRIP)
    out = tmp_path / "lg"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(out),
                 "--heading-fusion", "live-grip", "--quiet"]) == 0
    assert read_config(out)["inference"]["heading_fusion_s"] == "live-grip"
