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

Only the handheld placement reads posture, steadiness and transmissibility (the two users' data are handheld); the
others follow version 2's geometry.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

SPEED_MEDIAN_M_S = 0.85
SPEED_LOG_SD = 0.22
SPEED_RANGE_M_S = (0.45, 1.6)
FLAT_TILT_DEG = (15.0, 45.0)
UPRIGHT_TILT_DEG = (65.0, 90.0)
STEADINESS = (0.6, 1.4)
BOUNCE_GAIN = (0.9, 2.6)
TRANSMISSIBILITY = (0.3, 1.0)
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

    def to_dict(self) -> dict:
        d = asdict(self)
        if d["transmissibility"] is None:  # version 3's walkers are written as they were
            d.pop("transmissibility")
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
