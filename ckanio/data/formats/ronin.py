"""RoNIN layout (Herath et al., ICRA 2020): one folder per sequence, ``info.json`` + ``data.hdf5``.

HDF5 keys read: ``synced/time`` (s), ``synced/gyro_uncalib`` (rad/s), ``synced/acce`` (m/s^2,
gravity included), ``synced/game_rv`` (wxyz), ``pose/tango_pos`` (N, 3), ``pose/tango_ori`` (wxyz).
info.json keys read: ``imu_init_gyro_bias``, ``imu_acce_bias``, ``imu_acce_scale``,
``start_calibration`` (quaternion IMU -> Tango, wxyz), ``start_frame``.

As in RoNIN's loader (``GlobSpeedSequence``):
    gyro = gyro_uncalib - imu_init_gyro_bias
    acce = imu_acce_scale * (acce - imu_acce_bias)
    q_world_device(t) = (tango_ori[0] * start_calibration * game_rv[0]^-1) * game_rv(t)
i.e. the game rotation vector, aligned to the Tango frame at the first frame. Samples before
``start_frame`` are dropped. The world frame is Tango's: z up, arbitrary yaw.

The writer produces the same layout (used by the synthetic generator); it also writes the
keys this reader ignores (gyro, linacce, grav, magnet, rv, ekf_ori) so files look like RoNIN's.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ckanio.data.sequence import ImuSequence
from ckanio.data.timestamps import check_rate, keep_increasing
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import (
    first_unusable_quaternion,
    quat_conj,
    quat_mul,
    quat_normalize,
)

INFO = "info.json"
DATA = "data.hdf5"
REQUIRED_KEYS = ("synced/time", "synced/gyro_uncalib", "synced/acce", "synced/game_rv",
                 "pose/tango_pos", "pose/tango_ori")


def is_ronin_sequence(folder: Path) -> bool:
    return (folder / INFO).is_file() and (folder / DATA).is_file()


def _read_info(path: Path) -> dict:
    try:
        info = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DataError(path, f"cannot read JSON ({e.__class__.__name__}: {e})") from None
    if not isinstance(info, dict):
        raise DataError(path, "expected a JSON object")
    return info


def _vec(info: dict, key: str, n: int, default: list[float], path: Path) -> np.ndarray:
    value = np.asarray(info.get(key, default), dtype=np.float64).reshape(-1)
    if value.shape != (n,) or not np.isfinite(value).all():
        raise DataError(path, f"'{key}' must be {n} finite numbers, got {info.get(key)!r}")
    return value


def read_ronin(folder: str | Path) -> ImuSequence:
    """Read one RoNIN sequence folder into an ImuSequence. Raises DataError naming the file."""
    import h5py

    folder = Path(folder)
    if not folder.is_dir():
        raise DataError(folder, "sequence folder does not exist")
    info_path, data_path = folder / INFO, folder / DATA
    if not info_path.is_file():
        raise DataError(info_path, "missing (a RoNIN sequence needs info.json and data.hdf5)")
    if not data_path.is_file():
        raise DataError(data_path, "missing (a RoNIN sequence needs info.json and data.hdf5)")
    info = _read_info(info_path)
    gyro_bias = _vec(info, "imu_init_gyro_bias", 3, [0.0, 0.0, 0.0], info_path)
    acc_bias = _vec(info, "imu_acce_bias", 3, [0.0, 0.0, 0.0], info_path)
    acc_scale = _vec(info, "imu_acce_scale", 3, [1.0, 1.0, 1.0], info_path)
    q_calib = _vec(info, "start_calibration", 4, [1.0, 0.0, 0.0, 0.0], info_path)
    start = int(info.get("start_frame", 0) or 0)

    arrays: dict[str, np.ndarray] = {}
    try:
        with h5py.File(data_path, "r") as f:
            for key in REQUIRED_KEYS:
                if key not in f:
                    raise DataError(data_path, f"missing key '{key}'")
                arrays[key] = np.asarray(f[key][()], dtype=np.float64)
    except DataError:
        raise
    except (OSError, ValueError, TypeError, KeyError, RuntimeError) as e:  # h5py raises all of these
        raise DataError(data_path, f"cannot read HDF5 ({e.__class__.__name__}: {e})") from None

    n = arrays["synced/time"].shape[0]
    for key, k in [("synced/gyro_uncalib", 3), ("synced/acce", 3), ("synced/game_rv", 4),
                   ("pose/tango_pos", 3), ("pose/tango_ori", 4)]:
        if arrays[key].shape != (n, k):
            raise DataError(data_path, f"'{key}' has shape {arrays[key].shape}, expected ({n}, {k})")
    if not 0 <= start < n:
        raise DataError(info_path, f"start_frame {start} is outside the {n} samples")
    for key in ("synced/game_rv", "pose/tango_ori"):
        bad = first_unusable_quaternion(arrays[key])
        if bad:
            raise DataError(data_path, f"'{key}' row {bad[0]} is not a usable quaternion (norm {bad[1]:.3g})")
    mask, repairs = keep_increasing(arrays["synced/time"], data_path, row_offset=0)
    mask[:start] = False
    arrays = {k: v[mask] for k, v in arrays.items()}
    synth = info.get("synthetic") if isinstance(info.get("synthetic"), dict) else {}
    layout_hz = float(synth.get("rate_hz", 200.0))  # RoNIN is 200 Hz; the generator can also write 100 Hz
    check_rate(arrays["synced/time"] - arrays["synced/time"][0], layout_hz, data_path)
    sl = slice(None)
    game_rv = quat_normalize(arrays["synced/game_rv"][sl])
    tango_ori = quat_normalize(arrays["pose/tango_ori"][sl])
    init = quat_mul(quat_mul(tango_ori[0], quat_normalize(q_calib)), quat_conj(game_rv[0]))
    seq = ImuSequence(
        name=folder.name,
        t=arrays["synced/time"][sl],
        gyro=arrays["synced/gyro_uncalib"][sl] - gyro_bias,
        acc=acc_scale * (arrays["synced/acce"][sl] - acc_bias),
        q_world_device=quat_normalize(quat_mul(init, game_rv)),
        p_world=arrays["pose/tango_pos"][sl],
        source=str(data_path),
        meta={"format": "ronin", "device": str(info.get("device", "")), "repairs": repairs,
              **_synthetic_labels(info)},
    )
    return seq.validate()


def write_ronin(folder: str | Path, *, t: np.ndarray, gyro_uncalib: np.ndarray, acce: np.ndarray,
                game_rv: np.ndarray, tango_pos: np.ndarray, tango_ori: np.ndarray, info: dict,
                extra: dict[str, np.ndarray] | None = None) -> Path:
    """Write one sequence folder in the RoNIN layout. ``extra`` maps more HDF5 keys to arrays."""
    import h5py

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / (DATA + ".tmp")
    with h5py.File(tmp, "w") as f:
        f["synced/time"] = t
        f["synced/gyro_uncalib"] = gyro_uncalib
        f["synced/acce"] = acce
        f["synced/game_rv"] = game_rv
        f["pose/tango_pos"] = tango_pos
        f["pose/tango_ori"] = tango_ori
        for key, value in (extra or {}).items():
            f[key] = value
    tmp.replace(folder / DATA)
    tmp_info = folder / (INFO + ".tmp")
    tmp_info.write_text(json.dumps(info, indent=2))
    tmp_info.replace(folder / INFO)
    return folder


def _synthetic_labels(info: dict) -> dict:
    """The generator's placement schedule and generator version (synthetic walks only), for the gait report."""
    synth = info.get("synthetic") if isinstance(info.get("synthetic"), dict) else None
    if not synth:
        return {}
    return {"placements": synth.get("placements") or [], "generator_version": synth.get("generator_version")}
