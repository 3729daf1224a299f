"""Walker body motion: speed, stops, turns and gait, in the world frame (z up).

Everything is built at the velocity level and is smooth (Gaussian-filtered targets), so

    a_world = d v_world / dt      (second-order central differences)
    p_world = integral of v_world (trapezoid rule)

are mutually consistent; strapdown integration of the resulting IMU reproduces ``p_world``
(tests/test_synthetic_physics.py states the tolerance).

Eight worlds (``SynthConfig.version``):

Version 8 (round seven): version 6 (not 7) with a wider spread of hands in rotation: its rocking and its shake's
rotation times a factor of 0.35-1.4 (walkers.py); the same walkers, paths, slowing and placements as version 6 otherwise.

Version 7 (round seven): version 6 with a wider spread of hands: the hand's transmissibility times a factor of
0.5-2 (walkers.py); the same walkers, paths, slowing and placements as version 6 otherwise.

Version 6 (issue "Real phones, round two", round seven): version 5 with walkers who slow in turns and keep stepping.
In a turn of rate w (rad/s) the walker goes at s(t) = v(t) / (1 + c w(t)^2) (c the walker's turn slowing,
walkers.py; the factor smoothed over TURN_SLOWING_SMOOTH_S), while the gait (cadence, step length, bounce, the gait
intensity) keeps to v(t): the steps of a turn are as many and as hard as those of a straight stretch, but they go
less far. On the real walks user 2 does just this (0.79 of the straight speed at 45-70 deg/s, 0.56 above, the
same |acc| std and cadence; walkers.py), and a model whose world walks every turn at full speed over-walks them
(docs/walking-short.md, rounds six and seven). The surge swings with the speed s walked. Every draw of version 5 is kept in
its order (c comes from a stream spawned off the walk's generator, which leaves the walk's own stream as it was): the
same walkers, paths, placements and headings as version 5.

Version 5 (issue "Real phones, round two", round five): version 4 with the surge in the inverted pendulum's phase.
The forward velocity is lowest when the centre of mass is highest (mid-stance) and highest at double support:
v_fwd = v - surge v cos(phi - SURGE_LAG_V5), with the bounce z ~ cos(phi). So the forward acceleration leads the
vertical by 90 deg - SURGE_LAG_V5 = 80 deg at the step frequency, as on all four OxIOD walks (+78 to +80 deg,
phase coherence 0.98-0.99 over 4-s walking windows, the Vicon rig's orientation; benchmarks/gait_phase.py). Versions
2-4 have v_fwd = v + surge v sin(phi + 0.6): the forward acceleration lags the vertical by about 146 deg, and a
network that tells forward from backward by this phase walks the real walks backwards (docs/walking-short.md,
round five). Every random draw is version 4's, in the same order: the same walkers, paths and placements.

Version 4: version 3 with a steadier hand: each walker's hand passes on only a part of the trunk's translation
(walkers.py, hand.py; ``BodyMotion.trunk_sway`` is what it absorbs).

Version 3 (issue "Real phones, round two"): version 2's gait, walked by version 3's walker population
(walkers.py: preferred speeds around the real walks' 0.8 m/s, the phone held flat or upright) along paths that
curve continuously (turning.py: loops, wanders, corridors, sharp turns); the hand rocks with every step and stride
(hand.py).

Version 2 (the default from 2026-12-16 to 2026-12-17; version 4 since), calibrated against real gait (tests/test_generator_calibration.py
checks it against the four OxIOD handheld walks through ckanio/data/gait.py):
- each walker has a stature h ~ U(1.55, 1.90) m and a preferred speed v_pref ~ U(0.65, 1.35) m/s; segment
  speeds are v_pref x U(0.7, 1.3) (indoor walks with a phone are slower than the 1.3-1.4 m/s of free
  outdoor walking, Bohannon 1997; the OxIOD walkers kept to 0.8 m/s);
- step length L = L_REF (h / 1.70 m) (v / 1 m/s)^0.42, times a personal factor N(1, 0.04): the power law
  of preferred step length against speed (Grieve 1968; explained by Kuo 2001, "A simple model of bipedal
  walking predicts the preferred speed-step length relationship", J Biomech Eng 123:264) scaled by stature
  (Dean 1965: step length ~ 0.41 h at normal speed). L_REF = 0.61 m gives 1.9 Hz (114 steps/min) at 1.3 m/s,
  the normal adult cadence, and 1.44 Hz at 0.8 m/s for a 1.70 m walker. Cadence f = v / L;
- vertical bounce: the inverted pendulum's rise over a step, leg length l = 0.53 h, half-angle
  asin(L / 2l), rise l (1 - cos), reduced by the knees and ankles to a factor c ~ U(0.45, 0.75) per walker
  (the pendulum overestimates the measured excursion of the centre of mass, Gard, Miff & Kuo 2004), with a
  second harmonic (the double bump of heel strike and push-off) of relative acceleration U(0.2, 0.5);
- forward surge: the velocity swings by U(0.12, 0.25) v per step, and the trunk sways sideways by
  U(0.02, 0.04) m at f/2: with the hand's own sway (placement.py) this gives the horizontal
  acceleration of real handheld walks (0.5-4 Hz RMS 0.9-1.8 m/s^2, as large as the vertical; trunk
  accelerometry puts anteroposterior RMS near 1 m/s^2 at normal speed, Moe-Nilssen 1998).
How much of this reaches the phone depends on where it is carried (placement.py: the hand damps or adds,
a thigh or a swinging arm is a lever).

Version 1 (datasets written before 2026-12-16; kept so they can be regenerated and compared), per step,
step frequency f = 1.5 .. 2.3 Hz rising with speed:
- vertical bounce of the centre of mass, displacement amplitude 0.010 + 0.010*s m, at f
  (peak vertical acceleration about 3 m/s^2 at 1.2 m/s, 6 m/s^2 at 2 m/s);
- forward surge, velocity amplitude 0.12*s m/s, at f;
- lateral sway, displacement amplitude 0.025 m, at f/2.
All three scale with a "walking" factor that fades to 0 when the walker stops, so the size of the
step-frequency acceleration carries the speed (as in real walking).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ckanio.data.synthetic.turning import path_targets
from ckanio.data.synthetic.walkers import Walker, draw_walker, with_later_figures
from ckanio.utils.arrays import cumulative_trapezoid


@dataclass
class MotionConfig:
    speed_min_m_s: float = 0.3
    """Slowest walking speed of a segment (stops are separate)."""
    speed_max_m_s: float = 2.0
    """Fastest walking speed of a segment."""
    stop_prob: float = 0.12
    """Chance that a segment is a stop (1.5-4 s standing still)."""
    sharp_turn_prob: float = 0.2
    """Chance that a segment starts with a sharp turn (60-180 deg in about 1 s)."""
    smooth_turn_prob: float = 0.35
    """Chance that a segment is a steady curve (0.1-0.5 rad/s)."""
    preferred_speed_m_s: tuple[float, float] = (0.65, 1.35)
    """Version 2: each walker's preferred speed is drawn from this range; segments vary around it."""


