"""The foot-mounted walk in ../shared/data/foot_walk_38s (gaitmap example data), into an ImuSequence.

Layout: ``imu_sample.csv`` (2 header rows: sensor, axis; acc m/s^2, **gyro deg/s**, 204.8 Hz, a
left and a right foot sensor) and ``mocap_sample.csv`` (2 header rows: marker, axis; x/y/z in
**mm**, 100 Hz, synchronised with the IMU; markers TOE, FCC (heel), FM5 per foot; z up).

What is honest and what is estimated (there is no IMU-to-marker calibration):
- position: the midpoint of the foot's heel and toe markers, not the IMU's own point (the
  lever arm is unknown, a few cm);
- orientation: the foot frame from its markers (x heel -> toe, z up, y = z x x), then a constant
  IMU -> foot rotation estimated by least squares (Kabsch) between the gyro and the markers'
  angular velocity over the whole walk; the fit's residual is in ``meta["gyro_fit_rms_rad_s"]``.
The IMU is foot-mounted: this is a gait recording, not the pocket/hand phone data CKANIO is
trained on; it tests the reading, frames and metrics on real signals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.sequence import ImuSequence
from ckanio.data.synthetic.sensor import ideal_gyro
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import matrix_to_quat, quat_mul, quat_normalize, quat_slerp

IMU, MOCAP = "imu_sample.csv", "mocap_sample.csv"
IMU_RATE_HZ, MOCAP_RATE_HZ = 204.8, 100.0


def is_foot_sequence(folder: Path) -> bool:
    return (folder / IMU).is_file() and (folder / MOCAP).is_file()


def _two_header_csv(path: Path) -> tuple[list[str], np.ndarray]:
    if not path.is_file():
        raise DataError(path, "file does not exist")
    try:
        lines = path.read_text().splitlines()
        first, second = lines[0].split(","), lines[1].split(",")
        data = np.array([line.split(",") for line in lines[2:] if line.strip()], dtype=np.float64)
    except (OSError, UnicodeDecodeError, IndexError, ValueError) as e:
        raise DataError(path, f"not a two-header-row numeric csv ({e.__class__.__name__}: {str(e)[:80]})") from None
    names = [f"{a}:{b}" for a, b in zip(first, second)]
    if data.ndim != 2 or data.shape[1] != len(names) or len(data) < 2:
        raise DataError(path, "rows do not match the header or hold fewer than 2 samples")
    return names, data


def _col(names: list[str], data: np.ndarray, key: str, path: Path) -> np.ndarray:
    if key not in names:
        raise DataError(path, f"missing column '{key}'")
    return data[:, names.index(key)]


def read_foot_walk(folder: str | Path, side: str = "left") -> ImuSequence:
    folder = Path(folder)
    imu_names, imu = _two_header_csv(folder / IMU)
    mc_names, mc = _two_header_csv(folder / MOCAP)
    sensor, prefix = f"{side}_sensor", side[0].upper()
    acc = np.stack([_col(imu_names, imu, f"{sensor}:acc_{a}", folder / IMU) for a in "xyz"], 1)
    gyro = np.deg2rad(np.stack([_col(imu_names, imu, f"{sensor}:gyr_{a}", folder / IMU) for a in "xyz"], 1))
    marker = {m: np.stack([_col(mc_names, mc, f"{prefix}_{m}:{a}", folder / MOCAP) for a in "xyz"], 1) / 1000.0
              for m in ("TOE", "FCC", "FM5")}
    t_imu = np.arange(len(imu)) / IMU_RATE_HZ
    t_mc = np.arange(len(mc)) / MOCAP_RATE_HZ
    keep = t_imu <= t_mc[-1]
    t = t_imu[keep]
    # foot frame from the markers, (M, 3, 3) columns x, y, z in the world
    x = marker["TOE"] - marker["FCC"]
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    side_vec = marker["FM5"] - marker["FCC"]
    z = np.cross(x, side_vec)
    z *= np.sign(np.mean(z[:, 2]))  # z up
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    y = np.cross(z, x)
    q_world_foot = quat_slerp(t, t_mc, matrix_to_quat(np.stack([x, y, z], axis=2)))
    omega_foot = ideal_gyro(q_world_foot, 1.0 / IMU_RATE_HZ)          # foot-frame angular velocity
    H = gyro[keep].T @ omega_foot                                       # Kabsch: omega_foot = R gyro
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R_foot_imu = Vt.T @ D @ U.T
    residual = float(np.sqrt(np.mean(np.sum((omega_foot - gyro[keep] @ R_foot_imu.T) ** 2, axis=1))))
    centre = 0.5 * (marker["TOE"] + marker["FCC"])
    p = np.stack([np.interp(t, t_mc, centre[:, k]) for k in range(3)], axis=1)
    seq = ImuSequence(name=f"{folder.name}_{side}", t=t, gyro=gyro[keep], acc=acc[keep],
                      q_world_device=quat_normalize(quat_mul(q_world_foot, matrix_to_quat(R_foot_imu))), p_world=p,
                      source=str(folder / IMU),
                      meta={"format": "foot", "side": side, "gyro_fit_rms_rad_s": residual,
                            "caveat": "no IMU-to-marker calibration: orientation fitted, position = marker midpoint"})
    return seq.validate()
