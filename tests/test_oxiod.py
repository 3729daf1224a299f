"""The OxIOD reader: hand-made walks in the published layout (no header, 16 + 9 columns, a folder name with a
space, the Time column too coarse to use), the frames (specific force +g up, CoreMotion's Euler order, the
Vicon rig's rotation B solved by hand-eye calibration), both orientations, and refusals of bad copies;
then the four real handheld walks when ../shared is present."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.formats.oxiod import (
    coremotion_matrix,
    gravity_residual,
    hand_eye,
    read_oxiod,
)
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import GRAVITY_M_S2, matrix_to_quat, quat_to_matrix

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "oxiod_handheld"


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


B_TRUE = _rot(np.array([0.3, -1.0, 0.4]), 0.7)     # rig to phone
W_TRUE = _rot(np.array([0.0, 0.0, 1.0]), 1.1)      # CoreMotion's world -> Vicon's: a yaw
FIELD_WORLD = np.array([15.0, 4.0, -37.0])          # the magnetic field in the drift-free world (uT)


def _walk(n: int = 3000, seed: int = 0, drift_deg_s: float = 0.0):
    """A phone walking a circle at 0.8 m/s with a wobbling attitude; the files OxIOD would hold."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    roll = 0.2 * np.sin(2 * np.pi * 1.5 * t) + 0.1
    pitch = 0.4 + 0.15 * np.sin(2 * np.pi * 0.7 * t + 1)
    yaw = 0.3 * t + np.radians(drift_deg_s) * t  # turning, plus CoreMotion's drift against Vicon
    R_cm = coremotion_matrix(roll, pitch, yaw)
    R_true = coremotion_matrix(roll, pitch, 0.3 * t)  # the phone's drift-free attitude
    R_vicon = W_TRUE @ R_true @ B_TRUE
    g_dev = np.einsum("nji,j->ni", R_cm, [0.0, 0.0, -1.0])  # CoreMotion's gravity in g: world -z
    user = rng.normal(0, 0.05, (n, 3))
    rate = np.gradient(np.stack([roll, pitch, yaw], 1), axis=0) * 100  # not exact body rates; not checked here
    # the Earth's field (uT, Oxford's inclination ~67 deg) in the drift-free world, read in the device frame, plus noise
    mag = np.einsum("nji,j->ni", R_true, FIELD_WORLD) + rng.normal(0, 1, (n, 3))
    imu = np.column_stack([np.full(n, 1.4955e11), roll, pitch, yaw, rate, g_dev, user, mag])
    p = np.column_stack([2 * np.cos(0.4 * t), 2 * np.sin(0.4 * t), np.full(n, 1.2)])
    q = matrix_to_quat(R_vicon)  # wxyz
    vi = np.column_stack([np.full(n, 1.4955e11), 55308 + np.arange(n), p, q[:, 1], q[:, 2], q[:, 3], q[:, 0]])
    return imu, vi, R_true, g_dev, user


def _write(root: Path, rel: str, k: int, imu: np.ndarray, vi: np.ndarray) -> Path:
    syn = root / rel / "syn"
    syn.mkdir(parents=True, exist_ok=True)
    np.savetxt(syn / f"imu{k}.csv", imu, delimiter=",", fmt="%.6g")
    np.savetxt(syn / f"vi{k}.csv", vi, delimiter=",", fmt="%.8g")
    return syn / f"imu{k}.csv"


@pytest.fixture()
def layout(tmp_path):
    root = tmp_path / "oxiod"
    for rel, k, seed in (("handheld/data1", 2, 0), ("handheld/data1", 3, 1), ("multi users/user2", 4, 2)):
        imu, vi, *_ = _walk(seed=seed)
        _write(root, rel, k, imu, vi)
    return root


def test_euler_order_turns_gravity_into_world_down():
    imu, _, _, g_dev, _ = _walk(500)
    R = coremotion_matrix(imu[:, 1], imu[:, 2], imu[:, 3])
    assert gravity_residual(R, g_dev) < 1e-9
    wrong = coremotion_matrix(imu[:, 3], imu[:, 2], imu[:, 1])  # another order reads gravity elsewhere
    assert gravity_residual(wrong, g_dev) > 0.5


def test_hand_eye_recovers_the_rig_rotation():
    imu, vi, R_true, *_ = _walk(2000)
    R_cm = coremotion_matrix(imu[:, 1], imu[:, 2], imu[:, 3])
    R_vicon = quat_to_matrix(vi[:, [8, 5, 6, 7]])
    B, W = hand_eye(R_vicon, R_cm, 100)
    np.testing.assert_allclose(B, B_TRUE, atol=1e-6)
    np.testing.assert_allclose(W, W_TRUE, atol=1e-6)


def test_reader_reads_the_layout_in_both_orientations(layout):
    seqs = load_dataset(f"oxiod:{layout}")
    assert [s.name for s in seqs] == ["handheld_data1_imu2", "handheld_data1_imu3", "multi-users_user2_imu4"]
    s = seqs[0]
    imu, vi, R_true, g_dev, user = _walk(seed=0)
    assert s.rate_hz == pytest.approx(100.0) and s.t[0] == 0 and "row index" in s.meta["clock"]
    np.testing.assert_allclose(s.acc, -(g_dev + user) * GRAVITY_M_S2, atol=1e-4)
    np.testing.assert_allclose(s.p_world, vi[:, 2:5], atol=1e-6)
    # world z reads +g at rest: the specific force rotated into the (Vicon) world, averaged over the walk
    acc_world = np.einsum("nij,nj->ni", quat_to_matrix(s.q_world_device), s.acc)
    assert np.mean(acc_world[:, 2]) == pytest.approx(GRAVITY_M_S2, abs=0.05)
    assert s.meta["orientation"].startswith("coremotion")
    rig = load_dataset(f"oxiod-rig:{layout}")[0]
    assert rig.meta["orientation"].startswith("rig")
    np.testing.assert_allclose(quat_to_matrix(rig.q_world_device), W_TRUE @ R_true, atol=1e-5)
    assert load_dataset(str(layout))[0].meta["format"] == "oxiod"  # a bare path is detected


