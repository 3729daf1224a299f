"""How a learned canonical frame (ckanio/models/canonical.py) relates to where the walker goes.

Per window k of a run in the canonical frame, predictions.h5 keeps ``frame_heading`` (rad: the angle of the frame's
first axis e1 in the world frame, from world x towards world y) and ``frame_det`` (+1 a rotation, -1 a mirror). The
true walking direction is the angle of the window's ground-truth velocity ``v_gt``. The frame is canonical only up
to a constant: the network may learn any equivariant frame, so e1 need not point along the walk. What says whether
it tracks the walk is the *spread* of the difference (frame heading - walking direction) about its circular mean:
0 when e1 keeps a fixed angle to the direction of motion; with no relation, the mean resultant length R is near 0
and the spread (the angular deviation sqrt(2 (1 - R)), in degrees) near its maximum of 81 degrees.

    walking_direction(v_gt, stationary_m_s)               -> (K,) rad, NaN while standing
    heading_offsets(v_gt, frame_heading, stationary_m_s)  -> (K,) rad, NaN while standing
    offset_summary(offsets)                               -> {mean_offset_deg, spread_deg, resultant, n}
"""

from __future__ import annotations

import math

import numpy as np

from ckanio.explain.drift import STATIONARY_M_S  # windows slower than this have no walking direction


def frame_heading(frames: np.ndarray) -> np.ndarray:
    """(K, 2, 2) frames (rows e1, e2 in world coordinates) -> (K,) heading of e1, rad."""
    return np.arctan2(frames[:, 0, 1], frames[:, 0, 0])


def walking_direction(v_gt: np.ndarray, stationary_m_s: float = STATIONARY_M_S) -> np.ndarray:
    """(K, D) ground-truth window velocities -> (K,) walking direction, rad; NaN where the walker stands."""
    v = np.asarray(v_gt)[:, :2]
    return np.where(np.linalg.norm(v, axis=1) >= stationary_m_s, np.arctan2(v[:, 1], v[:, 0]), np.nan)


def heading_offsets(v_gt: np.ndarray, heading: np.ndarray, stationary_m_s: float = STATIONARY_M_S) -> np.ndarray:
    """(K,) frame heading minus walking direction, wrapped to (-pi, pi]; NaN where the walker stands."""
    return np.angle(np.exp(1j * (np.asarray(heading) - walking_direction(v_gt, stationary_m_s))))


def offset_summary(offsets: np.ndarray) -> dict[str, float]:
    """Circular mean of the offsets (deg), their spread about it (angular deviation sqrt(2 (1 - R)), deg), the mean
    resultant length R (1: a fixed offset, 0: no relation) and the number of walking windows."""
    o = np.asarray(offsets, float)
    o = o[np.isfinite(o)]
    if not len(o):
        return {"mean_offset_deg": math.nan, "spread_deg": math.nan, "resultant": math.nan, "n": 0}
    z = np.exp(1j * o).mean()
    r = float(abs(z))
    return {"mean_offset_deg": math.degrees(float(np.angle(z))), "spread_deg": math.degrees(math.sqrt(2 * (1 - r))),
            "resultant": r, "n": int(len(o))}
