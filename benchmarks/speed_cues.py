"""Where each real walk's speed cues lie in a synthetic world: cadence and step amplitude at the walk's own speed.

A model that reads the walking speed from the step's amplitude or from the cadence can only be right on a real walker
whose amplitude and cadence at that speed the synthetic walkers share. Per real OxIOD handheld walk, from the gait
statistics of ckanio/data/gait.py (4-s windows every 2 s):

    speed_m_s, step_hz, acc_std_m_s2       the walk's medians over its walking windows
    step_hz_percentile                      where its step_hz lies among the world's hand-held walking windows of the
                                            same speed (within SPEED_BAND_M_S): 50 = a typical synthetic walker,
                                            under 10 = steps longer than nine synthetic walkers in ten
    acc_std_percentile                      the same for the |acc| std (the step's amplitude)
    step_length_m                           speed / step_hz; the world's median at that speed beside it

    python benchmarks/speed_cues.py [--version 4] [--walks 30]      # under a minute on 2 cores

Writes benchmarks/speed_cues.json. Needs ../shared/data/oxiod_handheld. Diagnosis for issue "Real phones, round two"
(docs/real-walks.md, "Round four").
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
import tempfile
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
SPEED_BAND_M_S = 0.1


def percentile_of(x: float, sample: np.ndarray) -> float:
    """The share of ``sample`` below x, in per cent (ties count half)."""
    return float(100.0 * ((sample < x).mean() + 0.5 * (sample == x).mean()))


def cues(real, world) -> dict:
    """{walk: figures} of the module doc; ``real`` {walk: GaitWindows}, ``world`` one GaitWindows (hand-held only)."""
    ok = world.walking & np.isfinite(world.step_hz)
    out = {}
    for name, g in real.items():
        w = g.walking & np.isfinite(g.step_hz)
        speed, step, acc = (float(np.median(a[w])) for a in (g.speed_m_s, g.step_hz, g.acc_std_m_s2))
        near = ok & (np.abs(world.speed_m_s - speed) <= SPEED_BAND_M_S)
        out[name] = {"speed_m_s": speed, "step_hz": step, "acc_std_m_s2": acc, "step_length_m": speed / step,
                     "world_windows_at_this_speed": int(near.sum()),
                     "world_step_hz_median": float(np.median(world.step_hz[near])),
                     "world_step_length_m_median": float(np.median(world.speed_m_s[near] / world.step_hz[near])),
                     "world_acc_std_median_m_s2": float(np.median(world.acc_std_m_s2[near])),
                     "step_hz_percentile": percentile_of(step, world.step_hz[near]),
                     "acc_std_percentile": percentile_of(acc, world.acc_std_m_s2[near])}
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--version", type=int, default=4, help="the synthetic generator version")
    p.add_argument("--walks", type=int, default=30, help="synthetic walks of 120 s (seed 0: the demo's world)")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "speed_cues.json")
    a = p.parse_args()
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    from ckanio.data.dataset import load_dataset
    from ckanio.data.gait import GaitWindows, gait_windows
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    with tempfile.TemporaryDirectory(prefix="ckanio-speed-cues-") as tmp:
        data = write_dataset(Path(tmp) / "world", a.walks, 0, SynthConfig.of(a.version, duration_s=120.0))
        world = GaitWindows.concat([gait_windows(s) for s in load_dataset(f"synthetic:{data}")])
    handheld = world.placement == "handheld"
    world = GaitWindows(*(getattr(world, f)[handheld] for f in GaitWindows.__dataclass_fields__))
    real = {s.name: gait_windows(s) for s in load_dataset(f"oxiod:{REAL}")}
    res = {"world": f"generator v{a.version}, {a.walks} walks of 120 s, seed 0, hand-held walking windows",
           "speed_band_m_s": SPEED_BAND_M_S, "walks": cues(real, world)}
    (a.out).write_text(json.dumps(stamp(res), indent=1) + "\n")
    for name, r in res["walks"].items():
        print(f"{name}: {r['speed_m_s']:.2f} m/s, {r['step_hz']:.2f} Hz (world {r['world_step_hz_median']:.2f}, "
              f"percentile {r['step_hz_percentile']:.0f}), step {r['step_length_m']:.2f} m "
              f"(world {r['world_step_length_m_median']:.2f}), |acc| std {r['acc_std_m_s2']:.2f} "
              f"(world {r['world_acc_std_median_m_s2']:.2f}, percentile {r['acc_std_percentile']:.0f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
