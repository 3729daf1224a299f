"""Trajectory metrics, in metres unless the name says otherwise. No alignment anywhere: as in
the original codebases, the estimate starts at the ground truth's first position.

Two conventions, named in every key so they cannot be mixed up:
- RoNIN element-wise (``ate_m``, ``rte_m``): RMSE over all N x D coordinates,
  sqrt(mean((est - gt)^2)) (Herath et al. 2020, ``source/metric.py``). Table 1 uses these.
- Euclidean (``ate_euclid_m``, ``rte_euclid_m``): sqrt(mean ||e||^2) over N frames, as RNIN
  reports. For D = 2, euclid = sqrt(2) x element-wise.

Named beside them (never replacing them): ``path_ratio``, the estimate's path length over the ground
truth's (1 = walked as far as the person did), and ``ate_yaw_aligned_m``, the element-wise ATE after the
rotation about the start point that best fits the estimate to the ground truth (closed form, 2-D
Procrustes on the horizontal positions): a heading error at the start then costs nothing (paths on positions 0.5 s apart), as when a real
walk's yaw offset is unknown.

PDE (position drift error, CTIN; TLIO's drift_pos) is ||p_hat_N - p_N|| / ground-truth path
length, in metres per metre (unitless).
"""

from __future__ import annotations

import numpy as np


