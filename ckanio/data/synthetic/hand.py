"""Version 3's phone in the hand: held flat or upright, rocking with every step and every stride.

A real phone held in front of a walker rotates with the body and the arm: the four shared OxIOD walks show, per
device axis, 0.2-0.6 rad/s RMS of gyro at the stride frequency f/2 (about 0.75 Hz: the trunk and the arm turn
with each stride) and 0.05-0.35 rad/s at the step frequency f; version 2's phone wobbled only at f, 2-8 deg.
Because the realism report reads |gyro|, a stride oscillation shows there at f (the magnitude folds its frequency)
and the step band's power is mostly the stride's.

The oscillation is a rotation vector in the walker frame (x forward, y left, z up), applied before the base
attitude (q = exp(r(t)) * base, as version 2's wobble):

    r_a(t) = s * w(t) * (A_a sin(phi/2 + p_a) + B_a sin(phi + q_a))     a in (roll x, pitch y, yaw z)

phi the step phase (2 pi per step), w the gait intensity (0 standing), s the walker's steadiness (walkers.py),
phases p_a, q_a uniform per axis. Amplitudes in degrees, uniform per walker per placement segment. Read first from
the two OxIOD users' per-axis gyro (user 1 flat: stride yaw ~4, pitch ~2, roll ~2.5; user 2 upright: stride pitch
~11, yaw ~8, roll ~2; steps 0.5-3), then widened on the realism distances of the demo's world (30 walks, seed 0)
until the |gyro| step-band power came within 2x of the real walks' (2026-12-17: 0.63x, version 2 0.09x; with the
first reading 0.36x, because a pure sinusoid per axis puts less of the stride into the step band than a hand does):

    stride  roll U(1, 4)     pitch flat U(2, 7), upright U(9, 18)       yaw flat U(3, 8), upright U(6, 12)
    step    roll U(0.5, 3)   pitch U(1, 5)                              yaw U(0.5, 2.5)

Version 4: the hand passes on only the fraction k (the walker's transmissibility, walkers.py) of the trunk's
translation, as an arm holding a phone out to be read absorbs the rest:

    e_xy = s_xy k - (1 - k) d_xy        e_z = (k g - 1) b        the shake's acceleration x k

with d the trunk's horizontal oscillation (motion.BodyMotion.trunk_sway: the surge and the lateral sway), s the
hand's own sway, g the bounce gain and b the bounce; version 3 is k = 1. The shake's rotation (the gyro's 3-15 Hz
floor) is passed on whole: damping it too took version 4's |gyro| log-spectral distance to the real walks to 3.1 dB
(2.7 dB passed whole; version 3 2.3 dB, version 2 5.3 dB).

The base attitude is version 2's portrait hold (top of the screen, device y, forward) tilted by the walker's
tilt about the lateral axis, with a small yaw U(-0.2, 0.2) rad. The hand's sway is version 2's; its bounce gain is the
walker's own (walkers.py), where version 2 drew it anew at every re-seating.
"""

from __future__ import annotations

import numpy as np

from ckanio.data.synthetic.walkers import Walker
from ckanio.utils.geometry import quat_from_rotvec, quat_mul

STRIDE_DEG = {"flat": ((1.0, 4.0), (2.0, 7.0), (3.0, 8.0)), "upright": ((1.0, 4.0), (9.0, 18.0), (6.0, 12.0))}
"""(roll, pitch, yaw) amplitude ranges at f/2 by posture, deg."""
STEP_DEG = ((0.5, 3.0), (1.0, 5.0), (0.5, 2.5))
"""(roll, pitch, yaw) amplitude ranges at f, deg."""


def _axis_angle(axis: int, angle: float) -> np.ndarray:
    rv = np.zeros(3)
    rv[axis] = angle
    return quat_from_rotvec(rv[None])[0]


def hand_sway(step_phase: np.ndarray, walking: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) the hand's own walker-frame horizontal sway, m: 0.5-3 cm at the step frequency, in a direction of its own
    (version 2's, which version 3 keeps); two then one draws from ``rng``."""
    sway = rng.uniform(0.005, 0.03) * walking * np.sin(step_phase + rng.uniform(0, 2 * np.pi))
    direction = rng.uniform(0, 2 * np.pi)
    return np.stack([np.cos(direction) * sway, np.sin(direction) * sway], axis=1)


def handheld_v3(step_phase: np.ndarray, walking: np.ndarray, walker: Walker, rng: np.random.Generator,
                bounce: np.ndarray, trunk_sway: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """q_walker_device (N, 4) and the device's walker-frame offset (N, 3) m of a phone held in front (module doc);
    version 4 (``walker.transmissibility`` set) needs ``trunk_sway`` (N, 2)."""
    n = step_phase.shape[0]
    base = quat_mul(quat_mul(_axis_angle(2, rng.uniform(-0.2, 0.2)), _axis_angle(1, -walker.tilt_rad)),
                    _axis_angle(2, -np.pi / 2))
    stride = np.deg2rad([rng.uniform(*r) for r in STRIDE_DEG[walker.posture]])
    step = np.deg2rad([rng.uniform(*r) for r in STEP_DEG])
    p, q = rng.uniform(0, 2 * np.pi, 3), rng.uniform(0, 2 * np.pi, 3)
    gain = walker.steadiness * walking[:, None]
    rotvec = gain * (stride * np.sin(step_phase[:, None] / 2 + p) + step * np.sin(step_phase[:, None] + q))
    q_wd = quat_mul(quat_from_rotvec(rotvec), np.broadcast_to(base, (n, 4)))
    offset = np.zeros((n, 3))
    k = 1.0 if walker.transmissibility is None else walker.transmissibility  # version 3: all of it (k = 1)
    offset[:, 2] = (k * walker.bounce_gain - 1.0) * bounce
    offset[:, :2] = k * hand_sway(step_phase, walking, rng)
    if k != 1.0:
        if trunk_sway is None:
            raise ValueError("version 4's hand needs the trunk's sway (motion.BodyMotion.trunk_sway)")
        offset[:, :2] -= (1.0 - k) * trunk_sway
    return q_wd, offset
