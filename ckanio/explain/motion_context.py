"""What the walker was doing in each window, from the ground truth (and, for synthetic walks, from
what the generator asked for).

Per window k (from predictions.h5's t_window and v_gt, any dataset):
    speed_m_s       |v_gt| horizontal (m/s)
    turn_rate_deg_s |d yaw / dt| of the ground-truth direction of motion, yaw = atan2(v_y, v_x),
                    unwrapped, central differences over the window times (deg/s); NaN where the
                    walker is slower than 0.2 m/s (no direction to turn)
    accel_m_s2      |d v_gt / dt| horizontal (m/s^2): starting, stopping, turning
    stationary      speed under ckanio.explain.drift.STATIONARY_M_S
For synthetic walks (info.json's "synthetic" block, written by the generator beside each walk):
    placement       handheld / pocket / bag / swing at the window's centre time
    segment         stop / straight / smooth curve / sharp turn (the generator's targets)
The turn rate is that of the direction of motion, not of the device's yaw: a swinging phone yaws
back and forth every step without the walker turning.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ckanio.data.gait import label_at
from ckanio.explain.drift import STATIONARY_M_S

MIN_TURN_SPEED_M_S = 0.2


def window_context(t_window: np.ndarray, v_gt: np.ndarray, info: dict | None = None) -> dict[str, np.ndarray]:
    t = np.asarray(t_window, np.float64)
    v = np.asarray(v_gt, np.float64)[:, :2]
    speed = np.linalg.norm(v, axis=1)
    out = {"speed_m_s": speed, "stationary": speed < STATIONARY_M_S}
    if len(t) >= 2:
        yaw = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
        turn = np.abs(np.degrees(np.gradient(yaw, t)))
        out["turn_rate_deg_s"] = np.where(speed >= MIN_TURN_SPEED_M_S, turn, np.nan)
        out["accel_m_s2"] = np.linalg.norm(np.gradient(v, t, axis=0), axis=1)
    else:
        out["turn_rate_deg_s"] = np.full(len(t), np.nan)
        out["accel_m_s2"] = np.zeros(len(t))
    synth = (info or {}).get("synthetic") or {}
    for key, name, field in (("placements", "placement", "placement"), ("segments", "segment", "type")):
        if synth.get(key):
            out[name] = label_at(t, synth[key], field)
    return out


def walk_info(data_spec: str, walk: str) -> dict | None:
    """The walk's info.json (RoNIN layout: DATA/<walk>/info.json), or None where there is none."""
    from ckanio.data.dataset import DataSpec

    path = Path(DataSpec.parse(data_spec).path) / walk / "info.json"
    try:
        return json.loads(path.read_text()) if path.is_file() else None
    except (OSError, ValueError):
        return None
