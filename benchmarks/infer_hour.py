"""One hour of 200 Hz IMU through ``workbench infer`` with its defaults, end to end (issue 33's first goal): CKANIO
against RoNIN ResNet, each a fresh process, the two taking turns round by round (this machine's speed drifts 20-40 %
within minutes).

The hour is the demo's world: 30 synthetic walks of 2 min (``workbench data synth``, generator v2, seed 0). Each
model gets a run folder from a one-epoch ``workbench train`` on those walks (the weights do not change the speed;
the architecture is the registered default). Then ``workbench infer RUN --data synthetic:DIR --out OUT`` is timed
from process start to exit: reading the walks, windows, the network (the backend ``auto`` picks, which the output
names), integration, metrics, the run-like folder. Also recorded: the seconds infer reports for its own work
(windows, network, integration, metrics), and each figure scaled to a 315 GFLOP/s matmul peak (seconds x peak / 315;
the peak is measured in this run, benchmarks/machine.py). Writes benchmarks/infer_hour.json.

    python benchmarks/infer_hour.py [--rounds 3] [--models ckanio ronin-resnet]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

ROOT = Path(__file__).resolve().parents[1]
REFERENCE_PEAK = 315.0
"""GFLOP/s the issue's goal (at most 15 s for the hour) is stated at."""


def workbench(*args: str) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, "-m", "workbench.cli", *args], cwd=ROOT, capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(f"workbench {' '.join(args)} failed ({r.returncode}):\n{r.stderr[-2000:]}")
    return r


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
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
        wall = {m: [] for m in args.models}
        network = {m: [] for m in args.models}
        backend = {}
        for r in range(args.rounds):
            for m in args.models:
                out = tmp / "infer" / f"{m}-{r}"
                t0 = time.perf_counter()
                workbench("infer", str(runs[m]), "--data", f"synthetic:{data}", "--out", str(out), "--quiet")
                wall[m].append(time.perf_counter() - t0)
                summary = json.loads((out / "metrics.json").read_text())
                network[m].append(summary["inference_seconds"])
                backend[m] = summary["backend"]
                print(f"round {r}: {m} {wall[m][-1]:.1f} s end to end (backend {backend[m]}, "
                      f"{network[m][-1]:.1f} s in infer)", flush=True)
    result = {"rounds": args.rounds, "hour": "30 synthetic walks x 120 s at 200 Hz (generator v2, seed 0)",
              "models": {}}
    result = stamp(result)
    peak = result["machine"]["matmul_peak_gflops"]
    for m in args.models:
        w = statistics.median(wall[m])
        result["models"][m] = {"wall_seconds": w, "wall_seconds_all": wall[m], "infer_seconds": statistics.median(network[m]),
                               "backend": backend[m], "wall_seconds_at_315": w * peak / REFERENCE_PEAK}
    if {"ckanio", "ronin-resnet"} <= set(args.models):
        ck, rn = result["models"]["ckanio"], result["models"]["ronin-resnet"]
        result["ckanio_speedup_vs_resnet"] = rn["wall_seconds"] / ck["wall_seconds"]
        result["goals"] = {"ckanio >= 1.2x resnet end to end": result["ckanio_speedup_vs_resnet"] >= 1.2,
                           "ckanio <= 15 s at 315 GFLOP/s": ck["wall_seconds_at_315"] <= 15.0}
        print(f"CKANIO {ck['wall_seconds']:.1f} s, RoNIN ResNet {rn['wall_seconds']:.1f} s end to end: "
              f"CKANIO {result['ckanio_speedup_vs_resnet']:.2f}x faster; at 315 GFLOP/s CKANIO "
              f"{ck['wall_seconds_at_315']:.1f} s", flush=True)
    result["seconds"] = time.perf_counter() - t_start
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
