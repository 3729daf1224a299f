"""Device placements: the attitude of the phone relative to the walker, changing in a sequence.

Walker frame: x forward, y left, z up, yawed by the walking heading. For each placement we build
``q_walker_device(t)`` = oscillation(t) * base, where the oscillation follows the gait phase:

- ``handheld``: held in front, screen up and tilted 20-50 deg towards the face; 2 deg wobble at f.
- ``pocket``:   trouser pocket, long axis along the thigh; thigh swing +-25..35 deg at f/2.
- ``bag``:      any fixed attitude (uniformly random); 3 deg bounce wobble at f.
- ``swing``:    in a swinging hand, long axis down the arm; arm swing +-30..50 deg at f/2.

The device point is taken to move with the body (no lever arm): placements change the attitude,
and through it what the accelerometer and gyroscope see, but not the device's position.
"""

from __future__ import annotations

import numpy as np

from ckanio.utils.geometry import (
    quat_conj,
    quat_from_rotvec,
    quat_mul,
    quat_normalize,
    quat_to_rotvec,
)

PLACEMENTS = ("handheld", "pocket", "bag", "swing")


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(3,) axis, (N,) angle -> (N, 4)."""
    return quat_from_rotvec(np.asarray(angle)[:, None] * np.asarray(axis, dtype=float)[None, :])


def _random_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def placement_attitude(kind: str, step_phase: np.ndarray, walking: np.ndarray,
                       rng: np.random.Generator) -> np.ndarray:
    """q_walker_device (N, 4) for one placement over the whole time line."""
    n = step_phase.shape[0]
    x, y, z = np.eye(3)
    if kind == "handheld":
        tilt = np.deg2rad(rng.uniform(20, 50))
        base = quat_mul(_axis_angle(z, np.full(1, rng.uniform(-0.2, 0.2))), _axis_angle(y, np.full(1, -tilt)))[0]
        wobble = np.deg2rad(2.0) * walking * np.sin(step_phase)
        osc = quat_mul(_axis_angle(y, wobble), _axis_angle(x, 0.5 * wobble))
    elif kind == "pocket":
        # screen facing forward or backward, top of the phone up or down the thigh
        base = quat_mul(_axis_angle(x, np.full(1, np.pi / 2 * rng.choice([-1, 1]))),
                        _axis_angle(z, np.full(1, rng.uniform(-0.4, 0.4))))[0]
        amp = np.deg2rad(rng.uniform(25, 35))
        osc = _axis_angle(y, amp * walking * np.sin(step_phase / 2 + rng.uniform(0, 2 * np.pi)))
    elif kind == "bag":
        base = _random_quat(rng)
        wobble = np.deg2rad(3.0) * walking * np.sin(step_phase + 1.0)
        osc = _axis_angle(x, wobble)
    elif kind == "swing":
        base = quat_mul(_axis_angle(y, np.full(1, np.pi / 2)), _axis_angle(z, np.full(1, rng.uniform(-0.5, 0.5))))[0]
        amp = np.deg2rad(rng.uniform(30, 50))
        osc = _axis_angle(y, amp * walking * np.sin(step_phase / 2 + rng.uniform(0, 2 * np.pi)))
    else:
        raise ValueError(f"unknown placement {kind!r}; choose from {PLACEMENTS}")
    return quat_normalize(quat_mul(osc, np.broadcast_to(base, (n, 4))))


def _blend(qa: np.ndarray, qb: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Per-sample slerp from qa to qb by weight u in [0, 1]: qa * exp(u * log(qa^-1 qb))."""
    rel = quat_mul(quat_conj(qa), qb)
    rel = np.where(rel[:, :1] < 0, -rel, rel)
    return quat_mul(qa, quat_from_rotvec(quat_to_rotvec(rel) * u[:, None]))


def placement_schedule(step_phase: np.ndarray, walking: np.ndarray, rate_hz: float,
                       rng: np.random.Generator, segment_s: tuple[float, float] = (15.0, 45.0),
                       transition_s: float = 1.5, placements: tuple[str, ...] | None = None) -> tuple[np.ndarray, list[dict]]:
    """Placements drawn from ``placements`` (default: all) that change within the sequence,
    blended smoothly over ``transition_s``; with one placement the device is re-seated in it.

    Returns q_walker_device (N, 4) and the schedule [{"placement", "start_s", "end_s"}, ...].
    """
    pool = tuple(placements or PLACEMENTS)
    unknown = [k for k in pool if k not in PLACEMENTS]
    if unknown:
        raise ValueError(f"unknown placement(s) {unknown}; choose from {PLACEMENTS}")
    n = step_phase.shape[0]
    bounds = [0]
    while bounds[-1] < n:
        bounds.append(min(n, bounds[-1] + int(rng.uniform(*segment_s) * rate_hz)))
    kinds = [str(rng.choice(pool))]
    for _ in range(len(bounds) - 2):
        kinds.append(str(rng.choice([k for k in pool if k != kinds[-1]] or list(pool))))
    q = placement_attitude(kinds[0], step_phase, walking, rng)
    half = int(transition_s * rate_hz / 2)
    idx = np.arange(n)
    for b, kind in zip(bounds[1:-1], kinds[1:]):
        q_next = placement_attitude(kind, step_phase, walking, rng)
        u = np.clip((idx - (b - half)) / max(2 * half, 1), 0.0, 1.0)
        u = u * u * (3 - 2 * u)  # smoothstep keeps angular velocity continuous
        q = _blend(q, q_next, u)
    schedule = [{"placement": k, "start_s": round(a / rate_hz, 3), "end_s": round(b / rate_hz, 3)}
                for k, a, b in zip(kinds, bounds[:-1], bounds[1:])]
    return q, schedule