L_REF_M = 0.61
"""Version 2: step length of a 1.70 m walker at 1 m/s (module doc)."""
STEP_EXPONENT = 0.42
"""Version 2: L ~ v^0.42 (Grieve 1968; Kuo 2001)."""
STEP_EXPONENT_V3 = 0.7
"""Version 3: L ~ v^0.7, so cadence ~ v^0.3: the shared OxIOD walks' cadence line is 1.22 + 0.33 v Hz (v in m/s;
``workbench data realism``), a local exponent of 0.18 at 0.8 m/s, where Grieve's law gives 0.58 and spread
version 2's cadences over 1.1-1.9 Hz (real: 1.3-1.6). 0.7 sits between the two: the real walks' narrow band,
and a cadence that still rises with speed as it does over a wider range of speeds than two walkers show."""
TURN_SLOWING_SMOOTH_S = 0.3
"""Version 6: the Gaussian sigma (s) of the turn's slowing factor: a walker eases into and out of a turn's speed."""
SURGE_LAG_V5 = np.radians(10.0)
"""Version 5's surge lag behind the inverted pendulum's (rad): the real walks' forward acceleration leads the vertical
by 78-80 deg at the step frequency, the pendulum's by 90 (module doc)."""


@dataclass
class BodyMotion:
    t: np.ndarray          # (N,) s
    p_world: np.ndarray    # (N, 3) m
    v_world: np.ndarray    # (N, 3) m/s
    a_world: np.ndarray    # (N, 3) m/s^2
    heading: np.ndarray    # (N,) rad, walking direction about world z
    speed: np.ndarray      # (N,) m/s, horizontal body speed without gait surge (version 6: slowed in turns)
    step_phase: np.ndarray  # (N,) rad, 2*pi per step
    walking: np.ndarray    # (N,) 0..1, gait intensity
    bounce_z: np.ndarray | None = None
    """(N,) the centre of mass's vertical oscillation about its mean, m (version 2; placements scale it)."""
    trunk_sway: np.ndarray | None = None
    """(N, 2) the trunk's horizontal oscillation about its mean path in the walker frame (x forward, y left), m:
    the displacements whose rates are the gait's surge and lateral sway (version 2 on; version 4's hand reads it)."""
    walker: Walker | None = None
    """Version 3: who walks (walkers.py): the handheld placement reads their posture and steadiness."""
    segments: list = field(default_factory=list)
    """[{"type": "stop" | "straight" | "smooth curve" | "sharp turn", "start_s", "end_s"}, ...]: what the walker
    was asked to do (the targets before smoothing), for the drift analysis; the signals do not depend on it."""


