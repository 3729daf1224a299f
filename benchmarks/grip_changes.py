"""How far a phone's tilt moves within one grip and at a placement change: what ckanio/eval/grip.py's threshold sits
between.

    a_k = ckanio.eval.grip.tilt_change: the angle (deg) between the phone's mean tilt (the world's up seen from the
          device) over the 2 s before window k and over the 2 s after it

Per real OxIOD hand-held walk (one grip each) its maximum and 99th percentile; over a synthetic world's walks (the
phone put elsewhere every 15-45 s) the largest a_k farther than 2 s from every placement change, and at each change
the largest a_k within 2 s of it: how many exceed the threshold, and the smallest. Also the cuts grip_segments makes
and how many fall within 2 s of a true change (hits) or not (false).

    python benchmarks/grip_changes.py [--version 6] [--walks 30] [--run RUN] [--out benchmarks/grip_changes.json]
                                                  # ~30 s; with --run 3 min, written to benchmarks/grip_changes_hold.json

``--run RUN`` adds the same for the hold (ckanio.eval.grip.hold_change: the halves applied to the run's own
directions against the phone's heading, read from ``workbench infer RUN --heading-fusion walk`` on the real walks and
on the synthetic ones): can the model show a grip change the tilt does not? Per real walk its maximum and 99th
percentile; on the synthetic walks the largest away from the changes, and at the changes the tilt misses (a_k under
the threshold everywhere within 2 s) the largest within 2 s, beside the real walks' maximum.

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


def hold_rows(run: Path, data: str, tmp: Path, tag: str) -> dict:
    """{walk: (hold_change (K,), tau (K,), tilt_change (K,), the walk)} of ``run``'s inference on ``data`` with one hold per walk
    (the model's own velocities and the phone's heading, as predictions.h5 keeps them)."""
    import subprocess
    from ckanio.data.dataset import load_dataset
    from ckanio.eval.grip import hold_change, tilt_change
    from ckanio.eval.heading_fusion import fused_phone_heading
    from ckanio.storage.run_folder import read_config, read_predictions
    out_dir = tmp / f"infer-{tag}"
    subprocess.run([sys.executable, "-m", "workbench", "infer", str(run), "--data", data, "--heading-fusion", "walk",
                    "--out", str(out_dir), "--quiet"], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    seqs = {s.name: s for s in load_dataset(data, rate_hz=RATE_HZ)}
    window = int(read_config(run)["windows"]["window"])
    rows = {}
    for name, p in read_predictions(out_dir).items():
        psi = fused_phone_heading(p["v_pred"], p["heading_hold"])
        rows[name] = (hold_change(p["v_model"], psi, p["t_window"]), p["t_window"],
                      tilt_change(seqs[name].q_world_device, p["window_start"], window, p["t_window"]), seqs[name])
    return rows


def hold_summary(run: Path, synthetic_root: Path, tmp: Path) -> dict:
    """The hold-change rows of the module doc."""
    from ckanio.eval.grip import THRESHOLD_DEG
    real = {n: {"max_deg": float(b.max()), "p99_deg": float(np.percentile(b, 99))}
            for n, (b, _, _, _) in (hold_rows(run, f"oxiod:{REAL}", tmp, "real").items() if REAL.is_dir() else [])}
    away, missed = [], []
    for name, (b, tau, a, seq) in hold_rows(run, f"synthetic:{synthetic_root}", tmp, "synthetic").items():
        near = np.zeros(len(tau), bool)
        for t0 in (q["start_s"] for q in seq.meta["placements"][1:]):
            k = np.abs(tau - t0) <= NEAR_S
            near |= k
            if k.any() and a[k].max() <= THRESHOLD_DEG:
                missed.append(float(b[k].max()))
        if (~near).any():
            away.append(float(b[~near].max()))
    real_max = max((r["max_deg"] for r in real.values()), default=float("nan"))
    return {"run": run.name, "real": real, "real_max_deg": real_max,
            "synthetic_max_away_from_changes_deg": float(max(away)),
            "synthetic_p99_of_walk_maxima_away_deg": float(np.percentile(away, 99)),
            "changes_the_tilt_misses": len(missed), "their_hold_change_deg": missed,
            "of_them_over_the_real_max": int(sum(x > real_max for x in missed))}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--version", type=int, default=6)
    p.add_argument("--walks", type=int, default=30)
    p.add_argument("--run", type=Path, default=None, help="a trained run: the hold-change rows too (module doc)")
    p.add_argument("--out", type=Path, default=None,
                   help="default benchmarks/grip_changes.json, with --run benchmarks/grip_changes_hold.json")
    a = p.parse_args()
    a.out = a.out or ROOT / "benchmarks" / ("grip_changes.json" if a.run is None else "grip_changes_hold.json")
    if a.run is not None and not (a.run / "config.json").is_file():
        print(f"--run {a.run}: not a run folder (no config.json); nothing was run", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="ckanio-grip-") as tmp:
        synthetic = synthetic_rows(a.version, a.walks, Path(tmp) / "walks")
        hold = hold_summary(a.run, Path(tmp) / "walks", Path(tmp)) if a.run is not None else None
    out = {"date": time.strftime("%Y-%m-%d"), "version": a.version, "synthetic": synthetic,
           "real": real_rows() if REAL.is_dir() else {}, "seconds": round(time.monotonic() - t0, 1)}
    if hold is not None:
        out["hold_change"] = hold
    print(json.dumps({k: out[k] for k in ("synthetic", "real", "hold_change") if k in out}, indent=1))
    a.out.write_text(json.dumps(stamp(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
