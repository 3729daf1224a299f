"""OxIOD (Chen et al., "OxIOD: The Dataset for Deep Inertial Odometry", 2018): smartphone walks with Vicon.

Layout: ``<placement>/<dataK or userK>/syn/imuN.csv`` with ``viN.csv`` beside it (folder names may hold
spaces: ``multi users``). One sequence is one imuN/viN pair, named after its path
(``handheld_data1_imu2``, ``multi-users_user2_imu4``). Neither file has a header:

    imuN.csv  Time, attitude roll, pitch, yaw (rad), rotation_rate x, y, z (rad/s), gravity x, y, z (g),
              user_acc x, y, z (g), magnetic_field x, y, z (uT)                            16 columns, CoreMotion
    viN.csv   Time, Header (a counter), translation x, y, z (m), rotation x, y, z, w (Vicon)   9 columns

Rows are at 100 Hz and row-aligned between the two files. The Time column is printed with 5 significant
digits, so it is constant over a walk: the clock is rebuilt from the row index at 100 Hz
(``meta["clock"]`` says so) and the sequence stays at its native 100 Hz (windows are in samples: use
``--window 100`` for 1 s, as for RNIN).

Frames and units. Specific force = -(gravity + user_acc) * g (CoreMotion reports acceleration with the
opposite sign: at rest, gravity + user_acc reads -1 g along the axis that points up); gyro = rotation_rate.
CoreMotion's attitude is R_cm = Rz(yaw) Rx(pitch) Ry(roll), device to CoreMotion's world (z up, yaw
arbitrary; checked by ``gravity_residual``: R_cm applied to CoreMotion's gravity reads (0, 0, -1 g)).
Ground truth is the Vicon translation, in the Vicon frame. The Vicon quaternion is the marker rig's:
R_vicon = W R_cm B, with B the constant rig-to-phone rotation and W the constant offset of CoreMotion's
world from Vicon's (``hand_eye``: B from the 1-s relative rotations of both, W from their chordal mean).

Three orientations, so that inputs and targets share the Vicon frame, each its own kind:
- ``oxiod`` (the default, what a deployed phone has): CoreMotion's attitude aligned to Vicon once, with
  W estimated on the first ``ALIGN_S`` seconds: W_start R_cm. It keeps CoreMotion's yaw drift against
  Vicon (up to 0.6 deg/s on these walks), as a phone in the field would.
- ``oxiod-mag``: as ``oxiod``, with CoreMotion's yaw drift read from the phone's magnetometer and taken out
  (ckanio/data/compass.py: a steady drift rate, W_start Rz(-d_k) R_cm,k; causal), what a phone with a
  magnetometer can have.
- ``oxiod-rig``: the phone's orientation from the Vicon rig, R_vicon B^T (drift-free; an upper bound).
``meta["orientation"]`` names the one a sequence carries, with W's yaw and B's angle.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data import compass
from ckanio.data.sequence import ImuSequence
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import (
    GRAVITY_M_S2,
    first_unusable_quaternion,
    matrix_to_quat,
    quat_normalize,
    quat_to_matrix,
    quat_to_rotvec,
    rot_x,
    rot_y,
    rot_z,
)

RATE_HZ = 100.0
IMU_COLUMNS, VI_COLUMNS = 16, 9
ALIGN_S = 20.0
"""Seconds at the start of a walk on which CoreMotion's world is aligned to Vicon's (``oxiod``)."""
HAND_EYE_STEP_S = 1.0
UNIT_TOLERANCE = 0.01
"""|norm - 1| a Vicon quaternion may have (its 5 printed digits give about 1e-4)."""
ORIENTATIONS = {"oxiod": "coremotion", "oxiod-mag": "coremotion + magnetometer", "oxiod-rig": "rig"}


PLACEMENT_FOLDERS = {"handheld": "handheld", "pocket": "pocket", "handbag": "bag", "trolley": "trolley"}
"""OxIOD's top folders that name a placement; the others (running, slow walking, multi users, multi devices)
were recorded handheld (Chen et al. 2018, Table 1)."""


def placement_of(imu_path: Path, root: Path | None) -> str:
    """The placement a walk was recorded in, from its top folder under the dataset root."""
    try:
        top = imu_path.relative_to(Path(root)).parts[0] if root is not None else imu_path.parents[2].name
    except (ValueError, IndexError):
        return ""
    return PLACEMENT_FOLDERS.get(top, "handheld")


def find_oxiod(root: Path) -> list[Path]:
    """The imuN.csv files of every sequence under ``root`` (any depth, in a ``syn`` folder), sorted."""
    return sorted(p for p in Path(root).rglob("imu*.csv") if p.parent.name == "syn" and p.stem[3:].isdigit())


def is_oxiod_root(root: Path) -> bool:
    return bool(find_oxiod(root))


def oxiod_name(imu: Path, root: Path) -> str:
    """``handheld_data1_imu2`` for ``root/handheld/data1/syn/imu2.csv`` (spaces become '-')."""
    rel = Path(imu).relative_to(root).parent.parent  # handheld/data1
    return "_".join([*(part.replace(" ", "-") for part in rel.parts), Path(imu).stem])


def _read_table(path: Path, columns: int) -> np.ndarray:
    if not path.is_file():
        raise DataError(path, "file does not exist")
    try:
        rows = [line.split(",") for line in path.read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(path, f"cannot read text ({e.__class__.__name__})") from None
    if not rows:
        raise DataError(path, "empty file (no data rows)")
    bad = next((i for i, r in enumerate(rows) if len(r) != columns), None)
    if bad is not None:
        raise DataError(path, f"row {bad + 1} has {len(rows[bad])} fields, expected {columns} (the OxIOD layout)")
    try:
        data = np.array(rows, dtype=np.float64)
    except ValueError as e:
        raise DataError(path, f"non-numeric value ({e})") from None
    if not np.isfinite(data).all():
        row = int(np.argwhere(~np.isfinite(data))[0, 0])
        raise DataError(path, f"row {row + 1} has NaN/Inf values")
    return data


def coremotion_matrix(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N,) x3 rad -> (N, 3, 3) device-to-world rotations R = Rz(yaw) Rx(pitch) Ry(roll)."""
    return rot_z(yaw) @ rot_x(pitch) @ rot_y(roll)


