"""RIDI/IMUNet and TLIO readers: round trips through the synthetic writers, files written column
by column from the published descriptions (not by our writers), and bad input."""

import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.formats.ridi import read_imunet, read_ridi
from ckanio.data.formats.tlio import read_tlio
from ckanio.data.synthetic.generate import SynthConfig, synthesize
from ckanio.data.synthetic.layouts import (
    tlio_world_signals,
    write_recording_ridi,
    write_recording_tlio,
)
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import quat_from_rotvec, quat_to_matrix

REC = synthesize(4, SynthConfig(duration_s=8.0))


def test_ridi_round_trip(tmp_path):
    seq = read_ridi(write_recording_ridi(REC, tmp_path / "a"))
    np.testing.assert_allclose(seq.t, REC.t, atol=1e-9)
    np.testing.assert_allclose(seq.gyro, REC.gyro_meas - REC.errors.gyro_bias0, atol=1e-12)
    np.testing.assert_allclose(seq.acc, REC.acc_meas, atol=1e-12)
    np.testing.assert_allclose(seq.p_world, REC.body.p_world, atol=1e-12)
    # the aligned rotation vector differs from the truth by the estimate's yaw drift only
    R = quat_to_matrix(seq.q_world_device) @ np.swapaxes(quat_to_matrix(REC.q_world_device), 1, 2)
    assert np.abs(R[:, 2, 2] - 1).max() < 1e-9 and np.abs(R[0] - np.eye(3)).max() < 1e-9
    assert read_imunet(tmp_path / "a").meta["format"] == "imunet"


def test_tlio_round_trip(tmp_path):
    seq = read_tlio(write_recording_tlio(REC, tmp_path / "b"))
    gyro_w, acc_w = tlio_world_signals(REC)
    f = seq.features()
    np.testing.assert_allclose(f[:, :3], gyro_w, atol=1e-5)
    np.testing.assert_allclose(f[:, 3:], acc_w, atol=1e-4)
    np.testing.assert_allclose(seq.v_world, REC.body.v_world)
    np.testing.assert_allclose(seq.t, REC.t, atol=1e-6)
    g = seq.features(remove_gravity=True)
    np.testing.assert_allclose(g[:, 5], acc_w[:, 2] - 9.80665, atol=1e-4)


def ridi_by_hand(folder, n=400, rate=200.0, edit=None):
    """processed/data.csv with the published RIDI columns, written line by line."""
    cols = ["time", "gyro_x", "gyro_y", "gyro_z", "acce_x", "acce_y", "acce_z", "linacce_x", "linacce_y",
            "linacce_z", "grav_x", "grav_y", "grav_z", "magnet_x", "magnet_y", "magnet_z", "pos_x", "pos_y",
            "pos_z", "ori_w", "ori_x", "ori_y", "ori_z", "rv_w", "rv_x", "rv_y", "rv_z"]
    rv0 = quat_from_rotvec(np.array([0, 0, 0.5]))
    lines = [",".join(cols)]
    for i in range(n):
        t = 10**18 + int(round(i * 1e9 / rate))  # exact integer nanoseconds
        lines.append(f"{t},0.1,0.2,0.3,0,0,9.8,0,0,0,0,0,9.8,1,2,3,{0.01 * i},0,0,1,0,0,0,"
                     f"{rv0[0]},{rv0[1]},{rv0[2]},{rv0[3]}")
    if edit:
        lines = edit(lines, cols)
    (folder / "processed").mkdir(parents=True)
    (folder / "processed" / "data.csv").write_text("\n".join(lines) + "\n")
    return folder


def test_ridi_hand_made(tmp_path):
    seq = read_ridi(ridi_by_hand(tmp_path / "h"))
    np.testing.assert_allclose(seq.gyro, np.tile([0.1, 0.2, 0.3], (400, 1)))
    np.testing.assert_allclose(seq.q_world_device, np.tile([1.0, 0, 0, 0], (400, 1)), atol=1e-12)  # ori0 rv0^-1 rv
    assert abs(seq.rate_hz - 200) < 1e-6
    assert load_dataset(f"ridi:{tmp_path}")[0].n == 400 and load_dataset(str(tmp_path))[0].meta["format"] == "ridi"


