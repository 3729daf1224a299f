"""Write a synthetic recording in each published layout (RoNIN lives in generate.py), so every
reader is tested on a round trip. Conventions per layout follow the readers' docstrings."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.formats.ridi import write_ridi
from ckanio.data.formats.rnin import write_rnin
from ckanio.data.formats.tlio import write_tlio
from ckanio.data.synthetic.generate import SyntheticRecording
from ckanio.utils.geometry import quat_rotate


def write_recording_ridi(rec: SyntheticRecording, folder: Path) -> Path:
    """RIDI/IMUNet processed csv: calibrated gyro, raw acce, Tango pose, game rotation vector."""
    t_ns = np.round(rec.t * 1e9).astype(np.int64) + 1_500_000_000_000_000_000
    return write_ridi(folder, t_ns=t_ns, gyro=rec.gyro_meas - rec.errors.gyro_bias0, acce=rec.acc_meas,
                      pos=rec.body.p_world, ori=rec.q_world_device, rv=rec.q_game)


def tlio_world_signals(rec: SyntheticRecording) -> tuple[np.ndarray, np.ndarray]:
    """TLIO's bias-compensated world-frame gyro and acc (gravity kept), (N, 3) each."""
    gyro = rec.gyro_meas - rec.errors.gyro_bias0
    acc = (rec.acc_meas - rec.errors.acc_bias0) * rec.errors.acc_scale
    return quat_rotate(rec.q_world_device, gyro), quat_rotate(rec.q_world_device, acc)


def write_recording_tlio(rec: SyntheticRecording, folder: Path) -> Path:
    gyro_w, acc_w = tlio_world_signals(rec)
    return write_tlio(folder, ts_us=np.round(rec.t * 1e6) + 1e12, gyro_world=gyro_w, acc_world=acc_w,
                      q_wxyz=rec.q_world_device, pos=rec.body.p_world, vel=rec.body.v_world)


def write_recording_rnin(rec: SyntheticRecording, folder: Path) -> Path:
    """SenseINS.csv at the generator's 200 Hz (the reader resamples to 100 Hz), with VIO biases."""
    n = len(rec.t)
    return write_rnin(folder, t=rec.t + 1000.0, gyro=rec.gyro_meas, acce=rec.acc_meas, q=rec.q_world_device,
                      p=rec.body.p_world, gyro_bias=np.tile(rec.errors.gyro_bias0, (n, 1)),
                      acce_bias=np.tile(rec.errors.acc_bias0, (n, 1)))


def write_recording_euroc(rec: SyntheticRecording, folder: Path, gt_every: int = 5) -> Path:
    """ASL csv: the raw IMU at 200 Hz and ground truth (pose, velocity, the constant biases) at
    200 / gt_every Hz in mav0/state_groundtruth_estimate0."""
    folder = Path(folder)
    for sub in ("imu0", "state_groundtruth_estimate0"):
        (folder / "mav0" / sub).mkdir(parents=True, exist_ok=True)
    ts = (1_400_000_000_000_000_000 + np.round(rec.t * 1e9)).astype(np.int64)
    imu = ["#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
           "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"]
    vals = np.concatenate([rec.gyro_meas, rec.acc_meas], axis=1)
    imu += [f"{ts[i]}," + ",".join(repr(float(v)) for v in vals[i]) for i in range(len(ts))]
    (folder / "mav0" / "imu0" / "data.csv").write_text("\n".join(imu) + "\n")
    head = ("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
            "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
            "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]")
    n = len(ts)
    gt_vals = np.concatenate([rec.body.p_world, rec.q_world_device, rec.body.v_world,
                              np.tile(rec.errors.gyro_bias0, (n, 1)), np.tile(rec.errors.acc_bias0, (n, 1))], axis=1)
    rows = list(range(0, n, gt_every)) + ([n - 1] if (n - 1) % gt_every else [])
    gt = [head] + [f"{ts[i]}," + ",".join(repr(float(v)) for v in gt_vals[i]) for i in rows]
    (folder / "mav0" / "state_groundtruth_estimate0" / "data.csv").write_text("\n".join(gt) + "\n")
    return folder


WRITERS = {"euroc": write_recording_euroc, "rnin": write_recording_rnin, "ridi": write_recording_ridi, "imunet": write_recording_ridi, "tlio": write_recording_tlio}
