"""Sim-to-real: models trained on the synthetic worlds (generator v1 and v2), run on the four real OxIOD
handheld walks, and then fine-tuned on real walks (leave one walk out) against the same trained from
scratch on them. Everything goes through the CLI a user has (`workbench data synth`, `train`, `infer`).

Inputs use the orientation a deployed phone has (``oxiod``: CoreMotion's, aligned to Vicon once); the
newest world's models are also run with the rig's drift-free orientation (``oxiod-rig``), an upper bound.
Per real walk: path_ratio (estimate / truth path length), ate_yaw_aligned_m (RoNIN element-wise ATE after
the best rotation about the start), rte_m, and the same for standing still (the zero-velocity baseline).

    python benchmarks/sim_to_real.py [--models ckanio ronin-resnet pdr] [--worlds v1 v2] [--finetune ckanio]
                                     [--work DIR] [--out benchmarks/sim_to_real.json]

Needs ../shared/data/oxiod_handheld (exits 2 without it). The demo's budget (preset demo: 6 epochs x 20,000
windows, 30 synthetic walks of 120 s, seed 0); fine-tuning: preset demo with 2 epochs x 8,000 windows on
the two training walks of each fold (the third is validation), lr 3e-4 from a synthetic run, 1e-3 from scratch.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
WORKBENCH = [sys.executable, "-m", "workbench"]
KEYS = ("path_ratio", "ate_yaw_aligned_m", "ate_m", "rte_m")


def matmul_peak_gflops() -> float:
    """The fp32 matmul peak as benchmarks/throughput.py measures it (this script runs from benchmarks/)."""
    import torch
    from throughput import matmul_peak
    return matmul_peak(torch.device("cpu")) / 1e9


def train(run: Path, *args: str) -> None:
    """``workbench train`` into ``run``, or resumed there when an earlier try was stopped (no metrics yet)."""
    if (run / "metrics.json").exists():
        return
    sh("train", *args, "--out", str(run), *(["--resume"] if (run / "config.json").exists() else []))


def sh(*args: str) -> None:
    print("  $ workbench " + " ".join(args), flush=True)
    subprocess.run([*WORKBENCH, *args, "--quiet"], check=True, cwd=ROOT)


def per_walk(run: Path) -> dict:
    import pandas as pd
    df = pd.read_csv(run / "metrics.csv")
    return {str(r["sequence"]): {k: float(r[k]) for k in KEYS} for _, r in df.iterrows()}


def standing_still(run: Path) -> dict:
    """Zero velocity on the same walks: the ATE any estimate must beat."""
    from ckanio.eval.metrics import trajectory_metrics
    from ckanio.storage.run_folder import read_predictions
    out = {}
    for name, r in read_predictions(run).items():
        gt, t = r["p_gt"], r["t"]
        m = trajectory_metrics(np.repeat(gt[:1], len(gt), 0), gt, 1.0 / float(np.median(np.diff(t))))
        out[name] = {k: m[k] for k in KEYS}
    return out


def synthetic_runs(work: Path, models: list[str], worlds: list[str]) -> dict:
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    results = {}
    for world in worlds:
        data = work / f"synthetic-{world}"
        cfg = SynthConfig.v1(duration_s=120.0) if world == "v1" else SynthConfig(duration_s=120.0)
        write_dataset(data, 30, 0, cfg)
        for model in models:
            run, real = work / f"{model}-{world}", work / f"{model}-{world}-oxiod"
            t0 = time.monotonic()
            budget = ["--epochs", "1", "--windows-per-epoch", "2000"] if model == "pdr" else []  # pdr: K in closed form
            train(run, "--data", f"synthetic:{data}", "--model", model, "--preset", "demo", *budget)
            if not (real / "metrics.json").exists():
                sh("infer", str(run), "--data", f"oxiod:{REAL}", "--out", str(real))
            results[f"{model} / synthetic {world}"] = {"walks": per_walk(real), "seconds": time.monotonic() - t0,
                                                       "synthetic_test": json.loads((run / "metrics.json").read_text())["mean"]}
            results.setdefault("standing still", {"walks": standing_still(real)})
            if world == worlds[-1] and model != "pdr":  # the drift-free orientation through the Vicon rig: an upper bound
                rig = work / f"{model}-{world}-oxiod-rig"
                if not (rig / "metrics.json").exists():
                    sh("infer", str(run), "--data", f"oxiod-rig:{REAL}", "--out", str(rig))
                results[f"{model} / synthetic {world} (rig orientation)"] = {"walks": per_walk(rig)}
            print(f"{model} / {world}: " + ", ".join(f"{w} {r['path_ratio']:.2f}" for w, r in results[f'{model} / synthetic {world}']['walks'].items()), flush=True)
    return results


def real_folds(work: Path) -> list[tuple[str, Path]]:
    """One canonical-layout copy of the four walks per fold, with split.json naming the held-out walk."""
    from ckanio.data.dataset import load_dataset
    from ckanio.data.formats.canonical import write_canonical
    walks = load_dataset(f"oxiod:{REAL}")
    folds = []
    for w in walks:
        root = work / "real-folds" / w.name
        if not (root / "split.json").exists():
            for s in walks:
                write_canonical(s, root / s.name)
            (root / "split.json").write_text(json.dumps({"test": [w.name]}))
        folds.append((w.name, root))
    return folds


def finetune_runs(work: Path, models: list[str], world: str) -> dict:
    results = {}
    budget = ["--preset", "demo", "--epochs", "2", "--windows-per-epoch", "8000"]
    for model in models:
        for how in ("fine-tuned", "from scratch"):
            rows = {}
            for walk, root in real_folds(work):
                run = work / f"{model}-{how.replace(' ', '-')}-{walk}"
                extra = ["--init-from", str(work / f"{model}-{world}"), "--lr", "3e-4"] if how == "fine-tuned" else []
                train(run, "--data", f"ckanio:{root}", "--model", model, *budget, *extra)
                rows.update(per_walk(run))
            results[f"{model} / {how}" + (f" from synthetic {world}" if how == "fine-tuned" else " on 2 real walks")] = {"walks": rows}
    return results


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
    p.add_argument("--worlds", nargs="+", default=["v1", "v2"])
    p.add_argument("--finetune", nargs="*", default=["ckanio"])
    p.add_argument("--work", type=Path, default=ROOT / "sessions" / "_sim_to_real")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "sim_to_real.json")
    a = p.parse_args()
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    peak = matmul_peak_gflops()
    t0 = time.monotonic()
    results = synthetic_runs(a.work, a.models, a.worlds)
    if a.finetune:
        results.update(finetune_runs(a.work, a.finetune, a.worlds[-1]))
    out = {"date": time.strftime("%Y-%m-%d"), "matmul_peak_gflops": round(peak, 1),
           "matmul_peak_gflops_after": round(matmul_peak_gflops(), 1), "seconds": round(time.monotonic() - t0),
           "real_walks": f"oxiod:{REAL.relative_to(ROOT.parent)}", "methods": results}
    a.out.write_text(json.dumps(stamp(out), indent=1))
    print(table(out))
    return 0


def table(out: dict) -> str:
    walks = sorted(next(iter(out["methods"].values()))["walks"])
    lines = ["| method | " + " | ".join(f"{w} ratio / ATE-yaw m" for w in walks) + " |",
             "|---|" + "---|" * len(walks)]
    for name, r in out["methods"].items():
        cells = [f"{r['walks'][w]['path_ratio']:.2f} / {r['walks'][w]['ate_yaw_aligned_m']:.1f}" if w in r["walks"] else "-"
                 for w in walks]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
