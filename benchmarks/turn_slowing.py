"""Can a model read how much a walker slows in turns, in its own world? Generators v6-v8 draw each walker's turn
slowing c (speed x 1 / (1 + c omega^2), c ~ U(0, 0.4) (rad/s)^-2) and keep the full speed's cadence, bounce and
intensity, as OxIOD's user 2 does; user 1 barely slows (c about 0.06, user 2 0.25-0.4). A model that reads c walks
every walker's turns at the walker's speed; one that cannot hedges: it slows the walkers who do not and not enough
the ones who do.

    python benchmarks/turn_slowing.py --version 8 --runs RUN ... [--walks 12] [--out benchmarks/turn_slowing.json]
                                                                        # about 20 s a run on 2 cores

``--walks`` fresh walks of 120 s of generator ``--version`` (seed 1: not the worlds' seed-0 training walks), the phone
in the hand (the real walks' placement). Each walker's c is the generator's own (ckanio/data/synthetic/walkers.py).
Per run (``workbench infer RUN --data synthetic:FRESH``) and walker, over the 1-s windows where the walker moves (true
speed over 0.3 m/s): the walker's slowing, its median true speed in turns (over 45 deg/s, |mean world-z gyro|) over
its median in straight windows (under 20 deg/s), the model's same quotient of its predicted speeds, and the
distance ratio sum |v^| / sum |v| in each. Over the walkers: the slope and correlation of the model's quotient on the
walker's (1 and 1: it reads each walker's slowing; slope 0: it gives every walker one slowing) and the correlation of
the walker's quotient with its c (how much of a walker's slowing c explains, beside the paths' own speeds). "real":
the same quotients on the four OxIOD walks, from the run's ``RUN-oxiod`` inference beside it (sim_to_real.py's
name) where it exists: does the model read the real walkers' turns as it reads its own?
Writes the JSON with the machine. Diagnosis for issue "Real phones, round two" (docs/walking-short.md).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
STRAIGHT_DEG_S, TURN_DEG_S, MOVING_M_S = 20.0, 45.0, 0.3


def walker_rows(predictions: dict, sequences: dict, c: dict[str, float]) -> dict:
    """{walk: {c, true_quotient, model_quotient, straight, turn, windows}} from a run's predictions on the fresh walks."""
    from ckanio.utils.geometry import quat_rotate
    out = {}
    for name, r in predictions.items():
        seq = sequences[name]
        wz = np.degrees(quat_rotate(seq.q_world_device, seq.gyro)[:, 2])
        half = int(round(seq.rate_hz)) // 2
        centre = np.clip(np.searchsorted(seq.t, r["t_window"]), half, len(seq.t) - half)
        turn = np.abs([wz[k - half:k + half].mean() for k in centre])
        g, p = np.linalg.norm(r["v_gt"][:, :2], axis=1), np.linalg.norm(r["v_pred"][:, :2], axis=1)
        straight, turning = (g > MOVING_M_S) & (turn < STRAIGHT_DEG_S), (g > MOVING_M_S) & (turn > TURN_DEG_S)
        if straight.sum() < 20 or turning.sum() < 20:
            continue
        out[name] = {"c": c[name], "true_quotient": float(np.median(g[turning]) / np.median(g[straight])),
                     "model_quotient": float(np.median(p[turning]) / np.median(p[straight])),
                     "straight": float(p[straight].sum() / g[straight].sum()),
                     "turn": float(p[turning].sum() / g[turning].sum()),
                     "windows": [int(straight.sum()), int(turning.sum())]}
    return out


def fit(rows: dict, x: str, y: str) -> dict:
    """{slope, corr} of rows' ``y`` on ``x`` (NaN with fewer than 3 walkers or no spread in x; corr NaN where y has
    none: one value for every walker, slope 0)."""
    a = np.array([r[x] for r in rows.values()])
    b = np.array([r[y] for r in rows.values()])
    if len(a) < 3 or np.ptp(a) == 0:
        return {"slope": float("nan"), "corr": float("nan")}
    flat = np.ptp(b) < 1e-9 * max(1.0, float(np.abs(b).max()))
    return {"slope": 0.0 if flat else float(np.polyfit(a, b, 1)[0]),
            "corr": float("nan") if flat else float(np.corrcoef(a, b)[0, 1])}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--version", type=int, default=8, help="the generator version (6 or later: walkers slow in turns)")
    p.add_argument("--runs", type=Path, nargs="+", required=True, help="runs trained on that version's world")
    p.add_argument("--walks", type=int, default=12)
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "turn_slowing.json")
    a = p.parse_args()
    from ckanio.data.dataset import load_dataset
    from ckanio.data.synthetic.generate import SynthConfig, synthesize, write_dataset
    from ckanio.data.synthetic.versions import VERSION_CONFIGS
    from ckanio.storage.run_folder import read_predictions
    bad = [r for r in a.runs if not (r / "config.json").is_file()]
    if a.version not in VERSION_CONFIGS or a.version < 6 or bad:
        print(f"{bad[0]}: not a run folder" if bad else f"--version {a.version}: walkers slow in turns from "
              f"version 6 (known: {sorted(VERSION_CONFIGS)})", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    cfg = SynthConfig.of(a.version, duration_s=120.0, placements=("handheld",))
    out: dict = {"date": time.strftime("%Y-%m-%d"), "version": a.version, "walks": a.walks, "runs": {}}
    with tempfile.TemporaryDirectory(prefix="ckanio-turn-slowing-") as tmp:
        data = write_dataset(Path(tmp) / "fresh", a.walks, 1, cfg)
        sequences = {s.name: s for s in load_dataset(f"synthetic:{data}")}
        # the generator's own walker: write_dataset's walk i is synthesize(seed * 100_003 + i)
        c = {name: float(synthesize(100_003 + int(name.split("_")[1]), cfg, name=name).body.walker.turn_slowing)
             for name in sequences}
        real = {s.name: s for s in load_dataset(f"oxiod:{REAL}", rate_hz=cfg.rate_hz)} if REAL.is_dir() else {}
        for run in a.runs:
            inferred = Path(tmp) / run.name
            subprocess.run([sys.executable, "-m", "workbench", "infer", str(run), "--data", f"synthetic:{data}",
                            "--out", str(inferred), "--quiet"], check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
            rows = walker_rows(read_predictions(inferred), sequences, c)
            out["runs"][run.name] = r = {"walkers": rows, "model_on_walker": fit(rows, "true_quotient", "model_quotient"),
                                         "walker_on_c": fit(rows, "c", "true_quotient")}
            inferred_real = run.parent / f"{run.name}-oxiod"
            if real and (inferred_real / "predictions.h5").is_file():
                r["real"] = walker_rows(read_predictions(inferred_real), real, {w: float("nan") for w in real})
            print(f"{run.name}: the model's turn/straight on the walker's: slope {r['model_on_walker']['slope']:+.2f}, "
                  f"corr {r['model_on_walker']['corr']:+.2f} (1, 1: it reads each walker's slowing); the walkers' on c: "
                  f"corr {r['walker_on_c']['corr']:+.2f}; walker/model: " + ", ".join(
                      f"{w['true_quotient']:.2f}/{w['model_quotient']:.2f}" for w in rows.values())
                  + "; real: " + ", ".join(f"{k} {w['true_quotient']:.2f}/{w['model_quotient']:.2f}"
                                           for k, w in r.get("real", {}).items()), flush=True)
    out["seconds"] = round(time.monotonic() - t0, 1)
    a.out.write_text(json.dumps(stamp(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
