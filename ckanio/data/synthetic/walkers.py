"""Version 3's walker population: who walks, how fast, and how they hold the phone (issue "Real phones, round two").

Each walk draws one :class:`Walker`. The figures are read from the four shared OxIOD handheld walks (two users,
16 min; ``workbench data realism``) where they say something, from the gait literature where they do not:

- stature h ~ U(1.55, 1.90) m (as version 2);
- preferred speed: log-normal, median 0.85 m/s, log-sd 0.22, clipped to 0.45-1.6 m/s (10-90 %: 0.64-1.13 m/s): the
  real walks keep to 0.65-0.87 m/s, indoor phone walks are slower than free walking (Bohannon 1997: 1.3-1.4 m/s),
  and the spread stays so that a model sees brisk walkers too;
- posture, half and half: the phone held **flat**, screen up and tilted 15-45 deg towards the face (OxIOD user 1:
  the up axis in the device frame is (0.01, 0.40, 0.91), 24 deg), or **upright**, 65-90 deg (user 2: (0.06, 0.98,
  0.00), about 85 deg);
- hand steadiness: one factor U(0.6, 1.4) on every rocking amplitude of the hand (ckanio/data/synthetic/hand.py);
- how the hand passes the body's bounce on, a gain U(0.9, 2.6) (version 2's range; version 2 drew it anew each time
  the phone was re-seated, so one walker's step amplitude, and with it Weinberg's K, changed within a walk).

Version 4 adds one draw, the hand's **transmissibility** k ~ U(0.3, 1.0): how much of the trunk's translation the
phone in the hand follows (hand.py). A phone held out to be read is carried steadily: OxIOD user 1 walks at 0.8 m/s
with 0.98 m/s^2 of horizontal and 0.84 m/s^2 of vertical world-frame acceleration (std over 2-s windows), user 2 at
the same speed with 2.28 and 2.21, and version 3's handheld walkers at that speed showed 1.3-2.9 and 1.0-3.7: no
version 3 walker was as steady as user 1, so a model trained there read user 1's quiet hand as a slow walk (0.4 of
the true distance). k spreads the acceleration per step over a wider band than the speed does, so that the step
amplitude alone no longer tells the speed.

Version 6 adds the walker's **turn slowing** c ~ U(0, 0.4) (rad/s)^-2: in a turn of rate w the walker goes at
v / (1 + c w^2) of their speed v, while their steps keep the cadence and the bounce of v (motion.py). It is read from
the shared walks (benchmarks/speed_cues_v6.json, ``speed_by_turn``: 1-s windows, the Vicon speed against the
world-z gyro): user 2 goes at 0.93 / 0.79 / 0.56 of the straight speed at 20-45 / 45-70 / over 70 deg/s (c
0.25-0.4) with the same |acc| std and cadence (``gait_by_turn``: 2.12 and 2.03 m/s^2, 1.56 and 1.53 Hz straight and
at 35-60 deg/s), user 1 at 1.01 / 0.94 / 0.94 (c about 0.06); version 6's walkers at 0.96 / 0.86 / 0.84. Drawn from
a stream of its own (motion.py), so version 6's walkers are version 5's with this one figure added.

Version 7 widens how much of the gait the hand passes on: its transmissibility is version 6's k times a spread
m, log-uniform over HAND_SPREAD = 0.5-2 (so k m spans 0.15-2: a phone held out steadily, or an arm that bounces
with the steps). At the same speed (0.8 m/s) the two OxIOD users' |acc| std differ by 2.5x (0.81-0.87 against
2.12-2.14 m/s^2), where version 6's hand-held walkers at that speed put them at the 11-16th and the 97-98th
percentile: two walkers drawn from the real population would rarely sit at both ends, and a model trained there
reads user 1's quiet hand as a slow walk (benchmarks/amplitude_probe_v6.json: the acceleration scaled by 1.5 takes
its distance from 0.76-0.82 to 1.01-1.04). Drawn after the turn slowing from the same stream of its own
(motion.py): version 7's walkers are version 6's with this one figure added. Measured, it did not pay: the v7-trained model still reads
user 1 by the amplitude and ties v6's (docs/walking-short.md, round seven); v7 is kept so that the figure can be
made again.

Version 8 branches from version 6 (not 7): a wider spread of hands in rotation. Its rocking (the steadiness) and the
rotation of its shake are both times r, log-uniform over ROTATION_SPREAD = 0.35-1.4. OxIOD user 1's straight-walking
|gyro| RMS (0.45-0.53 rad/s) sits at the 1st-3rd percentile of version 6's hand-held walkers (user 2's at the
51st-56th; benchmarks/speed_cues_v6.json), and the v6-trained model walks user 1 further the more the phone rocks
(benchmarks/amplitude_probe_v6.json: gyro x 0 walks 0.55 of the distance, x 2 0.81, as recorded 0.76). 0.35-1.4
puts user 1 at the 16-24th and user 2 at the 83-86th percentile (0.35-1 would put user 2 at the 91-95th). Drawn
second from version 6's stream of its own, after the turn slowing (motion.py). Measured (docs/walking-short.md, round seven): the
v8-trained polar head with heading fusion walks 0.83/0.88 of user 1's two walks (v6 0.76/0.81), and a phone that does
not turn at all walks 0.71 of user 1's first (v6 0.55): the rocking weighs less. But v8 fails one of the issue's realism
bounds: its step-band |gyro| power is 0.30x the real walks' (the bound is within 2x; v6 0.70x), whose average is
user 2's rocking; wider ranges that keep the bound (0.5-2: 0.58x, screened on 30 walks) leave user 1 at the
3rd-11th percentile again. So v8 is a measurement, not a candidate default.

Version 9 branches from version 6 (not 7 or 8): walkers who change their speed within a walk by their step length
more than by their cadence. Versions 3-8 tie a walker's cadence to the speed of the moment (L ~ v^0.7, so f ~ v^0.3):
inside one placement of a version 6 walk, 5-s blocks, the cadence follows the speed as closely as the bounce does
(correlation 0.82 against 0.85, hand-held; benchmarks/within_walk_cues.json), while on the four OxIOD walks it hardly
follows it (0.22-0.33) and the vertical bounce does (0.40-0.84; user 2 walks faster with longer steps at one cadence).
A model trained where the cadence carries every change reads a walker who keeps it as one speed. Version 9's walker
steps at f = f_pref (v / v_pref)^gamma, f_pref version 6's cadence at their preferred speed v_pref and gamma drawn
U(CADENCE_EXPONENT) per walker (0: one cadence, the step length carries the whole change; version 6 is 0.3); the step
length is v / f. Between walkers the cadence still rises with the preferred speed as in version 6. Drawn from version
6's stream of its own, after the turn slowing (motion.py): version 9's walkers are version 6's with this figure added.
Measured on the same 30 walks: its hand-held cadence follows the speed at 0.50, the bounce at 0.83 (v6 0.82 and 0.85;
benchmarks/within_walk_cues_v9.json); its realism distances are v6's to a few per cent (benchmarks/realism_v9.json).

Only the handheld placement reads posture, steadiness and transmissibility (the two users' data are handheld); the
others follow version 2's geometry.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

SPEED_MEDIAN_M_S = 0.85
SPEED_LOG_SD = 0.22
SPEED_RANGE_M_S = (0.45, 1.6)
FLAT_TILT_DEG = (15.0, 45.0)
UPRIGHT_TILT_DEG = (65.0, 90.0)
STEADINESS = (0.6, 1.4)
BOUNCE_GAIN = (0.9, 2.6)
TRANSMISSIBILITY = (0.3, 1.0)
TURN_SLOWING = (0.0, 0.4)
"""Version 6: the range of a walker's turn slowing c, (rad/s)^-2 (module doc)."""
HAND_SPREAD = (0.5, 2.0)
"""Version 7: the range of the log-uniform factor m on the hand's transmissibility (module doc)."""
ROTATION_SPREAD = (0.35, 1.4)
"""Version 8: the range of the log-uniform factor r on the hand's rotation: its rocking and its shake (module doc)."""
CADENCE_EXPONENT = (0.0, 0.15)
"""Version 9: the range of a walker's gamma, f = f_pref (v / v_pref)^gamma within the walk (module doc)."""
POSTURES = ("flat", "upright")