def gravity_residual(R_cm: np.ndarray, gravity_g: np.ndarray) -> float:
    """RMS (m/s^2) of R_cm g_device - (0, 0, -1 g): 0 when the Euler order is right."""
    g_world = np.einsum("nij,nj->ni", R_cm, gravity_g) * GRAVITY_M_S2
    return float(np.sqrt(np.mean(np.sum((g_world - [0.0, 0.0, -GRAVITY_M_S2]) ** 2, axis=1))))


def _project(M: np.ndarray) -> np.ndarray:
    """The rotation nearest to a 3x3 matrix (SVD, det +1)."""
    U, _, Vt = np.linalg.svd(M)
    return U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt


def hand_eye(R_vicon: np.ndarray, R_cm: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """(B, W) of R_vicon = W R_cm B, both (N, 3, 3): B from the relative rotations over ``step`` rows
    (A_k = R_v,k^T R_v,k+s = B^T C_k B, so their rotation vectors obey a_k = B^T c_k: orthogonal Procrustes),
    then W as the chordal mean of R_vicon B^T R_cm^T."""
    A = np.swapaxes(R_vicon[:-step], 1, 2) @ R_vicon[step:]
    C = np.swapaxes(R_cm[:-step], 1, 2) @ R_cm[step:]
    a, c = quat_to_rotvec(matrix_to_quat(A)), quat_to_rotvec(matrix_to_quat(C))
    Bt = _project(a.T @ c)  # argmin sum |a_k - Bt c_k|^2
    B = Bt.T
    W = _project(np.sum(R_vicon @ Bt @ np.swapaxes(R_cm, 1, 2), axis=0))
    return B, W


def _angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def read_oxiod(imu_path: str | Path, root: str | Path | None = None, kind: str = "oxiod") -> ImuSequence:
    """One OxIOD walk (``imuN.csv`` and the ``viN.csv`` beside it) as an ImuSequence at 100 Hz in the Vicon frame,
    with the orientation ``kind`` names (module doc)."""
    imu_path = Path(imu_path)
    if kind not in ORIENTATIONS:
        raise ValueError(f"unknown OxIOD kind {kind!r} ({', '.join(ORIENTATIONS)})")
    vi_path = imu_path.with_name("vi" + imu_path.stem[3:] + ".csv")
    if not vi_path.is_file():
        raise DataError(vi_path, f"missing: OxIOD keeps the Vicon ground truth of {imu_path.name} beside it")
    imu, vi = _read_table(imu_path, IMU_COLUMNS), _read_table(vi_path, VI_COLUMNS)
    if len(imu) != len(vi):
        raise DataError(vi_path, f"has {len(vi)} rows, {imu_path.name} {len(imu)}: OxIOD's syn files are row-aligned")
    if len(imu) < 2 * HAND_EYE_STEP_S * RATE_HZ:
        raise DataError(imu_path, f"{len(imu)} rows: too short to align the Vicon rig to the phone")
    q_vicon = vi[:, [8, 5, 6, 7]]  # (x, y, z, w) -> wxyz
    bad = first_unusable_quaternion(q_vicon)
    norms = np.linalg.norm(q_vicon, axis=1)
    off = np.flatnonzero(np.abs(norms - 1.0) > UNIT_TOLERANCE)
    if bad or len(off):  # the files print 5 significant digits: a norm off by more than 1 % is not rounding
        row = bad[0] if bad else int(off[0])
        raise DataError(vi_path, f"row {row + 1}: the Vicon rotation is not a unit quaternion (norm {norms[row]:.3g})")
    R_vicon = quat_to_matrix(quat_normalize(q_vicon))
    R_cm = coremotion_matrix(imu[:, 1], imu[:, 2], imu[:, 3])
    residual = gravity_residual(R_cm, imu[:, 7:10])
    if residual > 0.5:
        raise DataError(imu_path, f"CoreMotion's attitude does not turn its gravity into world -z (residual "
                                  f"{residual:.2f} m/s^2): not the OxIOD column order")
    step = int(HAND_EYE_STEP_S * RATE_HZ)
    B, W = hand_eye(R_vicon, R_cm, step)
    if kind == "oxiod-rig":
        R = R_vicon @ B.T
        orientation = "rig: the Vicon rig's rotation times the rig-to-phone rotation B (hand-eye)"
    else:
        n_align = min(len(imu), int(ALIGN_S * RATE_HZ))
        W_start = hand_eye(R_vicon[:n_align], R_cm[:n_align], step)[1]
        R = W_start @ R_cm
        orientation = f"coremotion: CoreMotion's attitude aligned to Vicon once, on the first {ALIGN_S:g} s"
    extra = {}
    if kind == "oxiod-mag":
        drift, rate = compass.drift_rate(R_cm, imu[:, 13:16], RATE_HZ, ALIGN_S)
        R = W_start @ compass.corrected(R_cm, drift)
        orientation += ", its yaw drift read from the magnetometer as a steady rate and taken out"
        extra["compass_drift_deg_s"] = float(np.degrees(rate[-1]))  # the rate read by the walk's end
    t = np.arange(len(imu)) / RATE_HZ
    seq = ImuSequence(
        name=oxiod_name(imu_path, root) if root is not None else imu_path.stem, t=t,
        gyro=imu[:, 4:7].copy(), acc=-(imu[:, 7:10] + imu[:, 10:13]) * GRAVITY_M_S2,
        q_world_device=quat_normalize(matrix_to_quat(R)), p_world=vi[:, 2:5].copy(), source=str(imu_path),
        meta={"format": kind, "orientation": orientation, "rate_hz": RATE_HZ,
              "placement": placement_of(imu_path, root),
              "clock": "rebuilt from the row index at 100 Hz (the files' Time column is too coarse to use)",
              "gravity_residual_m_s2": residual,
              "rig_to_phone_deg": _angle_deg(B), "world_offset_yaw_deg": float(np.degrees(np.arctan2(W[1, 0], W[0, 0]))),
              "world_offset_tilt_deg": float(np.degrees(np.arccos(np.clip(W[2, 2], -1, 1)))), **extra})
    return seq.validate()


__all__ = ["ALIGN_S", "ORIENTATIONS", "RATE_HZ", "coremotion_matrix", "find_oxiod", "gravity_residual", "hand_eye",
           "is_oxiod_root", "oxiod_name", "read_oxiod"]