def gaussian_smooth(x: np.ndarray, sigma_samples: float) -> np.ndarray:
    """Smooth a 1-D signal with a normalised Gaussian, edges padded with the end values."""
    if sigma_samples <= 0:
        return x.copy()
    r = int(np.ceil(4 * sigma_samples))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_samples) ** 2)
    k /= k.sum()
    xp = np.concatenate([np.full(r, x[0]), x, np.full(r, x[-1])])
    return np.convolve(xp, k, mode="valid")



def _segment_targets(n: int, rate_hz: float, cfg: MotionConfig, rng: np.random.Generator,
                     speed_draw=None):
    """Piecewise-constant speed and turn-rate targets, one segment after another, and the segments'
    types (the same random draws with or without them)."""
    speed = np.zeros(n)
    turn_rate = np.zeros(n)
    segments: list[tuple[str, int, int]] = []
    i = 0
    while i < n:
        if rng.random() < cfg.stop_prob and i > 0:
            length = int(rng.uniform(1.5, 4.0) * rate_hz)
            speed[i:i + length] = 0.0
            segments.append(("stop", i, min(n, i + length)))
            i += length
            continue
        length = int(rng.uniform(3.0, 12.0) * rate_hz)
        speed[i:i + length] = speed_draw() if speed_draw else rng.uniform(cfg.speed_min_m_s, cfg.speed_max_m_s)
        u = rng.random()
        if u < cfg.sharp_turn_prob:
            turn_len = int(rng.uniform(0.8, 1.5) * rate_hz)
            angle = rng.choice([-1.0, 1.0]) * np.deg2rad(rng.uniform(60.0, 180.0))
            turn_rate[i:i + turn_len] = angle / (turn_len / rate_hz)
            segments += [("sharp turn", i, min(n, i + turn_len)), ("straight", i + turn_len, min(n, i + length))]
        elif u < cfg.sharp_turn_prob + cfg.smooth_turn_prob:
            turn_rate[i:i + length] = rng.choice([-1.0, 1.0]) * rng.uniform(0.1, 0.5)
            segments.append(("smooth curve", i, min(n, i + length)))
        else:
            segments.append(("straight", i, min(n, i + length)))
        i += length
    return speed, turn_rate, [s for s in segments if s[2] > s[1]]