def test_tlio_hand_made(tmp_path):
    n = 300
    a = np.zeros((n, 17))
    a[:, 0] = 1e12 + np.arange(n) * 5000.0                 # ts_us
    a[:, 1:4] = [0.0, 0.0, 0.2]                             # gyro in world
    a[:, 4:7] = [0.0, 0.0, 9.81]                            # acc in world, gravity kept
    yaw = 0.2 * (a[:, 0] - a[0, 0]) * 1e-6
    a[:, 9], a[:, 10] = np.sin(yaw / 2), np.cos(yaw / 2)    # q as x, y, z, w
    a[:, 11] = np.arange(n) * 0.005                         # pos
    a[:, 14] = 1.0                                          # vel
    (tmp_path / "s").mkdir()
    np.save(tmp_path / "s" / "imu0_resampled.npy", a)
    seq = read_tlio(tmp_path / "s")
    np.testing.assert_allclose(seq.features()[:, 3:], a[:, 4:7], atol=1e-5)
    np.testing.assert_allclose(seq.gyro, np.tile([0, 0, 0.2], (n, 1)), atol=1e-12)  # yaw-invariant
    np.testing.assert_allclose(seq.q_world_device[:, 3], np.sin(yaw / 2))


def _drop_column(lines, cols):
    j = cols.index("acce_z")
    return [",".join(v for k, v in enumerate(line.split(",")) if k != j) for line in lines]


RIDI_CASES = {
    "truncated": (lambda l, c: l[:200] + [l[200][:20]] + l[201:], "fields, expected"),
    "missing_column": (_drop_column, "missing column(s) 'acce_z'"),
    "nan": (lambda l, c: l[:50] + [l[50].replace(",0.2,", ",nan,", 1)] + l[51:], "NaN/Inf"),
    "decreasing_time": (lambda l, c: l[:10] + [l[8]] + l[11:], "not strictly increasing"),
    "many_duplicates": (lambda l, c: [x for line in l for x in (line, line)][1:], "duplicates"),
    "zero_quaternion": (lambda l, c: l[:5] + [",".join(l[5].split(",")[:-4] + ["0", "0", "0", "0"])] + l[6:], "not a usable quaternion"),
    "empty": (lambda l, c: l[:1], "empty file"),
    "other_format": (lambda l, c: ["#timestamp [ns],w_RS_S_x"] + ["1,2"] * 5, "missing column(s)"),
}


@pytest.mark.parametrize("case", list(RIDI_CASES))
def test_ridi_bad_input(tmp_path, case):
    edit, message = RIDI_CASES[case]
    folder = ridi_by_hand(tmp_path / case, edit=edit)
    with pytest.raises(DataError) as e:
        read_ridi(folder)
    assert message in str(e.value) and str(folder) in str(e.value)


def test_ridi_rate_far_from_expected(tmp_path):
    with pytest.raises(DataError, match="outside the 195-205 Hz"):
        read_ridi(ridi_by_hand(tmp_path / "r", rate=100.0))


@pytest.mark.parametrize("case, message", [
    ("text", "not a readable .npy"), ("columns", "expected a numeric (N, 17) array"), ("empty", "empty array"),
    ("nan", "NaN/Inf"), ("decreasing", "not strictly increasing"), ("zero_quaternion", "no usable quaternion"),
    ("rate", "far from this layout's 200 Hz"),
])
def test_tlio_bad_input(tmp_path, case, message):
    folder = write_recording_tlio(REC, tmp_path / case)
    path = folder / "imu0_resampled.npy"
    a = np.load(path)
    if case == "text":
        path.write_text("ts_us,gyr_x\n1,2\n")
    elif case == "columns":
        np.save(path, a[:, :16])
    elif case == "empty":
        np.save(path, a[:0])
    elif case == "nan":
        a[7, 5] = np.inf
        np.save(path, a)
    elif case == "decreasing":
        a[9, 0] = a[7, 0]
        np.save(path, a)
    elif case == "rate":
        a[:, 0] = a[0, 0] + np.arange(len(a)) * 20_000.0  # 50 Hz
        np.save(path, a)
    elif case == "zero_quaternion":
        a[3, 7:11] = 0
        np.save(path, a)
    with pytest.raises(DataError) as e:
        read_tlio(folder)
    assert message in str(e.value) and str(folder) in str(e.value)


def test_rnin_round_trip_resamples_to_100_hz(tmp_path):
    from ckanio.data.formats.rnin import read_rnin
    from ckanio.data.synthetic.layouts import write_recording_rnin
    seq = read_rnin(write_recording_rnin(REC, tmp_path / "r"))
    assert abs(seq.rate_hz - 100.0) < 1e-6 and seq.n == (len(REC.t) - 1) // 2 + 1
    np.testing.assert_allclose(seq.gyro, (REC.gyro_meas - REC.errors.gyro_bias0)[::2], atol=1e-9)  # grid hits every other sample
    np.testing.assert_allclose(seq.acc, (REC.acc_meas - REC.errors.acc_bias0)[::2], atol=1e-9)
    np.testing.assert_allclose(seq.p_world, REC.body.p_world[::2], atol=1e-9)
    np.testing.assert_allclose(np.abs(np.sum(seq.q_world_device * REC.q_world_device[::2], 1)), 1.0, atol=1e-9)