@dataclass(frozen=True)
class Walker:
    stature_m: float
    preferred_speed_m_s: float
    posture: str
    """"flat" or "upright": how the phone is held in front (handheld placement)."""
    tilt_rad: float
    """The phone's tilt from horizontal about the walker's lateral axis, top of the screen raised."""
    steadiness: float
    """Gain on every rocking amplitude of the hand (1: the population's middle)."""
    bounce_gain: float
    """How much of the body's vertical bounce the hand passes on (1: all of it; hand.py)."""
    transmissibility: float | None = None
    """Version 4: how much of the trunk's translation the hand passes on, on top of ``bounce_gain`` (hand.py);
    None in version 3 (all of it)."""
    turn_slowing: float | None = None
    """Version 6: c, (rad/s)^-2: in a turn of rate w the walker goes at 1 / (1 + c w^2) of their speed, stepping as
    at the full speed (module doc); None before version 6 (no slowing)."""
    hand_spread: float | None = None
    """Version 7: the factor m already in ``transmissibility`` (module doc); None elsewhere."""
    rotation_spread: float | None = None
    """Version 8: the factor r on the hand's rotation, already in ``steadiness`` (the rocking) and read by the shake
    (placement.hand_rotation); None elsewhere."""
    cadence_exponent: float | None = None
    """Version 9: gamma, the walker's cadence within the walk f_pref (v / v_pref)^gamma (module doc); None elsewhere
    (the cadence of versions 3-8 goes as v^0.3)."""

    def to_dict(self) -> dict:
        d = asdict(self)
        # older walkers are written as they were
        for key in ("transmissibility", "turn_slowing", "hand_spread", "rotation_spread", "cadence_exponent"):
            if d[key] is None:
                d.pop(key)
        return d


