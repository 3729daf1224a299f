"""What the yaw-aligned ATE rewards on a walk: the trajectory's scale against its heading.

A path integrated from window velocities is linear in them, so the path of the velocities times ``s`` is the path
scaled by ``s`` about its start point, exactly:

    p_s(t) = p(0) + s (p(t) - p(0))          (positions (M, 2), m; s = 0: standing still at the start)

``ate_against_scale`` gives the yaw-aligned ATE (ckanio.eval.metrics: RoNIN element-wise, after the best rotation about
the start point) of p_s for each ``s``. Where the heading is wrong, a path scaled below 1 can score lower than the
right distance: the ATE then rewards walking short, and a lower ATE does not say the speeds are better.
``along_true_direction`` takes the heading's part out: each window's estimated speed |v| along the true walking
direction v_gt / |v_gt| (both (K, 2), m/s, in the world's horizontal axes), integrated as the evaluation integrates
(ckanio.eval.integrate), so the ATE of that path reads the speeds alone. ckanio/explain/drift.py's "scale only"
counterfactual is the same path on the moving windows; it leaves the standing windows' false motion out (this walks
it along the last direction) and scores the error unrotated by its Euclidean RMS (this: the yaw-aligned ATE the
tables print). ``distance_error`` reads the speeds without the walk's shape: the RMS over the windows of the distance
walked so far, estimated against true (m); on a walk of loops the ATE folds an error of a whole lap back to nothing,
this does not.
"""

from __future__ import annotations

import numpy as np

from ckanio.eval.integrate import integrate_velocity, window_centres
from ckanio.eval.metrics import ate_elementwise, yaw_align
from ckanio.utils.arrays import cumulative_trapezoid

SCALES = tuple(round(0.1 * k, 1) for k in range(21))
"""The scales read: 0, 0.1, ..., 2 (PDR walks 0.6 of OxIOD user 1's distance: its right distance is at 1.6)."""
MIN_TRUE_SPEED_M_S = 0.05
"""A window whose true horizontal speed is below this (standing) has no walking direction: its speed is walked along
the last direction that had one (the first such direction before it)."""


def scaled(p: np.ndarray, s: float) -> np.ndarray:
    """``p`` (M, D) scaled by ``s`` about its first point."""
    p = np.asarray(p, dtype=np.float64)
    return p[:1] + s * (p - p[:1])


def ate_against_scale(p_est: np.ndarray, p_gt: np.ndarray, scales) -> np.ndarray:
    """(S,) yaw-aligned ATE (m) of ``p_est`` scaled by each of ``scales`` about its start, against ``p_gt`` (M, 2)."""
    gt = np.asarray(p_gt, dtype=np.float64)
    return np.array([ate_elementwise(yaw_align(scaled(p_est, s), gt), gt) for s in scales])