def walker_motion(duration_s: float, rate_hz: float, cfg: MotionConfig, rng: np.random.Generator,
                  version: int = 2) -> BodyMotion:
    """Simulate one walk of ``duration_s`` seconds sampled at ``rate_hz`` with gait model ``version``."""
    n = int(round(duration_s * rate_hz))
    dt = 1.0 / rate_hz
    t = np.arange(n) * dt
    speed_draw, walker = None, None
    if version >= 3:  # the walker population and the paths of walkers.py and turning.py (module doc)
        walker = draw_walker(rng, version)
        stature = walker.stature_m
        speed_target, turn_target, segs = path_targets(n, rate_hz, walker.preferred_speed_m_s, rng)
    else:
        if version == 2:
            stature = rng.uniform(1.55, 1.90)
            v_pref = rng.uniform(*cfg.preferred_speed_m_s)

            def speed_draw():
                return float(np.clip(v_pref * rng.uniform(0.7, 1.3), cfg.speed_min_m_s, cfg.speed_max_m_s))
        speed_target, turn_target, segs = _segment_targets(n, rate_hz, cfg, rng, speed_draw)
    start = int(2.0 * rate_hz)
    speed_target[:start] = 0.0  # every walk starts standing still (2 s target)
    segs = [("stop", 0, min(start, n))] + [(k, max(a, start), b) for k, a, b in segs if b > start]
    segments = [{"type": k, "start_s": round(a / rate_hz, 3), "end_s": round(b / rate_hz, 3)} for k, a, b in segs]
    speed = np.clip(gaussian_smooth(speed_target, 0.6 * rate_hz), 0.0, None)
    turn_rate = gaussian_smooth(turn_target, 0.12 * rate_hz)
    heading = rng.uniform(-np.pi, np.pi) + cumulative_trapezoid(turn_rate, dt=dt)

    walking = np.clip(speed / 0.3, 0.0, 1.0)
    walking = walking * walking * (3 - 2 * walking)  # smoothstep: gait fades out when stopping
    walked = None
    if version >= 6:  # the walker slows in turns, stepping as at full speed (module doc); a stream of its own
        walker = with_later_figures(walker, rng.spawn(1)[0], version)
        walked = speed * turn_slowing(turn_rate, walker.turn_slowing, rate_hz)
    if version >= 2:
        cadence = None if walker is None or walker.cadence_exponent is None else (
            walker.preferred_speed_m_s, walker.cadence_exponent)        # version 9 (walkers.py)
        body = _gait_v2(t, dt, speed, heading, walking, stature, rng, segments,
                        STEP_EXPONENT if version == 2 else STEP_EXPONENT_V3, pendulum_surge=version >= 5,
                        walked=walked, cadence=cadence)
        return replace(body, walker=walker)
    personal = rng.uniform(-0.1, 0.1)  # each walker has their own cadence
    step_freq = 1.5 + 0.8 * np.clip((speed - 0.3) / 1.7, 0.0, 1.0) + personal
    step_phase = 2 * np.pi * cumulative_trapezoid(step_freq, dt=dt) + rng.uniform(0, 2 * np.pi)
    omega = 2 * np.pi * step_freq

    bounce_amp = (0.010 + 0.010 * speed) * walking              # m, vertical displacement
    v_up = bounce_amp * omega * np.cos(step_phase)                # m/s
    v_fwd = speed + 0.12 * speed * walking * np.sin(step_phase + 0.6)
    v_lat = 0.025 * walking * (omega / 2) * np.cos(step_phase / 2)

    c, s = np.cos(heading), np.sin(heading)
    v_world = np.stack([c * v_fwd - s * v_lat, s * v_fwd + c * v_lat, v_up], axis=1)
    a_world = np.gradient(v_world, dt, axis=0, edge_order=2)
    p_world = cumulative_trapezoid(v_world, dt=dt)
    p_world[:, 2] += 1.0  # device carried about 1 m above the floor
    return BodyMotion(t=t, p_world=p_world, v_world=v_world, a_world=a_world, heading=heading,
                      speed=speed, step_phase=step_phase, walking=walking, segments=segments)


