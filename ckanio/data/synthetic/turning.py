"""Version 3's paths: speed and turn-rate targets that curve continuously, as walks indoors do (rooms, corridors,
loops), with straight stretches, sharp turns and stops (issue "Real phones, round two").

Version 2's walker went straight half of the time: half of its 4-s windows turn under 5 deg/s, where the four shared
OxIOD walks turn 20-35 deg/s most of the time (window turn rate p50 24, p90 37 deg/s: a Vicon room walked in loops).
Version 3 draws segments of 3-12 s, each one of

    stop          1.5-4 s standing still                                                      (prob. STOP_PROB)
    loop          a steady curve of U(12, 45) deg/s, one sign, modulated by +-30 % (walking round a room)
    wander        a turn rate that drifts: Ornstein-Uhlenbeck, std WANDER_STD_DEG_S, correlation WANDER_TAU_S
    straight      a corridor: 0 deg/s plus a 3 deg/s wander, entered by a sharp turn (60-180 deg in 0.8-1.5 s)
                  with probability SHARP_TURN_PROB

with probabilities SEGMENT_PROBS (loop, wander, straight). The segment types written to the manifest are version 2's
(loops and wanders are "smooth curve"s) so the drift analysis reads them alike. Segment speeds are the walker's
preferred speed times U(0.8, 1.2) (walkers.py).
"""

from __future__ import annotations

import numpy as np

STOP_PROB = 0.10
SEGMENT_PROBS = {"loop": 0.45, "wander": 0.30, "straight": 0.25}
LOOP_DEG_S = (12.0, 45.0)
WANDER_STD_DEG_S = 25.0
WANDER_TAU_S = 2.5
STRAIGHT_WANDER_DEG_S = 3.0
SHARP_TURN_PROB = 0.5
SEGMENT_S = (3.0, 12.0)


def _ou(n: int, rate_hz: float, std: float, tau_s: float, rng: np.random.Generator) -> np.ndarray:
    """(n,) a stationary Ornstein-Uhlenbeck process of the given std and correlation time, drawn at 10 Hz and
    interpolated (smooth at the sample rate)."""
    step = max(1, int(rate_hz / 10))
    m = n // step + 2
    a = np.exp(-step / rate_hz / tau_s)
    z = rng.normal(size=m)
    x = np.empty(m)
    x[0] = std * z[0]
    for i in range(1, m):
        x[i] = a * x[i - 1] + std * np.sqrt(1 - a * a) * z[i]
    return np.interp(np.arange(n) / step, np.arange(m), x)


def path_targets(n: int, rate_hz: float, preferred_speed_m_s: float, rng: np.random.Generator):
    """Speed (m/s) and turn-rate (rad/s) targets, (n,) each, and the segments [(type, start, end) in samples]."""
    speed = np.zeros(n)
    turn = np.zeros(n)
    segments: list[tuple[str, int, int]] = []
    kinds, probs = list(SEGMENT_PROBS), np.array(list(SEGMENT_PROBS.values()))
    i = 0
    while i < n:
        if i > 0 and rng.random() < STOP_PROB:
            length = int(rng.uniform(1.5, 4.0) * rate_hz)
            segments.append(("stop", i, min(n, i + length)))
            i += length
            continue
        length = int(rng.uniform(*SEGMENT_S) * rate_hz)
        end = min(n, i + length)
        speed[i:end] = preferred_speed_m_s * rng.uniform(0.8, 1.2)
        kind = kinds[int(rng.choice(len(kinds), p=probs / probs.sum()))]
        if kind == "loop":
            base = rng.choice([-1.0, 1.0]) * np.deg2rad(rng.uniform(*LOOP_DEG_S))
            turn[i:end] = base * (1 + 0.3 * np.clip(_ou(end - i, rate_hz, 1.0, 3.0, rng), -1.5, 1.5))
            segments.append(("smooth curve", i, end))
        elif kind == "wander":
            turn[i:end] = np.deg2rad(_ou(end - i, rate_hz, WANDER_STD_DEG_S, WANDER_TAU_S, rng))
            segments.append(("smooth curve", i, end))
        else:
            j = i
            if rng.random() < SHARP_TURN_PROB:
                turn_len = int(rng.uniform(0.8, 1.5) * rate_hz)
                angle = rng.choice([-1.0, 1.0]) * np.deg2rad(rng.uniform(60.0, 180.0))
                turn[i:min(n, i + turn_len)] = angle / (turn_len / rate_hz)
                segments.append(("sharp turn", i, min(n, i + turn_len)))
                j = min(n, i + turn_len)
            turn[j:end] = np.deg2rad(_ou(end - j, rate_hz, STRAIGHT_WANDER_DEG_S, WANDER_TAU_S, rng)) if end > j else 0
            segments.append(("straight", j, end))
        i += length
    return speed, turn, [s for s in segments if s[2] > s[1]]
