"""Heading fusion: a model's window speeds walked along the phone's own heading, turned by a hold the model's own
directions estimate over time (``workbench infer --heading-fusion SECONDS``). Between the model's velocities and the
trajectory: window velocity -> fused window velocity -> trajectory (ckanio/eval/integrate.py).

Per window k of one walk (time tau_k, its centre; s):

    s_k     = |v_k,xy|                       the model's speed                                              m/s
    theta_k = atan2(v_k,y, v_k,x)            the model's walking direction, world frame                     rad
    psi_k   = the phone's heading over the window: the circular mean of geometry.device_heading (where the top
              of the phone faces, by its orientation's twist about z)                                      rad
    A_k     = exp(-(tau_k - tau_{k-1}) / T) A_{k-1} + s_k exp(i (theta_k - psi_k)),   A_0 = s_0 exp(i (theta_0 - psi_0))
    h_k     = arg A_k                        the hold: how the phone is held against the walking direction  rad
    v'_k,xy = s_k (cos(psi_k + h_k), sin(psi_k + h_k)),   v'_k,z = v_k,z

Causal (v'_k reads windows 0..k only: ``workbench infer --stream`` runs it as the samples come, HoldFilter) and
speed-preserving (|v'_k,xy| = s_k). T is the
hold's time constant (s): the hold is a circular mean of the model's direction against the phone's heading, weighted
by the speed (a standing window's direction says nothing), over about the last T seconds.

Why (issue "Real phones, round two", docs/walking-short.md round six): on the four OxIOD walks the phone's heading
keeps one angle to the walking direction (6-11 deg median deviation with CoreMotion's orientation on three walks; 38 on
the fourth, whose orientation drifts; benchmarks/device_heading.json), and that angle is the walker's own (user 1 about
+10 deg, user 2 about -150: the screen faces away), where every learned model's per-window direction is 17-33 deg off
but unbiased: over some seconds its mean against the phone's heading finds the hold (-145 deg on user 2's walks).
The phone's heading gives the turns, the model the hold and the speed. A closed form with one parameter, T; our
choice, no paper in Table 1 does it. T = 15 s by design (a placement is kept 15-45 s in the synthetic worlds); the
real walks' figures for 5, 15 and 50 s are in the doc, not used to pick it.

One hold for the whole walk (``--heading-fusion walk``; offline, so ``--stream`` refuses it):

    h       = arg sum_k s_k exp(i (theta_k - psi_k))      the same speed-weighted circular mean, over every window
    v'_k,xy = s_k (cos(psi_k + h), sin(psi_k + h))

For a walk in one grip (OxIOD's hand-held walks: the phone held in the hand throughout) the hold is one angle, and a
constant turn of every velocity turns the trajectory about its start point: the yaw-aligned ATE of this form is that
of the speeds along the phone's heading with any constant hold, the heading PDR along the twist walks (its hold is the
alignment's). So beside PDR along the twist it compares speeds alone. A walk whose grip changes needs the causal hold
(round nine, docs/one-hold-per-walk.md).

Its causal form, the live hold (``--heading-fusion live``; ``--stream`` runs it): h_k the hold of the walk so far (the
causal hold with T = inf), v'_k as above with h_k, and each position the walk so far along the phone's heading
turned about the start by h_k (ckanio/eval/integrate.py, ``live_hold``): the position a phone shows as it walks, not
the integral of v'. Its last position is one hold per walk's.

One hold per grip (``--heading-fusion grip``; offline, as WALK): the walk cut where the phone's tilt jumps
(ckanio/eval/grip.py), and one hold per piece, WALK's mean over the piece's windows. On a walk in one grip it is WALK.
Its causal form (``--heading-fusion live-grip``; ``--stream`` runs it) is ckanio/eval/grip_hold.py: the live hold,
started again at each grip change, seen 4 s late; on a walk in one grip it is LIVE, and its last position GRIP's.
"""

from __future__ import annotations

import numpy as np

from ckanio.utils.geometry import device_heading

DEFAULT_TAU_S = 15.0
WALK = "walk"
"""``--heading-fusion walk``: one hold for the whole walk (module doc)."""
LIVE = "live"
"""``--heading-fusion live``: the hold of the walk so far, the positions turned by it (module doc)."""
GRIP = "grip"
"""``--heading-fusion grip``: one hold per grip, the walk cut where the phone's tilt jumps (module doc)."""
LIVE_GRIP = "live-grip"
"""``--heading-fusion live-grip``: the live hold started again at each grip change seen as the walk goes
(ckanio/eval/grip_hold.py)."""
WORDS = (WALK, LIVE, GRIP, LIVE_GRIP)
OFFLINE = (WALK, GRIP)
"""The settings that read the whole walk (``--stream`` refuses them)."""

