"""Device placements: the attitude of the phone relative to the walker, changing in a sequence.

Walker frame: x forward, y left, z up, yawed by the walking heading. For each placement we build
``q_walker_device(t)`` = oscillation(t) * base, where the oscillation follows the gait phase:

- ``handheld``: held in front, screen up and tilted 20-50 deg towards the face; 2 deg wobble at f.
- ``pocket``:   trouser pocket, long axis along the thigh; thigh swing +-25..35 deg at f/2.
- ``bag``:      any fixed attitude (uniformly random); 3 deg bounce wobble at f.
- ``swing``:    in a swinging hand, long axis down the arm; arm swing +-30..50 deg at f/2.

Version 1: the device point moves with the body (no lever arm): placements change the attitude, and
through it what the accelerometer and gyroscope see, but not the device's position.

Version 2 adds where the device *is* relative to the body, an offset e(t) in the walker frame: the IMU
feels it, the ground truth stays the body's (generate.py, ``SyntheticRecording.device``):
- ``handheld``: held in portrait, the top of the screen (device y) forward (version 1: device x); the arm passes the body's vertical bounce on with a per-walker gain k ~ U(0.9, 2.6)
  (e_z = (k - 1) * bounce: some hold the phone steady, some let it bob; the four OxIOD walks span
  |acc| std 0.8-2.1 m/s^2), the hand sways 0.5-3 cm in a direction of its own at f, and the wobble is 2-8 deg;
- ``pocket``: the phone sits 0.22 m down the thigh, which swings by theta = +-25..35 deg at f/2:
  e = 0.22 (sin theta, 0, 1 - cos theta), and the attitude turns with the same theta;
- ``swing``: the phone is in the hand, 0.60 m below the shoulder, arm swing +-15..30 deg at f/2 (slow
  walking; the arm's lever makes this the roughest placement);
- ``bag``: the bag bounces a little more than the body, gain U(1.0, 1.4).
- the broadband shake of walking (sensor.walking_vibration) reaches each placement with its own gain
  (``SHAKE_GAIN``): a thigh takes every heel strike (2.5), a swinging hand a little less (2.0), a hand held in
  front damps it (1.0, the OxIOD walks' level), a bag on its strap the most (0.8).
Version 3 (hand.py) holds the handheld phone flat or upright, as its walker does (walkers.py), rocking at the step
and the stride frequency; version 4's hand passes on only a part of the trunk's translation (hand.py); the other
placements are version 2's.
Only the handheld figures are checked against real phones here (the data at hand); the others follow
the geometry.
"""

from __future__ import annotations

import numpy as np

from ckanio.data.synthetic.hand import hand_sway, handheld_v3
from ckanio.data.synthetic.walkers import Walker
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


THIGH_M, ARM_M = 0.22, 0.60
SHAKE_GAIN = {"handheld": 1.0, "pocket": 2.5, "swing": 2.0, "bag": 0.8}


def _per_placement(schedule: list[dict], t: np.ndarray, gain: dict[str, float]) -> np.ndarray:
    """(N,) ``gain`` of the placement at times ``t`` (1 for a placement it does not name), piecewise constant over
    the schedule."""
    out = np.ones(len(t))
    for s in schedule:
        out[t >= s["start_s"]] = gain.get(s["placement"], 1.0)
    return out


def shake_gain(schedule: list[dict], t: np.ndarray) -> np.ndarray:
    """(N,) the placement's SHAKE_GAIN at times ``t`` (version 2), piecewise constant over the schedule."""
    return _per_placement(schedule, t, SHAKE_GAIN)


def hand_transmission(schedule: list[dict], t: np.ndarray, walker: Walker | None) -> np.ndarray | None:
    """(N,) a version 4 walker's transmissibility where the phone is in the hand, 1 elsewhere: the part of the
    shake's acceleration the hand passes on (hand.py); None for older walkers."""
    if walker is None or walker.transmissibility is None:
        return None
    return _per_placement(schedule, t, {"handheld": walker.transmissibility})


