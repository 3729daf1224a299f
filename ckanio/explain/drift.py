"""Why a trajectory drifts: the velocity error split into a scale (speed) part and a heading part,
the position error each causes on its own, and false motion while standing.

Per window k (world frame, horizontal, m/s): the ground truth v = |v| u and the prediction
v^ = s R(phi) v, with s = |v^| / |v| the speed ratio and phi the heading error (the angle from v
to v^, wrapped to (-180, 180] deg). Two counterfactual predictions isolate the parts:

    scale only    v_s = s v            (the predicted speed, the true direction)
    heading only  v_h = R(phi) v       (the true speed, the predicted direction)
    e_scale   = v_s - v = (s - 1) v    along the direction of motion (along-track)
    e_heading = v_h - v                (cross-track, plus its second-order along part)

and e = v^ - v = e_scale + e_heading + (s - 1)(R(phi) - I) v, the last term second order. A
prediction rotated by a constant angle has e_scale = 0 exactly; one scaled by 0.9 has
e_heading = 0; a zero prediction while walking is all scale (s = 0, phi := 0). Integrating each
error alone (trapezoid on the window times, as ckanio/eval/integrate.py) gives the position error it
causes; its RMS norm is the "ATE of that part" (Euclidean: sqrt(mean |dp|^2), the RMSE of the
position-error norm), and a walk's split is share_heading = ATE_h / (ATE_h + ATE_s). The two
ATEs need not add up to the walk's ATE (the errors partly cancel, and the interaction term).
Windows whose true speed is under ``stationary_m_s`` (standing) have no direction of motion: their
error is false motion, |v^| (m/s), and over time the metres it adds up to; they are left out of
the split (their e_scale, e_heading are 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ckanio.utils.arrays import cumulative_trapezoid

STATIONARY_M_S = 0.1
"""Windows with a ground-truth speed under this are standing still."""


@dataclass
class Decomposition:
    """One walk's per-window error parts (K windows) and their position errors."""
    t: np.ndarray             # (K,) s, window centres
    speed_gt: np.ndarray      # (K,) m/s
    speed_pred: np.ndarray    # (K,) m/s
    speed_error: np.ndarray   # (K,) m/s, |v^| - |v| (NaN while standing)
    heading_error_deg: np.ndarray  # (K,) deg, phi (NaN while standing)
    stationary: np.ndarray    # (K,) bool
    e_scale: np.ndarray       # (K, 2) m/s
    e_heading: np.ndarray     # (K, 2) m/s
    error: np.ndarray         # (K, 2) m/s, v^ - v
    p_scale: np.ndarray       # (K, 2) m, position error of e_scale alone
    p_heading: np.ndarray     # (K, 2) m
    p_false: np.ndarray       # (K, 2) m, position error of the standing windows' motion alone

    def summary(self) -> dict[str, float]:
        ate_s, ate_h = _rms_norm(self.p_scale), _rms_norm(self.p_heading)
        total = ate_s + ate_h
        dt = np.diff(self.t, prepend=self.t[0])
        st = self.stationary
        return {"ate_scale_m": ate_s, "ate_heading_m": ate_h,
                "share_heading": ate_h / total if total > 0 else float("nan"),
                "share_scale": ate_s / total if total > 0 else float("nan"),
                "speed_error_mean_m_s": float(np.nanmean(self.speed_error)) if (~st).any() else float("nan"),
                "heading_error_rms_deg": float(np.sqrt(np.nanmean(self.heading_error_deg ** 2))) if (~st).any()
                else float("nan"),
                "standing_s": float(dt[st].sum()),
                "false_motion_m_s": float(self.speed_pred[st].mean()) if st.any() else 0.0,
                "false_motion_m": float((self.speed_pred * dt)[st].sum())}


def _rms_norm(p: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(p ** 2, axis=1)))) if len(p) else float("nan")


def integrate_error(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(K,) s, (K, D) m/s -> (K, D) m, trapezoid rule from 0 at the first window."""
    return cumulative_trapezoid(e, t)


def _rotate(v: np.ndarray, phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=1)


def decompose(t_window: np.ndarray, v_gt: np.ndarray, v_pred: np.ndarray,
              stationary_m_s: float = STATIONARY_M_S) -> Decomposition:
    """t_window (K,) s; v_gt, v_pred (K, D >= 2) m/s in the world frame (x, y used)."""
    t = np.asarray(t_window, dtype=np.float64)
    v, vp = np.asarray(v_gt, np.float64)[:, :2], np.asarray(v_pred, np.float64)[:, :2]
    sp, spp = np.linalg.norm(v, axis=1), np.linalg.norm(vp, axis=1)
    stationary = sp < stationary_m_s
    moving = ~stationary
    s = np.where(moving, spp / np.where(moving, sp, 1.0), 1.0)
    phi = np.arctan2(v[:, 0] * vp[:, 1] - v[:, 1] * vp[:, 0], np.sum(v * vp, axis=1))  # angle from v to v^
    phi = np.where(moving & (spp > 0), phi, 0.0)
    e_scale = np.where(moving[:, None], (s - 1.0)[:, None] * v, 0.0)
    e_heading = np.where(moving[:, None], _rotate(v, phi) - v, 0.0)
    e_false = np.where(stationary[:, None], vp - v, 0.0)
    return Decomposition(t=t, speed_gt=sp, speed_pred=spp, speed_error=np.where(moving, spp - sp, np.nan),
                         heading_error_deg=np.where(moving, np.degrees(phi), np.nan), stationary=stationary,
                         e_scale=e_scale, e_heading=e_heading, error=vp - v, p_scale=integrate_error(t, e_scale),
                         p_heading=integrate_error(t, e_heading), p_false=integrate_error(t, e_false))


def worst_segments(t: np.ndarray, err: np.ndarray, length_s: float = 10.0, k: int = 10) -> list[tuple[float, float, float]]:
    """The ``k`` non-overlapping ``length_s`` stretches with the highest mean of ``err`` (K,):
    [(start_s, end_s, mean error), ...], worst first."""
    t, err = np.asarray(t, np.float64), np.nan_to_num(np.asarray(err, np.float64))
    if len(t) < 2:
        return []
    dt = float(np.median(np.diff(t)))
    n = max(1, int(round(length_s / dt)))
    if len(err) <= n:
        return [(float(t[0]), float(t[-1]), float(err.mean()))]
    c = np.concatenate([[0.0], np.cumsum(err)])
    means = (c[n:] - c[:-n]) / n            # mean over windows i .. i + n - 1
    taken = np.zeros(len(err), bool)
    out = []
    for i in np.argsort(-means, kind="stable"):
        if len(out) >= k:
            break
        if taken[i:i + n].any():
            continue
        taken[i:i + n] = True
        out.append((float(t[i]), float(t[min(i + n - 1, len(t) - 1)]), float(means[i])))
    return out
