"""RNIN (Chen et al., ISMAR 2021): ``<seq>/SenseINS.csv``.

Columns read: ``time`` or ``times`` (s; values above 1e12 are taken as ns), ``gyro_x/y/z``
(rad/s), ``acce_x/y/z`` (m/s^2, gravity included), ground truth ``gt_q_w/x/y/z`` and
``gt_p_x/y/z``, falling back to ``vio_q_*`` / ``vio_p_*`` where the gt columns are absent, and the
VIO bias estimates ``vio_gyro_bias_*`` / ``vio_acce_bias_*`` (zero where absent).

As in RNIN's loader: biases are subtracted, then everything is resampled to 100 Hz (linear for
vectors, slerp for rotation) on a uniform grid from the first sample. RNIN also removes gravity
in the world frame (acc_z -= 9.805): here acc keeps gravity in the device frame, as every
ImuSequence does, and the RNIN protocol is ``--remove-gravity`` (ckanio uses g = 9.80665) with
``--window 100`` (1 s at 100 Hz).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.formats.csvio import clean_name, read_numeric_csv
from ckanio.data.sequence import ImuSequence
from ckanio.data.timestamps import keep_increasing
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import first_unusable_quaternion, quat_normalize, quat_slerp

DATA = "SenseINS.csv"
RATE_HZ = 100.0


def is_rnin_sequence(folder: Path) -> bool:
    return (folder / DATA).is_file()


def _header(path: Path) -> list[str]:
    try:
        with open(path) as f:
            return [clean_name(n) for n in f.readline().split(",")]
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(path, f"cannot read text ({e.__class__.__name__})") from None


def read_rnin(folder: str | Path) -> ImuSequence:
    folder = Path(folder)
    path = folder / DATA
    if not path.is_file():
        raise DataError(path, "file does not exist")
    names = _header(path)
    time_col = "times" if "times" in names else "time"
    src = "gt" if all(f"gt_q_{a}" in names for a in "wxyz") else "vio"
    vec = lambda p, axes: [f"{p}_{a}" for a in axes]  # noqa: E731
    required = [time_col] + vec("gyro", "xyz") + vec("acce", "xyz") + vec(f"{src}_q", "wxyz") + vec(f"{src}_p", "xyz")
    biases = [c for c in vec("vio_gyro_bias", "xyz") + vec("vio_acce_bias", "xyz") if c in names]
    cols = read_numeric_csv(path, required + biases)
    mask, repairs = keep_increasing(cols[time_col], path, row_offset=2)
    cols = {k: v[mask] for k, v in cols.items()}
    t = cols[time_col] * (1e-9 if np.nanmax(np.abs(cols[time_col])) > 1e12 else 1.0)
    if len(t) > 1 and not 20.0 <= 1.0 / np.median(np.diff(t)) <= 2000.0:
        raise DataError(path, f"sample rate {1.0 / np.median(np.diff(t)):.1f} Hz is implausible for a phone IMU "
                              f"(20-2000 Hz expected before resampling to {RATE_HZ:g} Hz)")
    stack = lambda names_: np.stack([cols[n] for n in names_], axis=1)  # noqa: E731
    zero = np.zeros((len(t), 3))
    gyro = stack(vec("gyro", "xyz")) - (stack(vec("vio_gyro_bias", "xyz")) if len(biases) == 6 else zero)
    acc = stack(vec("acce", "xyz")) - (stack(vec("vio_acce_bias", "xyz")) if len(biases) == 6 else zero)
    q = stack(vec(f"{src}_q", "wxyz"))
    bad = first_unusable_quaternion(q)
    if bad:
        raise DataError(path, f"'{src}_q' row {bad[0] + 1} is not a usable quaternion (norm {bad[1]:.3g})")
    for name, arr in (("gyro/acce", np.concatenate([gyro, acc], 1)), (f"{src}_p", stack(vec(f"{src}_p", "xyz")))):
        if not np.isfinite(arr).all():
            raise DataError(path, f"{name} has NaN/Inf values")
    t0 = t[0]
    grid = np.arange(0.0, t[-1] - t0 + 1e-9, 1.0 / RATE_HZ)
    interp = lambda a: np.stack([np.interp(grid, t - t0, a[:, k]) for k in range(a.shape[1])], axis=1)  # noqa: E731
    seq = ImuSequence(name=folder.name, t=grid, gyro=interp(gyro), acc=interp(acc),
                      q_world_device=quat_normalize(quat_slerp(grid, t - t0, quat_normalize(q))),
                      p_world=interp(stack(vec(f"{src}_p", "xyz"))), source=str(path),
                      meta={"format": "rnin", "ground_truth": src, "t0_s": float(t0), "repairs": repairs})
    return seq.validate()


def write_rnin(folder: str | Path, *, t: np.ndarray, gyro: np.ndarray, acce: np.ndarray, q: np.ndarray,
               p: np.ndarray, gyro_bias: np.ndarray, acce_bias: np.ndarray) -> Path:
    """SenseINS.csv with gt and vio columns (vio pose = gt pose here)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    blocks = [("gyro", gyro, "xyz"), ("acce", acce, "xyz"), ("gt_q", q, "wxyz"), ("gt_p", p, "xyz"),
              ("vio_q", q, "wxyz"), ("vio_p", p, "xyz"), ("vio_gyro_bias", gyro_bias, "xyz"),
              ("vio_acce_bias", acce_bias, "xyz")]
    header = "times," + ",".join(f"{n}_{a}" for n, _, axes in blocks for a in axes)
    values = np.concatenate([t[:, None]] + [b for _, b, _ in blocks], axis=1)
    tmp = folder / (DATA + ".tmp")
    tmp.write_text(header + "\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in values) + "\n")
    tmp.replace(folder / DATA)
    return folder
