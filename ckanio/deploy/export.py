"""Trajectories of a run for other odometry tools (evo, rpg_trajectory_evaluation, ...).

    RUN/predictions.h5 -> OUT/<sequence>_gt.tum, OUT/<sequence>_pred.tum, OUT/<sequence>.csv

TUM format: one pose per line, ``timestamp tx ty tz qx qy qz qw`` (s, m, Hamilton quaternion
x y z w), space separated. Our trajectories are positions only (2-D x-y in the world frame when
the run's target is 2-D, z = 0 then), so the orientation written is the identity; evaluate them
with translation-only metrics (``evo_ape tum gt.tum pred.tum`` without -r full / alignment gives
the RMSE of ||e||, our ``ate_euclid_m``). The CSV holds t, gt_x, gt_y, gt_z, pred_x, pred_y, pred_z.
Both share the prediction's timestamps (the integrated window centres), so no association is
needed. Files are written atomically; nothing is written when the run cannot be read.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ckanio.storage.atomic import atomic_write_bytes
from ckanio.storage.run_folder import read_predictions

FORMATS = ("tum", "csv")


def _xyz(p: np.ndarray) -> np.ndarray:
    return np.concatenate([p, np.zeros((p.shape[0], 3 - p.shape[1]))], axis=1) if p.shape[1] < 3 else p[:, :3]


def tum_text(t: np.ndarray, p: np.ndarray) -> str:
    """TUM lines for times t (N,) s and positions p (N, 2|3) m, identity orientation."""
    xyz = _xyz(np.asarray(p, dtype=np.float64))
    rows = np.column_stack([t, xyz, np.zeros((len(t), 3)), np.ones(len(t))])
    buf = io.StringIO()
    buf.write("# timestamp tx ty tz qx qy qz qw (ckanio export; orientation not estimated: identity)\n")
    np.savetxt(buf, rows, fmt=["%.6f"] + ["%.9f"] * 7)
    return buf.getvalue()


def export_run(run: Path, out: Path, formats=FORMATS) -> list[Path]:
    """Write every test sequence's ground truth and prediction; returns the files written."""
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise ValueError(f"unknown export format(s) {unknown}; choose from {FORMATS}")
    from ckanio.storage.ownership import check_output_dir, claim_dir

    check_output_dir(Path(out), "export")  # absent, empty or an export folder of ours
    preds = read_predictions(Path(run))  # validated before anything is written
    out = claim_dir(Path(out), "export")
    written = []
    for name, s in preds.items():
        if "tum" in formats:
            for which in ("gt", "pred"):
                path = out / f"{name}_{which}.tum"
                atomic_write_bytes(path, tum_text(s["t"], s[f"p_{which}"]).encode())
                written.append(path)
        if "csv" in formats:
            buf = io.StringIO()
            cols = np.column_stack([s["t"], _xyz(s["p_gt"]), _xyz(s["p_pred"])])
            np.savetxt(buf, cols, fmt="%.9f", delimiter=",", header="t,gt_x,gt_y,gt_z,pred_x,pred_y,pred_z", comments="")
            path = out / f"{name}.csv"
            atomic_write_bytes(path, buf.getvalue().encode())
            written.append(path)
    return written