def draw_walker(rng: np.random.Generator, version: int = 3) -> Walker:
    """One walker of the population (module doc); six draws from ``rng`` in a fixed order, a seventh from version 4."""
    stature = float(rng.uniform(1.55, 1.90))
    speed = float(np.clip(SPEED_MEDIAN_M_S * np.exp(SPEED_LOG_SD * rng.normal()), *SPEED_RANGE_M_S))
    posture = POSTURES[int(rng.random() < 0.5)]
    tilt = float(np.deg2rad(rng.uniform(*(FLAT_TILT_DEG if posture == "flat" else UPRIGHT_TILT_DEG))))
    steadiness = float(rng.uniform(*STEADINESS))
    bounce_gain = float(rng.uniform(*BOUNCE_GAIN))
    k = float(rng.uniform(*TRANSMISSIBILITY)) if version >= 4 else None
    return Walker(stature, speed, posture, tilt, steadiness, bounce_gain, k)


def with_later_figures(walker: Walker, aux: np.random.Generator, version: int) -> Walker:
    """Version 6 on: ``walker`` with the figures drawn from the walk's stream of its own (``aux``, spawned off the
    walk's generator, which leaves that stream as it was): the turn slowing, then version 7's hand spread or
    version 8's rotation spread or version 9's cadence exponent (v8 and v9 branch from v6; module doc)."""
    walker = replace(walker, turn_slowing=float(aux.uniform(*TURN_SLOWING)))
    if version == 7:
        m = float(np.exp(aux.uniform(*np.log(HAND_SPREAD))))
        return replace(walker, transmissibility=walker.transmissibility * m, hand_spread=m)
    if version == 9:
        return replace(walker, cadence_exponent=float(aux.uniform(*CADENCE_EXPONENT)))
    if version >= 8:
        r = float(np.exp(aux.uniform(*np.log(ROTATION_SPREAD))))
        return replace(walker, steadiness=walker.steadiness * r, rotation_spread=r)
    return walker
