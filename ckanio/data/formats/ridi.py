"""RIDI (Yan et al., ECCV 2018) and IMUNet (Zeinali et al., 2023): ``<seq>/processed/data.csv``.

Columns read: ``time`` (ns), ``gyro_x/y/z`` (rad/s, calibrated), ``acce_x/y/z`` (m/s^2, gravity
included), ``pos_x/y/z`` (Tango, m), ``ori_w/x/y/z`` (Tango), ``rv_w/x/y/z`` (game rotation vector).
Other columns (linacce, grav, magnet, an unnamed pandas index) are ignored.

As in RIDI's loader, the IMU is expressed in the Tango frame through the rotation vector aligned
at the first frame: q_world_device(t) = (ori[0] * rv[0]^-1) * rv(t). The world frame is Tango's
(z up, arbitrary yaw). RIDI's tools accept 195-205 Hz; IMUNet resampled its own recordings to
200 Hz in the same layout, so both kinds share this reader (``kind`` only labels the source).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ckanio.data.formats.csvio import read_numeric_csv
from ckanio.data.sequence import ImuSequence
from ckanio.data.timestamps import keep_increasing
from ckanio.utils.errors import DataError
from ckanio.utils.geometry import (
    first_unusable_quaternion,
    quat_conj,
    quat_mul,
    quat_normalize,
)

DATA = Path("processed/data.csv")
COLS = (["time"] + [f"gyro_{a}" for a in "xyz"] + [f"acce_{a}" for a in "xyz"] + [f"pos_{a}" for a in "xyz"]
        + [f"ori_{a}" for a in "wxyz"] + [f"rv_{a}" for a in "wxyz"])
RATE_RANGE_HZ = (195.0, 205.0)


def is_ridi_sequence(folder: Path) -> bool:
    return (folder / DATA).is_file()


def _stack(cols: dict, prefix: str, axes: str) -> np.ndarray:
    return np.stack([cols[f"{prefix}_{a}"] for a in axes], axis=1)


def read_ridi(folder: str | Path, kind: str = "ridi") -> ImuSequence:
    folder = Path(folder)
    path = folder / DATA
    cols = read_numeric_csv(path, COLS, int_columns=("time",))
    mask, repairs = keep_increasing(cols["time"], path, row_offset=2)
    cols = {k: v[mask] for k, v in cols.items()}
    t_ns = cols["time"]
    t = (t_ns - t_ns[0]).astype(np.float64) * 1e-9
    if len(t) > 1:
        rate = 1.0 / np.median(np.diff(t))
        if not RATE_RANGE_HZ[0] <= rate <= RATE_RANGE_HZ[1]:
            raise DataError(path, f"sample rate {rate:.1f} Hz is outside the {RATE_RANGE_HZ[0]:g}-{RATE_RANGE_HZ[1]:g} Hz "
                                  f"this layout is resampled to")
    ori, rv = _stack(cols, "ori", "wxyz"), _stack(cols, "rv", "wxyz")
    for name, q in (("ori", ori), ("rv", rv)):
        bad = first_unusable_quaternion(q)
        if bad:
            raise DataError(path, f"'{name}_w/x/y/z' row {bad[0] + 1} is not a usable quaternion (norm {bad[1]:.3g})")
    ori, rv = quat_normalize(ori), quat_normalize(rv)
    q = quat_normalize(quat_mul(quat_mul(ori[0], quat_conj(rv[0])), rv))
    seq = ImuSequence(name=folder.name, t=t, gyro=_stack(cols, "gyro", "xyz"), acc=_stack(cols, "acce", "xyz"),
                      q_world_device=q, p_world=_stack(cols, "pos", "xyz"), source=str(path),
                      meta={"format": kind, "t0_ns": int(t_ns[0]), "repairs": repairs})
    return seq.validate()


def read_imunet(folder: str | Path) -> ImuSequence:
    return read_ridi(folder, kind="imunet")


def write_ridi(folder: str | Path, *, t_ns: np.ndarray, gyro: np.ndarray, acce: np.ndarray, pos: np.ndarray,
               ori: np.ndarray, rv: np.ndarray) -> Path:
    """Write ``<folder>/processed/data.csv`` (with the ignored columns filled with zeros)."""
    folder = Path(folder)
    (folder / "processed").mkdir(parents=True, exist_ok=True)
    n = len(t_ns)
    zeros = np.zeros((n, 3))
    blocks = [("gyro", gyro, "xyz"), ("acce", acce, "xyz"), ("linacce", zeros, "xyz"), ("grav", zeros, "xyz"),
              ("magnet", zeros, "xyz"), ("pos", pos, "xyz"), ("ori", ori, "wxyz"), ("rv", rv, "wxyz")]
    header = ",time," + ",".join(f"{p}_{a}" for p, _, axes in blocks for a in axes)
    values = np.concatenate([b for _, b, _ in blocks], axis=1)
    lines = [header] + [f"{i},{int(t_ns[i])}," + ",".join(repr(float(v)) for v in values[i]) for i in range(n)]
    tmp = folder / (str(DATA) + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(folder / DATA)
    return folder