def _drifting(tmp_path, n: int, kind: str):
    """A walk whose CoreMotion attitude drifts 0.5 deg/s, read as ``oxiod`` and as ``kind``, and yaw_err_deg(seq, k):
    |yaw| (deg) of a sequence's orientation at row k against the true one."""
    imu, vi, R_true, *_ = _walk(n, drift_deg_s=0.5)
    path = _write(tmp_path / "ox", "handheld/data1", 2, imu, vi)
    truth = W_TRUE @ R_true

    def yaw_err_deg(seq, k):
        R = quat_to_matrix(seq.q_world_device[k]) @ truth[k].T
        return abs(np.degrees(np.arctan2(R[1, 0], R[0, 0])))
    return read_oxiod(path, tmp_path / "ox"), read_oxiod(path, tmp_path / "ox", kind=kind), yaw_err_deg


def test_coremotion_orientation_keeps_its_drift_and_the_rig_one_does_not(tmp_path):
    cm, rig, yaw_err_deg = _drifting(tmp_path, 6000, "oxiod-rig")
    assert yaw_err_deg(cm, 500) < 6 and yaw_err_deg(cm, 5999) > 15  # aligned at the start, then drifts
    assert max(yaw_err_deg(rig, 500), yaw_err_deg(rig, 5999)) < 1.0


def test_the_magnetometer_takes_coremotions_steady_drift_out(tmp_path):
    cm, mag, yaw_err_deg = _drifting(tmp_path, 12000, "oxiod-mag")
    assert yaw_err_deg(cm, 11999) > 50  # 0.5 deg/s for two minutes
    # the rate's prior (zero, worth compass.PRIOR_S of field) holds the first half-minute back, then it settles
    assert max(yaw_err_deg(mag, k) for k in range(0, 12000, 500)) < 10 and yaw_err_deg(mag, 11999) < 2
    assert mag.meta["orientation"].startswith("coremotion") and "magnetometer" in mag.meta["orientation"]
    assert mag.meta["compass_drift_deg_s"] == pytest.approx(0.5, abs=0.02)
    np.testing.assert_array_equal(mag.acc, cm.acc)
    assert load_dataset(f"oxiod-mag:{tmp_path / 'ox'}")[0].meta["format"] == "oxiod-mag"


@pytest.mark.parametrize("damage, message", [
    ("missing_vi", "missing: OxIOD keeps the Vicon ground truth"),
    ("row_mismatch", "has 2995 rows, imu2.csv 3000"),
    ("non_numeric", "non-numeric value"),
    ("non_unit_quaternion", "not a unit quaternion"),
    ("wrong_columns", "has 12 fields, expected 16"),
])
def test_bad_copies_are_one_clear_error(layout, damage, message):
    syn = layout / "handheld" / "data1" / "syn"
    imu, vi = syn / "imu2.csv", syn / "vi2.csv"
    if damage == "missing_vi":
        vi.unlink()
    elif damage == "row_mismatch":
        vi.write_text("\n".join(vi.read_text().splitlines()[:-5]) + "\n")
    elif damage == "non_numeric":
        lines = imu.read_text().splitlines()
        lines[10] = lines[10].replace(lines[10].split(",")[4], "abc", 1)
        imu.write_text("\n".join(lines) + "\n")
    elif damage == "non_unit_quaternion":
        lines = vi.read_text().splitlines()
        cells = lines[7].split(",")
        cells[5:9] = ["0.5", "0.5", "0.5", "0.2"]
        lines[7] = ",".join(cells)
        vi.write_text("\n".join(lines) + "\n")
    else:
        lines = imu.read_text().splitlines()
        lines[0] = ",".join(lines[0].split(",")[:12])
        imu.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataError, match=message) as e:
        load_dataset(f"oxiod:{layout}")
    assert "\n" not in str(e.value) and ("vi2.csv" in str(e.value) or "imu2.csv" in str(e.value))


@pytest.mark.shared
@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data/oxiod_handheld is absent")
def test_the_four_real_handheld_walks():
    seqs = load_dataset(f"oxiod:{SHARED}")
    assert len(seqs) == 4 and sum(s.duration_s for s in seqs) == pytest.approx(16 * 60, rel=0.05)
    for s in seqs:
        assert s.meta["gravity_residual_m_s2"] < 0.05
        acc_world = np.einsum("nij,nj->ni", quat_to_matrix(s.q_world_device), s.acc)
        assert np.median(acc_world[:, 2]) == pytest.approx(GRAVITY_M_S2, abs=0.3)  # world z reads +g
        path = np.sum(np.linalg.norm(np.diff(s.p_world[:, :2], axis=0), axis=1))
        assert 120 < path < 260  # the README: 147-241 m per walk
    rig = load_dataset(f"oxiod-rig:{SHARED}")
    assert all(r.meta["orientation"].startswith("rig") for r in rig)


def test_a_copy_with_spaces_and_extra_files_reads(layout):
    (layout / "handheld" / "data1" / "syn" / "notes.txt").write_text("x")
    shutil.copytree(layout / "multi users", layout / "multi users copy")
    names = [s.name for s in load_dataset(f"oxiod:{layout}")]
    assert "multi-users-copy_user2_imu4" in names and len(names) == 4