def test_rnin_hand_made_with_vio_fallback_and_bad_input(tmp_path):
    from ckanio.data.formats.rnin import read_rnin
    folder = tmp_path / "h"
    folder.mkdir()
    head = ("time,gyro_x,gyro_y,gyro_z,acce_x,acce_y,acce_z,vio_q_w,vio_q_x,vio_q_y,vio_q_z,vio_p_x,vio_p_y,vio_p_z,"
            "vio_gyro_bias_x,vio_gyro_bias_y,vio_gyro_bias_z,vio_acce_bias_x,vio_acce_bias_y,vio_acce_bias_z")
    rows = [f"{i * 0.005},0.1,0,0,0,0,9.9,1,0,0,0,{i * 0.005},0,0,0.1,0,0,0,0,0.1" for i in range(401)]
    (folder / "SenseINS.csv").write_text(head + "\n" + "\n".join(rows) + "\n")
    seq = read_rnin(folder)
    assert seq.meta["ground_truth"] == "vio" and seq.n == 201
    np.testing.assert_allclose(seq.gyro, 0, atol=1e-12)
    np.testing.assert_allclose(seq.acc[:, 2], 9.8, atol=1e-12)
    np.testing.assert_allclose(seq.p_world[:, 0], seq.t, atol=1e-12)
    (folder / "SenseINS.csv").write_text(head + "\n" + "\n".join(rows[:5] + [rows[5].replace("9.9", "inf")] + rows[6:]))
    with pytest.raises(DataError, match="NaN/Inf"):
        read_rnin(folder)
    (folder / "SenseINS.csv").write_text(head.replace("acce_z", "acc_z") + "\n" + "\n".join(rows))
    with pytest.raises(DataError, match="missing column"):
        read_rnin(folder)


def test_a_few_duplicate_timestamps_are_repaired_and_reported(tmp_path):
    folder = ridi_by_hand(tmp_path / "dup", edit=lambda l, c: l[:10] + [l[9]] + l[10:])  # row 9 written twice
    seq = read_ridi(folder)
    assert seq.n == 400 and seq.meta["repairs"] == ["dropped 1 sample(s) with a duplicate timestamp"]
    from ckanio.data.summary import inspect_dataset
    rows = inspect_dataset(f"ridi:{tmp_path}")
    assert "repaired: dropped 1 sample" in rows[0]["status"]


def test_euroc_round_trip(tmp_path):
    from ckanio.data.formats.euroc import read_euroc
    from ckanio.data.synthetic.layouts import write_recording_euroc
    seq = read_euroc(write_recording_euroc(REC, tmp_path / "e"))
    assert seq.n == len(REC.t)
    np.testing.assert_allclose(seq.gyro, REC.gyro_meas - REC.errors.gyro_bias0, atol=1e-12)
    np.testing.assert_allclose(seq.acc, REC.acc_meas - REC.errors.acc_bias0, atol=1e-12)
    # ground truth at 40 Hz, interpolated back to 200 Hz: close to the 200 Hz truth
    np.testing.assert_allclose(seq.p_world, REC.body.p_world, atol=2e-3)
    dots = np.abs(np.sum(seq.q_world_device * REC.q_world_device, 1))
    assert np.degrees(2 * np.arccos(np.clip(dots, -1, 1))).max() < 1.0


@pytest.mark.parametrize("layout", ["ronin", "ridi", "imunet", "tlio", "rnin", "euroc"])
def test_training_runs_end_to_end_on_every_layout(layout, tmp_path):
    """Synthetic walks written in each layout -> `workbench train --data <layout>:PATH`."""
    import subprocess
    import sys
    from pathlib import Path

    from ckanio.data.synthetic.generate import write_recording_ronin
    from ckanio.data.synthetic.layouts import WRITERS
    root = tmp_path / "data"
    for i in range(4):
        rec = synthesize(70 + i, SynthConfig(duration_s=12.0))
        if layout == "ronin":
            write_recording_ronin(rec, root / f"w{i}", SynthConfig().noise, 70 + i)
        else:
            WRITERS[layout](rec, root / f"w{i}")
    window = ["--window", "100"] if layout == "rnin" else []
    top = Path(__file__).resolve().parents[1]
    r = subprocess.run([sys.executable, "-m", "workbench.cli", "train", "--data", f"{layout}:{root}", "--epochs", "1",
                        "--lr", "1e-3", "--batch-size", "64", "--stride", "40", *window, "--model-args", "channels", "[8,8,8]",
                        "head_hidden", "8", "--out", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, cwd=top, env={"PYTHONPATH": str(top), "PATH": "/usr/bin:/bin"},
                       timeout=300)
    assert r.returncode == 0, r.stderr[-1500:]
    assert (tmp_path / "run" / "predictions.h5").is_file()
