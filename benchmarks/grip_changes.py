"""How far a phone's tilt moves within one grip and at a placement change: what ckanio/eval/grip.py's threshold sits
between.

    a_k = ckanio.eval.grip.tilt_change: the angle (deg) between the phone's mean tilt (the world's up seen from the
          device) over the 2 s before window k and over the 2 s after it

Per real OxIOD hand-held walk (one grip each) its maximum and 99th percentile; over a synthetic world's walks (the
phone put elsewhere every 15-45 s) the largest a_k farther than 2 s from every placement change, and at each change
the largest a_k within 2 s of it: how many exceed the threshold, and the smallest. Also the cuts grip_segments makes
and how many fall within 2 s of a true change (hits) or not (false).

    python benchmarks/grip_changes.py [--version 6] [--walks 30] [--out benchmarks/grip_changes.json]   # ~30 s

Needs ../shared/data/oxiod_handheld for the real rows (without it, only the synthetic ones).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
WINDOW, STRIDE, RATE_HZ = 200, 10, 200.0
NEAR_S = 2.0


def windows(seq) -> tuple[np.ndarray, np.ndarray]:
    """The evaluation's windows of a walk at 200 Hz: (starts (K,), centre times (K,) s)."""
    starts = np.arange(0, len(seq.t) - WINDOW - 1, STRIDE)
    return starts, seq.t[starts + WINDOW // 2]


def real_rows() -> dict:
    from ckanio.data.dataset import load_dataset
    from ckanio.eval.grip import grip_segments, tilt_change
    out = {}
    for seq in load_dataset(f"oxiod:{REAL}", rate_hz=RATE_HZ):
        starts, tau = windows(seq)
        a = tilt_change(seq.q_world_device, starts, WINDOW, tau)
        out[seq.name] = {"max_deg": float(a.max()), "p99_deg": float(np.percentile(a, 99)),
                         "cuts": int(grip_segments(seq.q_world_device, starts, WINDOW, tau).max())}
    return out


def synthetic_rows(version: int, walks: int, root: Path) -> dict:
    from ckanio.data.dataset import load_dataset
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.eval.grip import THRESHOLD_DEG, grip_segments, tilt_change
    write_dataset(root, walks, 0, SynthConfig.of(version, duration_s=120.0))
    at, away, hits, false = [], [], 0, 0
    for seq in load_dataset(f"synthetic:{root}"):
        starts, tau = windows(seq)
        a = tilt_change(seq.q_world_device, starts, WINDOW, tau)
        changes = [p["start_s"] for p in seq.meta["placements"][1:]]
        near = np.zeros(len(tau), bool)
        for t0 in changes:
            k = np.abs(tau - t0) <= NEAR_S
            near |= k
            at.append(float(a[k].max()) if k.any() else 0.0)
        if (~near).any():
            away.append(float(a[~near].max()))
        seg = grip_segments(seq.q_world_device, starts, WINDOW, tau)
        for c in np.flatnonzero(np.diff(seg)) + 1:
            if any(abs(tau[c] - t0) <= NEAR_S for t0 in changes):
                hits += 1
            else:
                false += 1
    at_arr = np.array(at)
    return {"walks": walks, "placement_changes": len(at), "threshold_deg": THRESHOLD_DEG,
            "changes_over_threshold": int((at_arr > THRESHOLD_DEG).sum()), "smallest_change_deg": float(at_arr.min()),
            "max_away_from_changes_deg": float(max(away)), "cuts_at_changes": hits, "cuts_elsewhere": false}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--version", type=int, default=6)
    p.add_argument("--walks", type=int, default=30)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "grip_changes.json")
    a = p.parse_args()
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="ckanio-grip-") as tmp:
        synthetic = synthetic_rows(a.version, a.walks, Path(tmp) / "walks")
    out = {"date": time.strftime("%Y-%m-%d"), "version": a.version, "synthetic": synthetic,
           "real": real_rows() if REAL.is_dir() else {}, "seconds": round(time.monotonic() - t0, 1)}
    print(json.dumps({k: out[k] for k in ("synthetic", "real")}, indent=1))
    a.out.write_text(json.dumps(stamp(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
