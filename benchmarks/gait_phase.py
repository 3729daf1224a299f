"""The gait's forward-vertical phase (ckanio/data/gait_phase.py) of the real OxIOD walks and of the synthetic worlds'
hand-held walkers: how far the forward acceleration leads the vertical at the step frequency. Real walkers lead by
about 90 deg (the inverted pendulum); generator versions 2-4 lag by about 146 deg, version 5 follows the real walks.

    python benchmarks/gait_phase.py [--versions 4 5] [--walks 12] [--out benchmarks/gait_phase.json]

Real walks on the Vicon rig's orientation (``oxiod-rig``: drift-free, so the world frame's yaw is Vicon's) and on the
phone's own (``oxiod``); each synthetic world: ``--walks`` walks of 120 s with the phone in the hand only, seed 0.
Per walk the phase (deg), its coherence and its window count; per dataset the circular mean of the walks' phases.
About 30 s on 2 cores. Needs ../shared/data/oxiod_handheld (exits 2 without it).
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)
from sim_to_real import REAL, ROOT  # noqa: E402  (the four real walks, as the other real-walk benchmarks find them)


def dataset_phases(spec: str) -> dict:
    from ckanio.data.dataset import load_dataset
    from ckanio.data.gait_phase import sequence_surge_phase
    walks = {s.name: sequence_surge_phase(s) for s in load_dataset(spec, rate_hz=200.0)}
    mean = np.mean([np.exp(1j * np.radians(w["phase_deg"])) for w in walks.values() if w["windows"]])
    return {"walks": walks, "phase_deg": float(np.degrees(np.angle(mean))), "coherence": float(abs(mean))}


REAL_ORIENTATIONS = {"rig": "oxiod-rig", "phone": "oxiod"}
"""The real walks' orientations every study reads: {label: OxIOD kind}."""


def study(description: str, measure, versions: list[int], out_name: str, prefix: str,
          orientations: dict[str, str] | None = None) -> dict | None:
    """The command line this script and device_heading.py share (--versions, --walks, --out): {dataset: measure(spec)}
    for the real walks on the rig's and the phone's orientation (``orientations``: more, {label: kind}) and, per
    generator version, --walks synthetic walks of
    120 s with the phone in the hand only (seed 0, in a temporary folder), stamped and written to --out; None (the
    reason printed) where the real walks or a version are missing."""
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.data.synthetic.versions import VERSION_CONFIGS
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--versions", type=int, nargs="+", default=versions)
    p.add_argument("--walks", type=int, default=12)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / out_name)
    a = p.parse_args()
    bad = [v for v in a.versions if v not in VERSION_CONFIGS]
    why = (f"{REAL}: not found (the four OxIOD walks); nothing was run" if not REAL.is_dir() else
           f"--versions: unknown generator version(s) {bad} (known: {sorted(VERSION_CONFIGS)})" if bad else None)
    if why:
        print(why, file=sys.stderr)
        return None
    t0 = time.monotonic()
    datasets = {f"real ({label} orientation)": measure(f"{kind}:{REAL}")
                for label, kind in {**REAL_ORIENTATIONS, **(orientations or {})}.items()}
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        for v in a.versions:
            data = write_dataset(Path(tmp) / f"v{v}", a.walks, 0, SynthConfig.of(v, duration_s=120.0, placements=("handheld",)))
            datasets[f"synthetic v{v}, hand-held"] = measure(f"synthetic:{data}")
    out = {"date": time.strftime("%Y-%m-%d"), "datasets": datasets, "seconds": round(time.monotonic() - t0, 1)}
    a.out.write_text(json.dumps(stamp(out), indent=1) + "\n")
    return out


def main() -> int:
    out = study(__doc__.splitlines()[0], dataset_phases, [4, 5], "gait_phase.json", "ckanio-gait-phase-")
    if out is None:
        return 2
    for name, d in out["datasets"].items():
        print(f"{name}: {d['phase_deg']:+.0f} deg (coherence {d['coherence']:.2f}); walks "
              + ", ".join(f"{w['phase_deg']:+.0f}" for w in d["walks"].values()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