def true_directions(v_gt: np.ndarray) -> np.ndarray:
    """(K, 2) unit walking directions of the true window velocities; a window slower than MIN_TRUE_SPEED_M_S takes
    the last direction before it that had one (the first one found, before the walk's first step)."""
    v = np.asarray(v_gt, dtype=np.float64)[:, :2]
    speed = np.linalg.norm(v, axis=1)
    moving = speed >= MIN_TRUE_SPEED_M_S
    if not moving.any():
        raise ValueError("no window of this walk moves: it has no walking direction")
    idx = np.where(moving, np.arange(len(v)), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = np.argmax(moving)
    return v[idx] / speed[idx, None]


def along_true_direction(v_est: np.ndarray, v_gt: np.ndarray, t: np.ndarray, starts: np.ndarray, window: int,
                         p_start: np.ndarray) -> np.ndarray:
    """The path of the estimated speeds |v_est| along the true walking directions: (M, 2) positions for the frames the
    evaluation integrates (``t`` (N,) s of every frame, ``starts`` (K,) window start frames, ``p_start`` (2,) the
    position at the first window's centre)."""
    speeds = np.linalg.norm(np.asarray(v_est, dtype=np.float64)[:, :2], axis=1)
    _, p = integrate_velocity(np.asarray(t, dtype=np.float64), np.asarray(starts), window,
                              speeds[:, None] * true_directions(v_gt), np.asarray(p_start, dtype=np.float64)[:2])
    return p


def direction_bias(v_est: np.ndarray, v_gt: np.ndarray, min_speed_m_s: float = 0.3) -> np.ndarray:
    """(2,) c (m/s): the part of the speed error that follows the true walking direction u in the world's axes, the
    least-squares fit |v_est| - |v_gt| = c0 + c . u over the windows faster than ``min_speed_m_s`` (both (K, 2)).

    A model whose speed depends on where in the world it walks has |c| > 0; walking laps, the error c . u points the
    same way each lap and adds up (the integral of (c . u) u over the walk): a bias |c| of 1-3 % of the speed is most
    of the ATE the demo's method's speeds cause on the OxIOD walks (docs/read-at-every-heading.md)."""
    v, g = (np.asarray(a, dtype=np.float64)[:, :2] for a in (v_est, v_gt))
    speed = np.linalg.norm(g, axis=1)
    moving = speed >= min_speed_m_s
    if moving.sum() < 3:
        raise ValueError("fewer than 3 moving windows: no walking direction to fit")
    u = g[moving] / speed[moving, None]
    x = np.column_stack([np.ones(moving.sum()), u])
    coef, *_ = np.linalg.lstsq(x, np.linalg.norm(v[moving], axis=1) - speed[moving], rcond=None)
    return coef[1:]


def distance_error(v_est: np.ndarray, v_gt: np.ndarray, t: np.ndarray, starts: np.ndarray, window: int) -> float:
    """RMS (m) over the windows of D_est - D_gt, D the distance walked since the first window's centre: the trapezoid
    integral of the window speeds |v| (K, 2) over the window centres' times."""
    tau = np.asarray(t, dtype=np.float64)[window_centres(np.asarray(starts), window)]
    d = [cumulative_trapezoid(np.linalg.norm(np.asarray(v, dtype=np.float64)[:, :2], axis=1)[:, None], tau)[:, 0]
         for v in (v_est, v_gt)]
    return float(np.sqrt(np.mean((d[0] - d[1]) ** 2)))


def walk_curves(pred: dict, window: int, scales=SCALES, truth: bool = True) -> dict:
    """One walk's predictions (predictions.h5: t_features, window_start, v_pred, v_gt, p_pred, p_gt): the yaw-aligned
    ATE over ``scales`` of its path ("own"), of its speeds along the true direction ("true_direction") and, with
    ``truth``, of the true velocities ("truth": what a pure distance error costs), each with the scale of its minimum;
    the ATE at s = 1 of the first two (``ate_yaw_aligned_m``: the evaluation's own figure; ``true_direction_ate_m``) and
    the distance error."""
    scales = list(scales)
    args = (pred["t_features"], pred["window_start"], window)
    gt = pred["p_gt"][:, :2]
    paths = {"own": pred["p_pred"][:, :2],
             "true_direction": along_true_direction(pred["v_pred"], pred["v_gt"], *args, pred["p_pred"][0])}
    if truth:
        paths["truth"] = along_true_direction(pred["v_gt"], pred["v_gt"], *args, pred["p_pred"][0])
    row = {"scales": scales}
    for key, p in paths.items():
        curve = ate_against_scale(p, gt, scales)
        row[key] = {"ate_m": curve.tolist(), "best_scale": float(scales[int(np.argmin(curve))]),
                    "best_ate_m": float(curve.min())}
    at_one = scales.index(1.0)
    row["ate_yaw_aligned_m"] = row["own"]["ate_m"][at_one]
    row["true_direction_ate_m"] = row["true_direction"]["ate_m"][at_one]
    row["distance_rms_m"] = distance_error(pred["v_pred"], pred["v_gt"], *args)
    return row


def scale_summary(pred: dict, window: int) -> dict[str, float]:
    """``walk_curves`` in one row (``workbench analyze``): the ATE as scored and at the best scale, that scale, the
    same along the true direction, and the distance error; {} where the predictions lack what it needs (runs written
    before window starts and every frame's time were kept) or the walk never moves."""
    if not all(k in pred for k in ("t_features", "window_start", "v_pred", "v_gt", "p_pred", "p_gt")):
        return {}
    try:
        r = walk_curves(pred, window, truth=False)    # analyze shows no truth curve: not computed
    except ValueError:
        return {}
    return {"ate_yaw_m": r["ate_yaw_aligned_m"], "best_scale": r["own"]["best_scale"],
            "ate_yaw_at_best_scale_m": r["own"]["best_ate_m"], "true_direction_ate_m": r["true_direction_ate_m"],
            "true_direction_best_scale": r["true_direction"]["best_scale"], "distance_rms_m": r["distance_rms_m"]}
