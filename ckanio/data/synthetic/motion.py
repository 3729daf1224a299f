"""Walker body motion: speed, stops, turns and gait, in the world frame (z up).

Everything is built at the velocity level and is smooth (Gaussian-filtered targets), so

    a_world = d v_world / dt      (second-order central differences)
    p_world = integral of v_world (trapezoid rule)

are mutually consistent; strapdown integration of the resulting IMU reproduces ``p_world``
(tests/test_synthetic_physics.py states the tolerance).

Gait model (per step, step frequency f = 1.5 .. 2.3 Hz rising with speed):
- vertical bounce of the centre of mass, displacement amplitude 0.010 + 0.010*s m, at f
  (peak vertical acceleration about 3 m/s^2 at 1.2 m/s, 6 m/s^2 at 2 m/s);
- forward surge, velocity amplitude 0.12*s m/s, at f;
- lateral sway, displacement amplitude 0.025 m, at f/2.
All three scale with a "walking" factor that fades to 0 when the walker stops, so the size of the
step-frequency acceleration carries the speed (as in real walking).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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


@dataclass
class BodyMotion:
    t: np.ndarray          # (N,) s
    p_world: np.ndarray    # (N, 3) m
    v_world: np.ndarray    # (N, 3) m/s
    a_world: np.ndarray    # (N, 3) m/s^2
    heading: np.ndarray    # (N,) rad, walking direction about world z
    speed: np.ndarray      # (N,) m/s, horizontal body speed without gait surge
    step_phase: np.ndarray  # (N,) rad, 2*pi per step
    walking: np.ndarray    # (N,) 0..1, gait intensity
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



def _segment_targets(n: int, rate_hz: float, cfg: MotionConfig, rng: np.random.Generator):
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
        speed[i:i + length] = rng.uniform(cfg.speed_min_m_s, cfg.speed_max_m_s)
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


def walker_motion(duration_s: float, rate_hz: float, cfg: MotionConfig, rng: np.random.Generator) -> BodyMotion:
    """Simulate one walk of ``duration_s`` seconds sampled at ``rate_hz``."""
    n = int(round(duration_s * rate_hz))
    dt = 1.0 / rate_hz
    t = np.arange(n) * dt
    speed_target, turn_target, segs = _segment_targets(n, rate_hz, cfg, rng)
    start = int(2.0 * rate_hz)
    speed_target[:start] = 0.0  # every walk starts standing still (2 s target)
    segs = [("stop", 0, min(start, n))] + [(k, max(a, start), b) for k, a, b in segs if b > start]
    segments = [{"type": k, "start_s": round(a / rate_hz, 3), "end_s": round(b / rate_hz, 3)} for k, a, b in segs]
    speed = np.clip(gaussian_smooth(speed_target, 0.6 * rate_hz), 0.0, None)
    turn_rate = gaussian_smooth(turn_target, 0.12 * rate_hz)
    heading = rng.uniform(-np.pi, np.pi) + cumulative_trapezoid(turn_rate, dt=dt)

    walking = np.clip(speed / 0.3, 0.0, 1.0)
    walking = walking * walking * (3 - 2 * walking)  # smoothstep: gait fades out when stopping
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