Hold = float | str
"""A hold's setting: its time constant T in seconds (causal), WALK, LIVE, GRIP or LIVE_GRIP."""


def check_time_constant(tau_s: Hold | None, stream: bool = False) -> None:
    """UsageError unless ``tau_s`` is None (no fusion), a positive time constant in seconds, LIVE, LIVE_GRIP, WALK or
    GRIP (not the last two for ``stream``: they need the whole walk): what every command taking ``--heading-fusion``
    checks before it reads or writes anything."""
    from ckanio.utils.errors import UsageError
    if tau_s in (LIVE, LIVE_GRIP):
        return
    if tau_s in OFFLINE:
        if stream:
            raise UsageError(f"--heading-fusion {tau_s} needs the whole walk; --stream runs the causal holds: live, "
                             "live-grip, or a time constant in seconds (15 is the documented choice)")
        return
    if tau_s is not None and not (isinstance(tau_s, (int, float)) and tau_s > 0):
        raise UsageError(f"--heading-fusion must be a positive time constant in seconds, 'live', 'live-grip', 'walk' "
                         f"or 'grip', got {tau_s!r}")


def parse_hold(text: str) -> Hold:
    """``--heading-fusion``'s text -> WALK, LIVE, GRIP, LIVE_GRIP or the time constant (s; "inf" too); ValueError for
    anything else."""
    return text if text in WORDS else float(text)


def hold_name(tau_s: Hold) -> str:
    """How a setting is written in folder names and labels: "15", "inf", "walk", "live", "grip", "live-grip"."""
    return tau_s if tau_s in WORDS else f"{tau_s:g}"


def window_mean_direction(unit: np.ndarray, starts: np.ndarray, window: int) -> np.ndarray:
    """(K,) rad: the circular mean of horizontal unit vectors ``unit`` (N, 2) over each window [s_k, s_k + window)."""
    c = np.concatenate([np.zeros((1, 2)), np.cumsum(unit, axis=0)])
    starts = np.asarray(starts)
    mean = c[starts + window] - c[starts]
    return np.arctan2(mean[:, 1], mean[:, 0])


def window_phone_heading(q_world_device: np.ndarray, starts: np.ndarray, window: int) -> np.ndarray:
    """(K,) rad: the circular mean of the phone's heading (geometry.device_heading) over each window
    [s_k, s_k + window) of a walk with orientation ``q_world_device`` (N, 4)."""
    return window_mean_direction(device_heading(q_world_device)[:, :2], starts, window)


class HoldFilter:
    """The fusion one window at a time (module doc), as ``workbench infer --stream`` runs it; ``fuse_heading`` is this
    filter run over a walk."""

    def __init__(self, tau_s: float = DEFAULT_TAU_S) -> None:
        tau_s = np.inf if tau_s == LIVE else tau_s                # the live hold: the walk so far's
        if tau_s in OFFLINE or tau_s == LIVE_GRIP or not tau_s > 0:   # live-grip: grip_hold.GripHoldFilter
            raise ValueError(f"the hold's time constant must be positive, got {tau_s!r} s")
        self.tau_s, self.acc, self.hold, self.t_last = float(tau_s), 0j, 0.0, None

    def step(self, v: np.ndarray, psi: float, t: float) -> tuple[np.ndarray, float]:
        """Window velocity ``v`` (D >= 2) m/s, the phone's heading ``psi`` rad over the window, its centre time ``t``
        s -> (v' (D,), the hold h rad)."""
        v = np.asarray(v, dtype=np.float64)
        decay = 1.0 if self.t_last is None else float(np.exp(-(t - self.t_last) / self.tau_s))
        self.t_last = t
        self.acc = decay * self.acc + complex(hold_terms(v, psi))
        if abs(self.acc) > 0:  # no speed yet: the phone's heading as it is
            self.hold = float(np.angle(self.acc))
        return along_heading(v, psi, self.hold), self.hold


def along_heading(v: np.ndarray, psi, h) -> np.ndarray:
    """v' (module doc): window velocities ``v`` (..., D >= 2) at their own speeds along the phone's headings ``psi``
    turned by the holds ``h`` (rad; scalars or (...,)); the rest of each vector as it is."""
    speed, out = np.hypot(v[..., 0], v[..., 1]), np.array(v, dtype=np.float64)
    out[..., 0], out[..., 1] = speed * np.cos(psi + h), speed * np.sin(psi + h)
    return out


