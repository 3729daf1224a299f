"""Losses that do not shrink (issue "Real phones, round two", item 3): the same model (CKANIO, the default working
form) and the same budget (``--preset demo --epochs 4``: 4 x 10,000 windows at batch 128, cosine) on the demo's synthetic world
(generator v2, 30 walks of 120 s, seed 0), trained with each loss, then run on the four real OxIOD handheld walks.
Per loss: the synthetic test walks' mean ATE and path ratio, and per real walk the path ratio and yaw-aligned ATE
(beside standing still). Everything through the CLI (`workbench data synth`, `train`, `infer`).

    python benchmarks/loss_comparison.py [--losses mse speed-heading displacement] [--seeds 0] [--work DIR]

Writes benchmarks/loss_comparison.json. One seed by default: single runs, a first look, not a comparison with
intervals (say so wherever it is quoted).
"""

from __future__ import annotations

import argparse
import json
import sys
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)
from sim_to_real import REAL, per_walk, sh, standing_still, train  # noqa: E402  (the same CLI steps)

ROOT = Path(__file__).resolve().parents[1]


def main(losses: list[str], seeds: list[int], work: Path) -> dict:
    if not REAL.is_dir():
        raise SystemExit(f"no real walks at {REAL}")
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    data = work / "synthetic-v2"
    if not (data / "manifest.json").exists():
        write_dataset(data, 30, 0, SynthConfig.of(2, duration_s=120.0))
    res: dict = {"model": "ckanio", "budget": "--preset demo --epochs 4", "world": "generator v2, 30 x 120 s, seed 0",
                 "seeds": seeds, "losses": {}}
    t_start = time.monotonic()
    for loss in losses:
        for seed in seeds:
            run, real = work / f"ckanio-{loss}-s{seed}", work / f"ckanio-{loss}-s{seed}-oxiod"
            t0 = time.monotonic()
            train(run, "--data", f"synthetic:{data}", "--model", "ckanio", "--preset", "demo", "--epochs", "4", "--loss", loss,
                  "--seed", str(seed))
            if not (real / "metrics.json").exists():
                sh("infer", str(run), "--data", f"oxiod:{REAL}", "--out", str(real))
            synth = json.loads((run / "metrics.json").read_text())["mean"]
            res["losses"].setdefault(loss, {})[str(seed)] = {
                "synthetic_test": {k: synth[k] for k in ("ate_m", "rte_m", "path_ratio", "ate_yaw_aligned_m")},
                "real_walks": per_walk(real), "seconds": time.monotonic() - t0}
            res.setdefault("standing still", standing_still(real))
            print(f"{loss} s{seed}: synthetic ATE {synth['ate_m']:.2f} m, path {synth['path_ratio']:.2f}; real path "
                  + ", ".join(f"{r['path_ratio']:.2f}" for r in per_walk(real).values()), flush=True)
    res["wall_seconds"] = time.monotonic() - t_start
    (ROOT / "benchmarks" / "loss_comparison.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--losses", nargs="+", default=["mse", "speed-heading", "displacement"])
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--work", type=Path, default=ROOT / "sessions" / "_loss_comparison")
    a = p.parse_args()
    main(a.losses, a.seeds, a.work)
    sys.exit(0)