def turn_slowing(turn_rate: np.ndarray, c: float, rate_hz: float) -> np.ndarray:
    """(N,) version 6's speed factor 1 / (1 + c w^2) for the turn rate w (rad/s), smoothed over
    TURN_SLOWING_SMOOTH_S (module doc)."""
    return gaussian_smooth(1.0 / (1.0 + c * turn_rate ** 2), TURN_SLOWING_SMOOTH_S * rate_hz)


def _gait_v2(t, dt, speed, heading, walking, stature, rng, segments, step_exponent=STEP_EXPONENT,
             pendulum_surge: bool = False, walked: np.ndarray | None = None,
             cadence: tuple[float, float] | None = None) -> BodyMotion:
    """Version 2's gait on top of the speed and heading profiles (module doc); version 3 passes its step exponent,
    version 5 ``pendulum_surge`` (the surge in the inverted pendulum's phase), version 6 ``walked``: the speed the
    body goes at where it differs from the speed the gait keeps to (``speed``: cadence, step length, bounce);
    version 9 ``cadence`` = (v_pref, gamma): the cadence f_pref (v / v_pref)^gamma, f_pref the step exponent's
    cadence at v_pref, and the step length v / f (walkers.py)."""
    walked = speed if walked is None else walked
    personal = rng.normal(1.0, 0.04)
    v_gait = np.maximum(speed, 0.35)  # cadence while slowing to a stop: the last steps, not infinitely long ones
    step_len = L_REF_M * (stature / 1.70) * v_gait ** step_exponent * personal
    step_freq = v_gait / step_len
    if cadence is not None:
        v_pref, gamma = cadence
        f_pref = v_pref / (L_REF_M * (stature / 1.70) * v_pref ** step_exponent * personal)
        step_freq = f_pref * (v_gait / v_pref) ** gamma
        step_len = v_gait / step_freq
    step_phase = 2 * np.pi * cumulative_trapezoid(step_freq, dt=dt) + rng.uniform(0, 2 * np.pi)
    omega = 2 * np.pi * step_freq
    leg = 0.53 * stature
    rise = leg * (1 - np.cos(np.arcsin(np.clip(step_len / (2 * leg), 0, 0.9))))
    amp = 0.5 * rng.uniform(0.45, 0.75) * rise * walking   # m, displacement amplitude of the fundamental
    h2, psi2 = rng.uniform(0.2, 0.5), rng.uniform(0, 2 * np.pi)
    # z = amp (cos phi + h2/4 cos(2 phi + psi2)): the second harmonic's acceleration is h2 times the first's
    bounce = amp * (np.cos(step_phase) + h2 / 4 * np.cos(2 * step_phase + psi2))
    v_up = np.gradient(bounce, dt)
    surge = rng.uniform(0.12, 0.25)  # forward velocity swing per step, a fraction of the speed (module doc)
    if pendulum_surge:  # slowest at the top of the bounce (module doc, version 5)
        swing, sway = -np.cos(step_phase - SURGE_LAG_V5), -np.sin(step_phase - SURGE_LAG_V5)
    else:
        swing, sway = np.sin(step_phase + 0.6), -np.cos(step_phase + 0.6)
    v_fwd = walked + surge * walked * walking * swing
    lat = rng.uniform(0.02, 0.04)
    v_lat = lat * walking * (omega / 2) * np.cos(step_phase / 2)
    # the displacements of the two oscillations (amplitude and rate slowly varying: d/dt of these is v_fwd - speed
    # and v_lat to first order)
    trunk_sway = np.stack([surge * walked * walking * sway / omega,
                           lat * walking * np.sin(step_phase / 2)], axis=1)
    c, s = np.cos(heading), np.sin(heading)
    v_world = np.stack([c * v_fwd - s * v_lat, s * v_fwd + c * v_lat, v_up], axis=1)
    a_world = np.gradient(v_world, dt, axis=0, edge_order=2)
    p_world = cumulative_trapezoid(v_world, dt=dt)
    p_world[:, 2] += 1.0
    return BodyMotion(t=t, p_world=p_world, v_world=v_world, a_world=a_world, heading=heading, speed=walked,
                      step_phase=step_phase, walking=walking, bounce_z=bounce, trunk_sway=trunk_sway,
                      segments=segments)
