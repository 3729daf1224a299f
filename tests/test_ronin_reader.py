"""RoNIN reader: round trip through the writer, the calibration and alignment formulas checked
against a hand-built file (written key by key with h5py, not by our writer), and bad input."""

import json

import h5py
import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.formats.ronin import read_ronin
from ckanio.data.synthetic.generate import (
    SynthConfig,
    synthesize,
    write_recording_ronin,
)
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import (
    quat_conj,
    quat_from_rotvec,
    quat_rotate,
    quat_to_matrix,
)


def hand_made(folder, n=400, calib=(1, 0, 0, 0), **overrides):
    """A RoNIN sequence written directly from the published key list."""
    rng = np.random.default_rng(0)
    t = np.arange(n) / 200.0
    game_rv = quat_from_rotvec(np.stack([0.1 * np.sin(t), 0.2 * np.cos(t), 0.5 * t], 1))
    tango_ori = quat_from_rotvec(np.stack([0.1 * np.sin(t), 0.2 * np.cos(t), 0.5 * t + 1.0], 1))
    data = {"synced/time": t, "synced/gyro_uncalib": rng.normal(size=(n, 3)), "synced/acce": rng.normal(size=(n, 3)) + [0, 0, 9.8],
            "synced/game_rv": game_rv, "pose/tango_pos": np.cumsum(rng.normal(size=(n, 3)) * 0.01, 0),
            "pose/tango_ori": tango_ori, "synced/gyro": np.zeros((n, 3))}
    data.update(overrides.pop("data", {}))
    info = {"imu_init_gyro_bias": [0.01, -0.02, 0.03], "imu_acce_bias": [0.1, 0.2, -0.1],
            "imu_acce_scale": [1.01, 0.99, 1.0], "start_calibration": list(calib), "start_frame": 0, "device": "hand"}
    info.update(overrides.pop("info", {}))
    folder.mkdir(parents=True, exist_ok=True)
    with h5py.File(folder / "data.hdf5", "w") as f:
        for k, v in data.items():
            if v is not None:
                f[k] = v
    (folder / "info.json").write_text(json.dumps(info))
    return data, info


def test_calibration_and_alignment_formulas(tmp_path):
    calib = quat_from_rotvec(np.array([0.0, 0.0, 0.3]))
    data, info = hand_made(tmp_path / "s", calib=calib)
    seq = read_ronin(tmp_path / "s")
    np.testing.assert_allclose(seq.gyro, data["synced/gyro_uncalib"] - info["imu_init_gyro_bias"])
    np.testing.assert_allclose(seq.acc, np.array(info["imu_acce_scale"]) * (data["synced/acce"] - info["imu_acce_bias"]))
    # independent: R_t = R_tango0 R_calib R_game0^T R_game_t with rotation matrices
    R = quat_to_matrix(data["pose/tango_ori"][0]) @ quat_to_matrix(calib) @ quat_to_matrix(data["synced/game_rv"][0]).T
    expect = R[None] @ quat_to_matrix(data["synced/game_rv"])
    np.testing.assert_allclose(quat_to_matrix(seq.q_world_device), expect, atol=1e-9)
    # with an identity calibration, frame 0 orientation equals Tango's
    hand_made(tmp_path / "id")
    np.testing.assert_allclose(quat_to_matrix(read_ronin(tmp_path / "id").q_world_device[0]),
                               quat_to_matrix(data["pose/tango_ori"][0]), atol=1e-9)


def test_round_trip_of_synthetic_recording(tmp_path):
    rec = synthesize(2, SynthConfig(duration_s=10))
    write_recording_ronin(rec, tmp_path / "r", SynthConfig().noise, 2)
    seq = read_ronin(tmp_path / "r")
    np.testing.assert_allclose(seq.p_world, rec.body.p_world)
    # the aligned game rotation vector differs from the truth by the yaw drift only (small over 10 s)
    up = np.array([0, 0, 1.0])  # world "up" seen in the device frame: tilt is exact
    np.testing.assert_allclose(quat_rotate(quat_conj(seq.q_world_device), up),
                               quat_rotate(quat_conj(rec.q_world_device), up), atol=1e-6)
    heading_err = np.arccos(np.clip(np.sum(quat_rotate(seq.q_world_device, [1.0, 0, 0])[:, :2] *
                                           quat_rotate(rec.q_world_device, [1.0, 0, 0])[:, :2], 1) /
                                    np.linalg.norm(quat_rotate(seq.q_world_device, [1.0, 0, 0])[:, :2], axis=1) /
                                    np.linalg.norm(quat_rotate(rec.q_world_device, [1.0, 0, 0])[:, :2], axis=1), -1, 1))
    assert np.rad2deg(np.nanmax(heading_err)) < 2.0


@pytest.mark.parametrize("case, message", [
    ("missing_key", "missing key 'synced/acce'"),
    ("nan", "NaN/Inf"),
    ("decreasing", "not strictly increasing"),
    ("zero_quat", "not a usable quaternion"),
    ("bad_shape", "has shape"),
    ("not_hdf5", "cannot read HDF5"),
    ("bad_json", "cannot read JSON"),
    ("rate", "far from this layout's 200 Hz"),
])
def test_bad_input_names_file_and_problem(tmp_path, case, message):
    folder = tmp_path / case
    n = 400
    if case == "missing_key":
        hand_made(folder, data={"synced/acce": None})
    elif case == "nan":
        acc = np.ones((n, 3)); acc[17, 1] = np.nan
        hand_made(folder, data={"synced/acce": acc})
    elif case == "decreasing":
        t = np.arange(n) / 200.0; t[50] = t[48]
        hand_made(folder, data={"synced/time": t})
    elif case == "zero_quat":
        q = np.tile([1.0, 0, 0, 0], (n, 1)); q[3] = 0
        hand_made(folder, data={"synced/game_rv": q})
    elif case == "bad_shape":
        hand_made(folder, data={"pose/tango_pos": np.zeros((n, 2))})
    elif case == "not_hdf5":
        hand_made(folder)
        (folder / "data.hdf5").write_text("time,gyro_x\n0,1\n")
    elif case == "bad_json":
        hand_made(folder)
        (folder / "info.json").write_text("{not json")
    elif case == "rate":
        hand_made(folder, data={"synced/time": np.arange(n) / 50.0})
    with pytest.raises(DataError) as e:
        read_ronin(folder)
    assert message in str(e.value)
    assert str(folder) in str(e.value)


def test_missing_folder_and_empty_dataset(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        load_dataset(f"ronin:{tmp_path / 'nope'}")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="no sequence folders"):
        load_dataset(f"ronin:{tmp_path / 'empty'}")
    with pytest.raises(DataError, match="unknown dataset kind"):
        load_dataset(f"bogus:{tmp_path}")
