"""TLIO (Liu et al., RA-L 2020): ``<seq>/imu0_resampled.npy``, 200 Hz, 17 columns

    ts_us (1), gyr_compensated_rotated_in_World (3), acc_compensated_rotated_in_World (3),
    qxyzw_World_Device (4, x,y,z,w order!), pos_World_Device (3), vel_World (3)

already bias-compensated and rotated into the gravity-aligned world frame (gravity kept in acc).
To keep ImuSequence's meaning (device-frame IMU + orientation), the world-frame signals are
rotated back into the device frame with the file's own orientation; ``features()`` rotates them
forward again, giving TLIO's world-frame signals to float precision. The paper's "TLIO (w/o
gravity)" is ``--remove-gravity`` on this data.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.sequence import ImuSequence
from ckanio.data.timestamps import check_rate, keep_increasing
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import (
    first_unusable_quaternion,
    quat_conj,
    quat_normalize,
    quat_rotate,
)

DATA = "imu0_resampled.npy"
N_COLS = 17


def is_tlio_sequence(folder: Path) -> bool:
    return (folder / DATA).is_file()


def read_tlio(folder: str | Path) -> ImuSequence:
    folder = Path(folder)
    path = folder / DATA
    if not path.is_file():
        raise DataError(path, "file does not exist")
    try:
        a = np.load(path, allow_pickle=False)
    except Exception as e:  # numpy parses the header with ast: a damaged one raises SyntaxError, TokenError, ...
        raise DataError(path, f"not a readable .npy array ({e.__class__.__name__}: {str(e)[:80]})") from None
    if a.ndim != 2 or a.shape[1] != N_COLS or not np.issubdtype(a.dtype, np.number):
        raise DataError(path, f"expected a numeric (N, {N_COLS}) array, got {a.dtype} {a.shape}")
    a = a.astype(np.float64)
    if a.shape[0] == 0:
        raise DataError(path, "empty array (no samples)")
    mask, repairs = keep_increasing(a[:, 0], path, row_offset=0)
    a = a[mask]
    ts_us = a[:, 0]
    check_rate((ts_us - ts_us[0]) * 1e-6, 200.0, path)
    q_xyzw = a[:, 7:11]
    bad = first_unusable_quaternion(q_xyzw)
    if bad:
        raise DataError(path, f"row {bad[0]} has no usable quaternion (norm {bad[1]:.3g})")
    q = quat_normalize(q_xyzw[:, [3, 0, 1, 2]])  # x,y,z,w -> w,x,y,z
    q_inv = quat_conj(q)
    seq = ImuSequence(name=folder.name, t=(ts_us - ts_us[0]) * 1e-6, gyro=quat_rotate(q_inv, a[:, 1:4]),
                      acc=quat_rotate(q_inv, a[:, 4:7]), q_world_device=q, p_world=a[:, 11:14], v_world=a[:, 14:17],
                      source=str(path), meta={"format": "tlio", "t0_us": float(ts_us[0]), "repairs": repairs})
    return seq.validate()


def write_tlio(folder: str | Path, *, ts_us: np.ndarray, gyro_world: np.ndarray, acc_world: np.ndarray,
               q_wxyz: np.ndarray, pos: np.ndarray, vel: np.ndarray) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    arr = np.concatenate([ts_us[:, None], gyro_world, acc_world, q_wxyz[:, [1, 2, 3, 0]], pos, vel], axis=1)
    tmp = folder / (DATA + ".tmp.npy")
    np.save(tmp, arr)
    tmp.replace(folder / DATA)
    return folder
