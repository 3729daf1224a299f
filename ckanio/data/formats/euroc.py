"""EuRoC MAV, ASL csv layout (Burri et al., IJRR 2016).

    <seq>/mav0/imu0/data.csv    #timestamp [ns], w_RS_S_x/y/z [rad/s], a_RS_S_x/y/z [m/s^2]  (IMU frame S)
    <seq>/mav0/state_groundtruth_estimate0/data.csv  or  <seq>/mav0/gt0/data.csv
        #timestamp, p_RS_R_x/y/z [m], q_RS_w/x/y/z, v_RS_R_x/y/z [m/s], b_w_RS_S_x/y/z, b_a_RS_S_x/y/z

Frames: R is the gravity-aligned world frame (z up); q_RS rotates IMU-frame vectors into R, so it
is our ``q_world_device``. Ground truth is on its own timestamps: it is interpolated onto the IMU
times inside the overlap (linear for position, velocity and biases, slerp for rotation); IMU
samples outside the ground truth are dropped. The ground truth's bias estimates are subtracted
(gyro = w - b_w, acc = a - b_a), as EuRoC-trained inertial odometry usually does.
Times are seconds since the first kept IMU sample; the absolute start (ns) is in ``meta``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.formats.csvio import read_numeric_csv
from ckanio.data.sequence import ImuSequence
from ckanio.data.timestamps import check_rate, keep_increasing
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import first_unusable_quaternion, quat_normalize, quat_slerp

IMU = Path("mav0/imu0/data.csv")
GT_CANDIDATES = (Path("mav0/state_groundtruth_estimate0/data.csv"), Path("mav0/gt0/data.csv"))
IMU_COLS = ["timestamp"] + [f"w_RS_S_{a}" for a in "xyz"] + [f"a_RS_S_{a}" for a in "xyz"]
GT_COLS = (["timestamp"] + [f"p_RS_R_{a}" for a in "xyz"] + [f"q_RS_{a}" for a in "wxyz"]
           + [f"v_RS_R_{a}" for a in "xyz"] + [f"b_w_RS_S_{a}" for a in "xyz"] + [f"b_a_RS_S_{a}" for a in "xyz"])


def is_euroc_sequence(folder: Path) -> bool:
    return (folder / IMU).is_file()


def _stack(cols: dict, names: list[str]) -> np.ndarray:
    return np.stack([cols[n] for n in names], axis=1)


def read_euroc(folder: str | Path) -> ImuSequence:
    folder = Path(folder)
    imu_path = folder / IMU
    gt_path = next((folder / p for p in GT_CANDIDATES if (folder / p).is_file()), None)
    if gt_path is None:
        raise DataError(folder / "mav0", "no ground truth (state_groundtruth_estimate0/data.csv or gt0/data.csv)")
    imu = read_numeric_csv(imu_path, IMU_COLS, int_columns=("timestamp",))
    gt = read_numeric_csv(gt_path, GT_COLS, int_columns=("timestamp",))
    repairs = []
    for path, cols in ((imu_path, imu), (gt_path, gt)):
        mask, notes = keep_increasing(cols["timestamp"], path, row_offset=2)
        for key in cols:
            cols[key] = cols[key][mask]
        repairs += [f"{path.name}: {n}" for n in notes]
    t_imu, t_gt = imu["timestamp"], gt["timestamp"]
    keep = (t_imu >= t_gt[0]) & (t_imu <= t_gt[-1])
    if keep.sum() < 2:
        raise DataError(imu_path, "IMU and ground truth do not overlap in time")
    t0 = t_imu[keep][0]
    t = (t_imu[keep] - t0).astype(np.float64) * 1e-9   # int64 ns differences are exact
    check_rate(t, 200.0, imu_path)
    tg = (t_gt - t0).astype(np.float64) * 1e-9
    q_gt = _stack(gt, [f"q_RS_{a}" for a in "wxyz"])
    bad = first_unusable_quaternion(q_gt)
    if bad:
        raise DataError(gt_path, f"row {bad[0] + 2} is not a usable quaternion (norm {bad[1]:.3g})")

    def lerp(names: list[str]) -> np.ndarray:
        return np.stack([np.interp(t, tg, gt[n]) for n in names], axis=1)

    b_w, b_a = lerp([f"b_w_RS_S_{a}" for a in "xyz"]), lerp([f"b_a_RS_S_{a}" for a in "xyz"])
    seq = ImuSequence(
        name=folder.name, t=t,
        gyro=_stack(imu, IMU_COLS[1:4])[keep] - b_w,
        acc=_stack(imu, IMU_COLS[4:7])[keep] - b_a,
        q_world_device=quat_normalize(quat_slerp(t, tg, q_gt)),
        p_world=lerp([f"p_RS_R_{a}" for a in "xyz"]), v_world=lerp([f"v_RS_R_{a}" for a in "xyz"]),
        source=str(imu_path), meta={"format": "euroc", "t0_ns": int(t0), "ground_truth": str(gt_path), "repairs": repairs})
    return seq.validate()