def hold_terms(v: np.ndarray, psi) -> np.ndarray:
    """(...,) complex: s_k exp(i (theta_k - psi_k)) of the module doc, the terms every hold sums, for window
    velocities ``v`` (..., D >= 2) and the phone's headings ``psi`` (...,) rad."""
    v = np.asarray(v, dtype=np.float64)
    return np.hypot(v[..., 0], v[..., 1]) * np.exp(1j * (np.arctan2(v[..., 1], v[..., 0]) - np.asarray(psi)))


def fused_phone_heading(v_fused: np.ndarray, hold: np.ndarray) -> np.ndarray:
    """(K,) rad: the phone's heading psi_k read back from what a fused run keeps (predictions.h5: the fused
    velocities (K, D >= 2) and the holds (K,) rad), psi_k = arg v'_k - h_k (module doc)."""
    v = np.asarray(v_fused, np.float64)
    return np.arctan2(v[:, 1], v[:, 0]) - np.asarray(hold, np.float64)


def walk_hold(v: np.ndarray, psi: np.ndarray) -> float:
    """rad: one hold for a whole walk, the speed-weighted circular mean of the model's directions (from window
    velocities ``v`` (K, D >= 2)) against the phone's headings ``psi`` (K,) rad; 0 when no window moves."""
    acc = np.sum(hold_terms(v, psi))
    return float(np.angle(acc)) if abs(acc) > 0 else 0.0


def fuse_heading(v: np.ndarray, psi: np.ndarray, tau: np.ndarray, tau_s: Hold = DEFAULT_TAU_S,
                 segments: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The model's window velocities ``v`` (K, D >= 2) along the phone's headings ``psi`` (K,) rad, turned by the
    hold (module doc: causal with time constant ``tau_s`` s, one for the walk with WALK, one per grip with GRIP and
    ``segments`` (K,) (ckanio/eval/grip.py grip_segments), the walk so far's with LIVE: then integrate with
    ``live_hold=h``), for windows at times ``tau`` (K,) s. Returns (v' (K, D), the hold h (K,) rad)."""
    v, psi = np.asarray(v, dtype=np.float64), np.asarray(psi, dtype=np.float64)
    if tau_s == LIVE_GRIP:
        raise ValueError("the live hold per grip reads the phone's tilt too: ckanio/eval/grip_hold.py live_grip_walk")
    if tau_s in OFFLINE:
        if tau_s == GRIP and segments is None:
            raise ValueError("one hold per grip needs the walk's grip segments (ckanio/eval/grip.py)")
        segments = np.zeros(len(v), np.int64) if tau_s == WALK else np.asarray(segments)
        h = np.zeros(len(v))
        for j in np.unique(segments):
            h[segments == j] = walk_hold(v[segments == j], psi[segments == j])
        return along_heading(v, psi, h), h
    f = HoldFilter(tau_s)
    out, hold = v.copy(), np.zeros(len(v))
    for k in range(len(v)):
        out[k], hold[k] = f.step(v[k], float(psi[k]), float(tau[k]))
    return out, hold


def true_hold(v_fused: np.ndarray, hold: np.ndarray, v_gt: np.ndarray, min_speed_m_s: float = 0.2) -> np.ndarray:
    """(K,) rad: the hold that was right, the true walking direction against the phone's heading, per window, from
    what a fused run keeps (predictions.h5: the fused velocities ``v_fused`` (K, D >= 2), its holds ``hold`` (K,) rad,
    the true velocities ``v_gt`` (K, D)): psi_k = arg v'_k - h_k (module doc), so arg v_gt,k - psi_k; wrapped to
    within pi of h_k (a curve of the two draws no false jumps); NaN where the fused or the true speed is under
    ``min_speed_m_s`` (no direction to read)."""
    v, g, h = np.asarray(v_fused, np.float64), np.asarray(v_gt, np.float64), np.asarray(hold, np.float64)
    psi = fused_phone_heading(v, h)
    off = np.angle(np.exp(1j * (np.arctan2(g[:, 1], g[:, 0]) - psi - h)))      # the truth minus the hold, wrapped
    ok = (np.hypot(v[:, 0], v[:, 1]) >= min_speed_m_s) & (np.hypot(g[:, 0], g[:, 1]) >= min_speed_m_s)
    return np.where(ok, h + off, np.nan)