def hand_rotation(schedule: list[dict], t: np.ndarray, walker: Walker | None) -> np.ndarray | None:
    """(N,) a version 8 walker's rotation spread where the phone is in the hand, 1 elsewhere: the factor on the shake's
    rotation (walkers.py); None for other walkers."""
    if walker is None or walker.rotation_spread is None:
        return None
    return _per_placement(schedule, t, {"handheld": walker.rotation_spread})


def _lever(length: float, theta: np.ndarray) -> np.ndarray:
    """(N, 3) walker-frame offset of a point ``length`` below a pivot swung forward by ``theta``, from rest."""
    return length * np.stack([np.sin(theta), np.zeros_like(theta), 1 - np.cos(theta)], axis=1)


def placement_attitude(kind: str, step_phase: np.ndarray, walking: np.ndarray, rng: np.random.Generator,
                       version: int = 1, bounce: np.ndarray | None = None,
                       walker: Walker | None = None,
                       trunk_sway: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """q_walker_device (N, 4) and the device's walker-frame offset from the body (N, 3), m, for one placement
    over the whole time line (the offset is zero in version 1; version 3's handheld phone is hand.py's and needs
    the ``walker``)."""
    n = step_phase.shape[0]
    x, y, z = np.eye(3)
    offset = np.zeros((n, 3))
    bounce = np.zeros(n) if bounce is None else bounce
    if kind == "handheld" and version >= 3:
        if walker is None:
            raise ValueError("version 3's handheld placement needs the walker (walkers.draw_walker)")
        q, offset = handheld_v3(step_phase, walking, walker, rng, bounce, trunk_sway)
        return quat_normalize(q), offset
    if kind == "handheld":
        tilt = np.deg2rad(rng.uniform(20, 50))
        base = quat_mul(_axis_angle(z, np.full(1, rng.uniform(-0.2, 0.2))), _axis_angle(y, np.full(1, -tilt)))[0]
        if version >= 2:  # portrait, as phones are held: the top of the screen (device y) points forward
            base = quat_mul(base, _axis_angle(z, np.full(1, -np.pi / 2)))[0]
        wobble_deg = 2.0 if version == 1 else rng.uniform(2.0, 8.0)
        wobble = np.deg2rad(wobble_deg) * walking * np.sin(step_phase)
        osc = quat_mul(_axis_angle(y, wobble), _axis_angle(x, 0.5 * wobble))
        if version >= 2:
            offset[:, 2] = (rng.uniform(0.9, 2.6) - 1.0) * bounce
            offset[:, :2] = hand_sway(step_phase, walking, rng)
    elif kind == "pocket":
        # screen facing forward or backward, top of the phone up or down the thigh
        base = quat_mul(_axis_angle(x, np.full(1, np.pi / 2 * rng.choice([-1, 1]))),
                        _axis_angle(z, np.full(1, rng.uniform(-0.4, 0.4))))[0]
        amp = np.deg2rad(rng.uniform(25, 35))
        theta = amp * walking * np.sin(step_phase / 2 + rng.uniform(0, 2 * np.pi))
        osc = _axis_angle(y, theta)
        if version >= 2:
            offset = _lever(THIGH_M, theta)
    elif kind == "bag":
        base = _random_quat(rng)
        wobble = np.deg2rad(3.0) * walking * np.sin(step_phase + 1.0)
        osc = _axis_angle(x, wobble)
        if version >= 2:
            offset[:, 2] = (rng.uniform(1.0, 1.4) - 1.0) * bounce
    elif kind == "swing":
        base = quat_mul(_axis_angle(y, np.full(1, np.pi / 2)), _axis_angle(z, np.full(1, rng.uniform(-0.5, 0.5))))[0]
        amp = np.deg2rad(rng.uniform(30, 50) if version == 1 else rng.uniform(15, 30))
        theta = amp * walking * np.sin(step_phase / 2 + rng.uniform(0, 2 * np.pi))
        osc = _axis_angle(y, theta)
        if version >= 2:
            offset = _lever(ARM_M, theta)
    else:
        raise ValueError(f"unknown placement {kind!r}; choose from {PLACEMENTS}")
    return quat_normalize(quat_mul(osc, np.broadcast_to(base, (n, 4)))), offset


def _blend(qa: np.ndarray, qb: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Per-sample slerp from qa to qb by weight u in [0, 1]: qa * exp(u * log(qa^-1 qb))."""
    rel = quat_mul(quat_conj(qa), qb)
    rel = np.where(rel[:, :1] < 0, -rel, rel)
    return quat_mul(qa, quat_from_rotvec(quat_to_rotvec(rel) * u[:, None]))


def _blend_continuous(qa: np.ndarray, qb: np.ndarray, u: np.ndarray, mid: int) -> np.ndarray:
    """Version 3's slerp: as ``_blend``, but the relative rotation qa^-1 qb keeps one hemisphere along the time line
    (the shortest way at sample ``mid``, the transition's middle). ``_blend`` picks the shortest way per sample, so
    a relative rotation that swings through 180 deg during the transition (a rocking hand into a pocket) switched
    the way round between two samples: an attitude jump of up to 2.3 rad in 10 ms, a 200 rad/s gyro spike."""
    rel = quat_mul(quat_conj(qa), qb)
    flips = np.concatenate([[1.0], np.cumprod(np.where(np.sum(rel[1:] * rel[:-1], axis=1) < 0, -1.0, 1.0))])
    rel = rel * flips[:, None]
    rel = -rel if rel[mid, 0] < 0 else rel
    s = np.linalg.norm(rel[:, 1:], axis=1, keepdims=True)
    angle = 2.0 * np.arctan2(s, rel[:, :1])  # in [0, 2 pi): no hemisphere folding
    rotvec = rel[:, 1:] * np.where(s > 1e-8, angle / np.where(s > 1e-8, s, 1.0), 2.0)
    return quat_mul(qa, quat_from_rotvec(rotvec * u[:, None]))


def placement_schedule(step_phase: np.ndarray, walking: np.ndarray, rate_hz: float,
                       rng: np.random.Generator, segment_s: tuple[float, float] = (15.0, 45.0),
                       transition_s: float = 1.5, placements: tuple[str, ...] | None = None,
                       version: int = 1, bounce: np.ndarray | None = None,
                       walker: Walker | None = None,
                       trunk_sway: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Placements drawn from ``placements`` (default: all) that change within the sequence,
    blended smoothly over ``transition_s``; with one placement the device is re-seated in it.

    Returns q_walker_device (N, 4), the device's walker-frame offset (N, 3) m (blended with the same
    weights) and the schedule [{"placement", "start_s", "end_s"}, ...].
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
    q, offset = placement_attitude(kinds[0], step_phase, walking, rng, version, bounce, walker, trunk_sway)
    half = int(transition_s * rate_hz / 2)
    idx = np.arange(n)
    for b, kind in zip(bounds[1:-1], kinds[1:]):
        q_next, offset_next = placement_attitude(kind, step_phase, walking, rng, version, bounce, walker, trunk_sway)
        u = np.clip((idx - (b - half)) / max(2 * half, 1), 0.0, 1.0)
        u = u * u * (3 - 2 * u)  # smoothstep keeps angular velocity continuous
        q = _blend_continuous(q, q_next, u, min(b, n - 1)) if version >= 3 else _blend(q, q_next, u)
        offset = offset + u[:, None] * (offset_next - offset)
    schedule = [{"placement": k, "start_s": round(a / rate_hz, 3), "end_s": round(b / rate_hz, 3)}
                for k, a, b in zip(kinds, bounds[:-1], bounds[1:])]
    return q, offset, schedule