def position_error(est: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """(N, D), (N, D) -> (N,) Euclidean position error per frame, m."""
    return np.linalg.norm(est - gt, axis=1)


def ate_elementwise(est: np.ndarray, gt: np.ndarray) -> float:
    """RoNIN ATE: sqrt(mean((est - gt)^2)) over all N x D elements, m."""
    return float(np.sqrt(np.mean((est - gt) ** 2)))


def ate_euclidean(est: np.ndarray, gt: np.ndarray) -> float:
    """sqrt(mean ||est_i - gt_i||^2) over frames, m."""
    return float(np.sqrt(np.mean(np.sum((est - gt) ** 2, axis=1))))


def _relative_errors(est: np.ndarray, gt: np.ndarray, delta: int) -> np.ndarray:
    """(N - delta, D): (est[i+d] - est[i]) - (gt[i+d] - gt[i]) for every i."""
    return (est[delta:] - est[:-delta]) - (gt[delta:] - gt[:-delta])


def _rte(est: np.ndarray, gt: np.ndarray, frames_per_minute: int, reduce) -> float:
    """RoNIN's protocol: D = 1 minute of frames; a sequence shorter than that uses D = N - 1 and
    scales the result by frames_per_minute / N."""
    n = est.shape[0]
    if n < 2:
        return float("nan")
    if n < frames_per_minute:
        return reduce(_relative_errors(est, gt, n - 1)) * frames_per_minute / n
    return reduce(_relative_errors(est, gt, frames_per_minute))


def rte_elementwise(est: np.ndarray, gt: np.ndarray, frames_per_minute: int = 12000) -> float:
    """RoNIN RTE (element-wise RMSE of 1-minute relative displacements), m."""
    return float(_rte(est, gt, frames_per_minute, lambda e: np.sqrt(np.mean(e ** 2))))


def rte_euclidean(est: np.ndarray, gt: np.ndarray, frames_per_minute: int = 12000) -> float:
    """RNIN's T-RTE (Euclidean RMSE of 1-minute relative displacements), m."""
    return float(_rte(est, gt, frames_per_minute, lambda e: np.sqrt(np.mean(np.sum(e ** 2, axis=1)))))


def path_length(gt: np.ndarray) -> float:
    """Sum of ||p_{t+1} - p_t|| along the ground truth, m."""
    return float(np.sum(np.linalg.norm(np.diff(gt, axis=0), axis=1)))


def pde(est: np.ndarray, gt: np.ndarray) -> float:
    """Final drift over ground-truth path length, m/m (NaN for a path of zero length)."""
    length = path_length(gt)
    return float(np.linalg.norm(est[-1] - gt[-1]) / length) if length > 0 else float("nan")


def pde_curve(est: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drift so far over distance so far, per frame: (distance travelled (N,) m, PDE (N,) m/m)."""
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(gt, axis=0), axis=1))])
    err = position_error(est, gt)
    with np.errstate(divide="ignore", invalid="ignore"):
        curve = np.where(dist > 0, err / np.where(dist > 0, dist, 1.0), np.nan)
    return dist, curve


PATH_STEP_S = 0.5
"""path_ratio measures both paths on positions this many seconds apart, so the body's sway within a step
(in the ground truth, not in a window-rate estimate) does not count as distance."""


def path_ratio(est: np.ndarray, gt: np.ndarray, step: int) -> float:
    """Path length of ``est`` over that of ``gt``, both on every ``step``-th position (and the last)."""
    idx = np.unique(np.append(np.arange(0, len(gt), step), len(gt) - 1))
    return path_length(est[idx]) / max(path_length(gt[idx]), 1e-9)


def yaw_align(est: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """``est`` turned about its start point (horizontal axes only) by the angle that minimises
    sum ||R (est_i - est_0) - (gt_i - gt_0)||^2: theta = atan2(sum e x g, sum e . g)."""
    e, g = est[:, :2] - est[:1, :2], gt[:, :2] - est[:1, :2]
    theta = np.arctan2(np.sum(e[:, 0] * g[:, 1] - e[:, 1] * g[:, 0]), np.sum(e * g))
    c, s = np.cos(theta), np.sin(theta)
    out = est.copy()
    out[:, :2] = est[:1, :2] + e @ np.array([[c, s], [-s, c]])
    return out


def trajectory_metrics(est: np.ndarray, gt: np.ndarray, rate_hz: float) -> dict[str, float]:
    """Every metric of one trajectory, keys carry their unit and convention."""
    per_min = int(round(60.0 * rate_hz))
    return {
        "ate_m": ate_elementwise(est, gt),
        "rte_m": rte_elementwise(est, gt, per_min),
        "pde": pde(est, gt),
        "ate_euclid_m": ate_euclidean(est, gt),
        "rte_euclid_m": rte_euclidean(est, gt, per_min),
        "final_error_m": float(np.linalg.norm(est[-1] - gt[-1])),
        "path_length_m": path_length(gt),
        "path_ratio": path_ratio(est, gt, max(1, int(round(PATH_STEP_S * rate_hz)))),
        "ate_yaw_aligned_m": ate_elementwise(yaw_align(est, gt), gt),
    }


def standing_still_metrics(gt: np.ndarray, t: np.ndarray) -> dict[str, float]:
    """Every metric of standing still on one walk: its first true position held, (N, D) m at times ``t`` (N,) s, the
    reference any estimate must beat (zero velocity from the start)."""
    rate_hz = (len(t) - 1) / float(t[-1] - t[0]) if len(t) > 1 and t[-1] > t[0] else 1.0
    return trajectory_metrics(np.repeat(gt[:1], len(gt), axis=0), gt, rate_hz)


CONVENTIONS = {
    "ate_m": "RoNIN element-wise RMSE over N x D coordinates, m (Table 1 convention)",
    "rte_m": "RoNIN element-wise RMSE of 1-minute relative displacements, m (scaled for short sequences)",
    "pde": "final position error / ground-truth path length, m/m",
    "ate_euclid_m": "Euclidean RMSE sqrt(mean ||e||^2), m (RNIN convention)",
    "rte_euclid_m": "Euclidean RMSE of 1-minute relative displacements, m (RNIN T-RTE)",
    "final_error_m": "||p_hat_N - p_N||, m",
    "path_length_m": "ground-truth path length, m",
    "path_ratio": "estimate path length / ground-truth path length",
    "ate_yaw_aligned_m": "RoNIN element-wise ATE after the best rotation about the start point, m",
}
