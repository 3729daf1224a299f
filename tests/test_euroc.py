"""EuRoC reader: a hand-written file in the published layout, bad input, and the real V1_01 cut
in ../shared/data (skipped when absent).

Measured on the real cut (7,797 IMU samples, 39 s, 36 m): integrating the interpolated GT
velocity reproduces the GT path to 2.4 cm; world-frame acceleration minus gravity, integrated
over 0.5 s windows, matches the GT velocity change to 0.021 m/s RMS (max 0.066 m/s; the GT
velocity change itself is 0.24-0.51 m/s RMS), i.e. mean acceleration to about 0.04 m/s^2.
"""

import numpy as np
import pytest
from conftest import SHARED

from ckanio.data.dataset import load_dataset
from ckanio.data.formats.euroc import read_euroc
from ckanio.utils.arrays import cumulative_trapezoid
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import GRAVITY_M_S2, quat_from_rotvec, quat_rotate

EUROC = SHARED / "data" / "euroc_v101_40s"
IMU_HEAD = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
GT_HEAD = ("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
           "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
           "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]")


def hand_made(root, n_imu=600, gt_dir="state_groundtruth_estimate0", imu_rows=None):
    """A constant-velocity, constant-yaw-rate motion written line by line from the published columns."""
    (root / "mav0" / "imu0").mkdir(parents=True)
    (root / "mav0" / gt_dir).mkdir(parents=True)
    t0 = 1_403_715_523_912_140_000
    lines = [IMU_HEAD]
    for i in range(n_imu):
        lines.append(f"{t0 + i * 5_000_000},0.01,0.02,0.3,0.1,0.2,{9.80665 + 0.3}")
    (root / "mav0" / "imu0" / "data.csv").write_text("\n".join(imu_rows or lines) + "\n")
    gt = [GT_HEAD]
    for j in range(n_imu // 5 + 2):
        ts = t0 - 10_000_000 + j * 25_000_000
        s = (ts - t0) * 1e-9
        q = quat_from_rotvec(np.array([0, 0, 0.3 * s]))
        gt.append(f"{ts},{1.0 * s},{0.5 * s},1.0,{q[0]},{q[1]},{q[2]},{q[3]},1.0,0.5,0.0,0.01,0.02,0.0,0.1,0.2,0.3")
    (root / "mav0" / gt_dir / "data.csv").write_text("\n".join(gt) + "\n")
    return root


def test_hand_made_file_reads_with_interpolation_and_bias_removal(tmp_path):
    seq = read_euroc(hand_made(tmp_path / "V1"))
    assert seq.t[0] == 0.0 and abs(seq.rate_hz - 200.0) < 1e-6
    np.testing.assert_allclose(seq.gyro, np.tile([0, 0, 0.3], (seq.n, 1)), atol=1e-12)   # w - b_w
    np.testing.assert_allclose(seq.acc, np.tile([0, 0, 9.80665], (seq.n, 1)), atol=1e-12)  # a - b_a
    np.testing.assert_allclose(seq.p_world[:, 0], seq.t, atol=1e-9)                       # linear interp
    yaw = 2 * np.arctan2(seq.q_world_device[:, 3], seq.q_world_device[:, 0])
    np.testing.assert_allclose(yaw, 0.3 * seq.t, atol=1e-9)                               # slerp
    assert read_euroc(hand_made(tmp_path / "gt0", gt_dir="gt0")).n == seq.n
    assert load_dataset(f"euroc:{tmp_path}", names=["V1"])[0].n == seq.n


@pytest.mark.parametrize("case, message", [
    ("empty", "empty file"), ("missing_column", "missing column(s) 'a_RS_S_z'"),
    ("truncated", "fields, expected 7"), ("nan", "NaN/Inf"), ("decreasing", "not strictly increasing"),
    ("no_gt", "no ground truth"), ("text", "non-numeric"), ("rate", "far from this layout's 200 Hz"),
])
def test_bad_input(tmp_path, case, message):
    t0 = 1_403_715_523_912_140_000
    rows = [IMU_HEAD] + [f"{t0 + i * 5_000_000},0,0,0,0,0,9.8" for i in range(600)]
    if case == "empty":
        rows = [IMU_HEAD]
    elif case == "missing_column":
        rows = [",".join(IMU_HEAD.split(",")[:-1])] + [",".join(r.split(",")[:-1]) for r in rows[1:]]
    elif case == "truncated":
        rows[300] = rows[300][:12]
    elif case == "nan":
        rows[200] = rows[200].replace(",0,0,0,", ",nan,0,0,", 1)
    elif case == "decreasing":
        rows[100], rows[101] = rows[101], rows[100]
    elif case == "text":
        rows[50] = rows[50].replace("9.8", "nine")
    elif case == "rate":
        rows = [IMU_HEAD] + [f"{t0 + i * 2_000_000},0,0,0,0,0,9.8" for i in range(600)]  # 500 Hz
    root = hand_made(tmp_path / case, imu_rows=rows)
    if case == "no_gt":
        (root / "mav0" / "state_groundtruth_estimate0" / "data.csv").unlink()
    with pytest.raises(DataError) as e:
        read_euroc(root)
    assert message in str(e.value) and str(root) in str(e.value)


real = pytest.mark.skipif(not EUROC.is_dir(), reason="../shared/data/euroc_v101_40s is absent")


@pytest.mark.shared
@real
def test_real_euroc_cut_is_consistent():
    s = read_euroc(EUROC)
    assert s.n == 7797 and abs(s.rate_hz - 200) < 0.01 and 38 < s.duration_s < 40
    p = s.p_world[0] + cumulative_trapezoid(s.v_world, dt=1 / 200)
    assert np.abs(p - s.p_world).max() < 0.05
    a_w = quat_rotate(s.q_world_device, s.acc) - np.array([0, 0, GRAVITY_M_S2])
    w = 100
    dv_imu = np.array([np.trapezoid(a_w[i:i + w + 1], s.t[i:i + w + 1], axis=0) for i in range(0, s.n - w - 1, 20)])
    dv_gt = np.array([s.v_world[i + w] - s.v_world[i] for i in range(0, s.n - w - 1, 20)])
    rms = np.sqrt(np.mean((dv_imu - dv_gt) ** 2, axis=0))
    assert (rms < 0.03).all() and np.sqrt(np.mean(dv_gt ** 2)) > 0.2


@pytest.mark.shared
@real
def test_evaluation_end_to_end_on_the_real_cut(tiny_run):
    """A model trained on synthetic walks, scored on a real (flying) recording: the pipeline works
    on real signals; the numbers are poor by nature (a MAV is no pedestrian)."""
    from ckanio.data.windows import WindowConfig
    from ckanio.eval.evaluate import evaluate_model
    from ckanio.storage.run_folder import load_model
    r = evaluate_model(load_model(tiny_run), [read_euroc(EUROC)], WindowConfig(), quiet=True)[0]
    assert np.isfinite(r["metrics"]["ate_m"]) and r["metrics"]["path_length_m"] > 30
    np.testing.assert_allclose(r["p_pred"][0], r["p_gt"][0])
