"""Grip changes (ckanio/eval/grip.py) and one hold per grip (``--heading-fusion grip``): on a planted walk whose
phone is put elsewhere (its tilt and its hold change at once) the cut is found where it happened and each piece gets
its own hold; a walk in one grip with a rocking hand is not cut and is one hold per walk; the tilt change against an
angle written out; through the CLI it is scored and refused by the stream."""

from __future__ import annotations

import numpy as np

from ckanio.eval.grip import HALF_S, grip_segments, tilt_change
from ckanio.eval.heading_fusion import GRIP, WALK, fuse_heading
from ckanio.utils.geometry import quat_from_rotvec, quat_mul

RATE, W, STRIDE = 200.0, 200, 10


def _walk(n_s: float, tilt_deg, yaw, rock_deg: float = 8.0, seed: int = 0):
    """A phone (N samples) whose tilt about x is ``tilt_deg`` (N,) plus a rocking of ``rock_deg`` at 1.8 Hz, turned
    by ``yaw`` (N,) rad about the vertical."""
    rng = np.random.default_rng(seed)
    n = int(n_s * RATE)
    t = np.arange(n) / RATE
    tilt = np.radians(np.broadcast_to(tilt_deg, (n,)) + rock_deg * np.sin(2 * np.pi * 1.8 * t)
                      + rng.normal(0, 1.0, n))
    q = quat_mul(quat_from_rotvec(np.stack([np.zeros(n), np.zeros(n), np.broadcast_to(yaw, (n,))], 1)),
                 quat_from_rotvec(np.stack([tilt, np.zeros(n), np.zeros(n)], 1)))
    starts = np.arange(0, n - W - 1, STRIDE)
    return q, starts, t[starts + W // 2]


def test_a_new_grip_is_cut_where_it_happened_and_one_grip_is_not_cut():
    n_s = 120.0
    t = np.arange(int(n_s * RATE)) / RATE
    q, starts, tau = _walk(n_s, np.where(t < 70.0, 80.0, 20.0), np.cumsum(np.full(len(t), 0.002)))
    seg = grip_segments(q, starts, W, tau)
    assert set(np.unique(seg)) == {0, 1}
    assert abs(tau[np.argmax(seg == 1)] - 70.0) < 0.5
    q1, starts1, tau1 = _walk(n_s, 80.0, np.cumsum(np.full(len(t), 0.002)), rock_deg=15.0, seed=1)
    assert (grip_segments(q1, starts1, W, tau1) == 0).all()
    a = tilt_change(q1, starts1, W, tau1)
    assert a.max() < 10 and (a[tau1 < tau1[0] + HALF_S] == 0).all()


def test_the_tilt_change_is_the_angle_between_the_two_halves():
    q, starts, tau = _walk(30.0, 50.0, 0.0, rock_deg=0.0)
    k = len(tau) // 2
    q2, _, _ = _walk(30.0, np.where(np.arange(6000) / RATE < tau[k], 50.0, 85.0), 0.0, rock_deg=0.0)
    a = tilt_change(q2, starts, W, tau)
    # written out: the up vector in the device frame is (0, sin tilt, cos tilt) for a tilt about x; the windows
    # before tau_k are at 50 deg, those after it at 85 (except the few that straddle it), so the angle is under 35
    assert 25 < a[k] < 35.5 and a[k] == a.max()
    assert tilt_change(q, starts, W, tau).max() < 1.0


def test_one_hold_per_grip_gives_each_piece_its_own_hold():
    rng = np.random.default_rng(4)
    k = 2000
    seg = (np.arange(k) >= 1200).astype(int)
    hold = np.where(seg == 0, np.radians(10), np.radians(-150))
    psi = np.cumsum(rng.normal(0, 0.03, k))
    theta = psi + hold + np.radians(25) * rng.standard_normal(k)
    speed = rng.uniform(0.8, 1.4, k)
    v = np.stack([speed * np.cos(theta), speed * np.sin(theta)], 1)
    tau = np.arange(k) * 0.05
    _, h = fuse_heading(v, psi, tau, GRIP, seg)
    assert np.degrees(np.abs(np.angle(np.exp(1j * (h - hold))))).max() < 3
    _, h_walk = fuse_heading(v, psi, tau, WALK)
    np.testing.assert_array_equal(fuse_heading(v, psi, tau, GRIP, np.zeros(k, int))[1], h_walk)
    try:
        fuse_heading(v, psi, tau, GRIP)
    except ValueError as e:
        assert "grip segments" in str(e)
    else:
        raise AssertionError("one hold per grip without segments was not refused")


def test_infer_scores_it_and_the_stream_refuses_it(tiny_run, tiny_dataset, tmp_path):
    from ckanio.data.dataset import load_dataset
    from ckanio.deploy.streaming import write_imu_csv
    from ckanio.storage.run_folder import read_config, read_predictions
    from workbench.cli import main
    out = tmp_path / "grip"
    assert main(["infer", str(tiny_run), "--data", f"ronin:{tiny_dataset}", "--out", str(out),
                 "--heading-fusion", "grip", "--quiet"]) == 0
    assert read_config(out)["inference"]["heading_fusion_s"] == "grip"
    assert all(np.isfinite(p["heading_hold"]).all() for p in read_predictions(out).values())
    imu = write_imu_csv(load_dataset(f"ronin:{tiny_dataset}")[0], tmp_path / "imu.csv")
    assert main(["infer", str(tiny_run), "--stream", str(imu), "--heading-fusion", "grip", "--out",
                 str(tmp_path / "s.csv"), "--quiet"]) == 2
    assert not (tmp_path / "s.csv").exists()
