"""One hour of 200 Hz IMU through ``workbench infer`` with its defaults, end to end (issue 33's first goal): CKANIO
against RoNIN ResNet, each a fresh process, the two taking turns round by round (this machine's speed drifts 20-40 %
within minutes).

The hour is the demo's world: 30 synthetic walks of 2 min (``workbench data synth``, generator v2, seed 0). Each
model gets a run folder from a one-epoch ``workbench train`` on those walks (the weights do not change the speed;
the architecture is the registered default). Then ``workbench infer RUN --data synthetic:DIR --out OUT`` is timed
from process start to exit: reading the walks, windows, the network (the backend ``auto`` picks, which the output
names), integration, metrics, the run-like folder. ``--system-malloc`` models (default CKANIO) run a second time
each round with glibc's malloc defaults (CKANIO_MALLOC=system; workbench/malloc.py), side by side. Also recorded: the seconds infer reports for its own work
(windows, network, integration, metrics), and each figure scaled to a 315 GFLOP/s matmul peak: the median over
rounds of seconds x peak / 315, each round's peak measured just before it (benchmarks/machine.py; since 2026-12-18:
before, one peak measured after the last round scaled every round). Writes benchmarks/infer_hour.json.

    python benchmarks/infer_hour.py [--rounds 3] [--models ckanio ronin-resnet]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import matmul_peak, stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_PEAK = 315.0
"""GFLOP/s the issue's goal (at most 15 s for the hour) is stated at."""


SYSTEM = " (system malloc)"
"""Suffix of a variant run with CKANIO_MALLOC=system (workbench/malloc.py: glibc's defaults)."""


def workbench(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, "-m", "workbench.cli", *args], cwd=ROOT, capture_output=True, text=True,
                       env=None if env is None else {**os.environ, **env})
    if r.returncode != 0:
        raise SystemExit(f"workbench {' '.join(args)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return r


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
    ap.add_argument("--system-malloc", nargs="*", default=["ckanio"],
                    help="models also run with glibc's malloc defaults (CKANIO_MALLOC=system), side by side")
    ap.add_argument("--out", type=Path, default=Path(__file__).with_suffix(".json"))
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="infer_hour_") as tmp:
        tmp = Path(tmp)
        data = tmp / "data"
        workbench("data", "synth", "--out", str(data), "--n", "30", "--duration", "120", "--version", "2", "--quiet")
        runs = {}
        for m in args.models:
            runs[m] = tmp / "runs" / m
            workbench("train", "--model", m, "--data", f"synthetic:{data}", "--epochs", "1", "--windows-per-epoch",
                      "256", "--val-windows", "256", "--out", str(runs[m]), "--quiet")
            print(f"run folder for {m} trained", flush=True)
        variants = list(args.models) + [m + SYSTEM for m in args.system_malloc if m in args.models]
        wall = {v: [] for v in variants}
        network = {v: [] for v in variants}
        backend = {}
        peaks = []
        for r in range(args.rounds):
            peaks.append(matmul_peak() / 1e9)  # each round scaled by its own peak (the machine drifts)
            for m in variants:
                out = tmp / "infer" / f"{variants.index(m)}-{r}"
                env = {"CKANIO_MALLOC": "system"} if m.endswith(SYSTEM) else None
                t0 = time.perf_counter()
                workbench("infer", str(runs[m.removesuffix(SYSTEM)]), "--data", f"synthetic:{data}", "--out", str(out),
                          "--quiet", env=env)
                wall[m].append(time.perf_counter() - t0)
                summary = json.loads((out / "metrics.json").read_text())
                network[m].append(summary["inference_seconds"])
                backend[m] = summary["backend"]
                print(f"round {r}: {m} {wall[m][-1]:.1f} s end to end (backend {backend[m]}, "
                      f"{network[m][-1]:.1f} s in infer)", flush=True)
    result = {"rounds": args.rounds, "hour": "30 synthetic walks x 120 s at 200 Hz (generator v2, seed 0)",
              "round_peaks_gflops": peaks, "models": {}}
    result = stamp(result)
    for m in variants:
        w = statistics.median(wall[m])
        result["models"][m] = {"wall_seconds": w, "wall_seconds_all": wall[m], "infer_seconds": statistics.median(network[m]),
                               "backend": backend[m], "wall_seconds_at_315": statistics.median(
                                   x * p / REFERENCE_PEAK for x, p in zip(wall[m], peaks))}
    if {"ckanio", "ronin-resnet"} <= set(args.models):
        ck, rn = result["models"]["ckanio"], result["models"]["ronin-resnet"]
        result["ckanio_speedup_vs_resnet"] = rn["wall_seconds"] / ck["wall_seconds"]
        result["goals"] = {"ckanio >= 1.2x resnet end to end": result["ckanio_speedup_vs_resnet"] >= 1.2,
                           "ckanio <= 15 s at 315 GFLOP/s": ck["wall_seconds_at_315"] <= 15.0}
        if "ckanio" + SYSTEM in result["models"]:
            result["ckanio_malloc_speedup"] = result["models"]["ckanio" + SYSTEM]["wall_seconds"] / ck["wall_seconds"]
        print(f"CKANIO {ck['wall_seconds']:.1f} s, RoNIN ResNet {rn['wall_seconds']:.1f} s end to end: "
              f"CKANIO {result['ckanio_speedup_vs_resnet']:.2f}x faster; at 315 GFLOP/s CKANIO "
              f"{ck['wall_seconds_at_315']:.1f} s", flush=True)
    result["seconds"] = time.perf_counter() - t_start
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
