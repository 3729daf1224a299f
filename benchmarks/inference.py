"""Inference speed of CKANIO against RoNIN ResNet, every backend side by side in one run:

- one hour of 200 Hz IMU at stride 10 = 72,000 windows, batch 1024, 2 threads, for each of torch
  (eager), compiled (inductor) and onnxruntime, the six model x backend runners taking their
  batches in turn (this machine's speed drifts 20-40 % within minutes; interleaving keeps the
  ratios); each model is compared at its best backend;
- streaming on ONE thread: StreamingOdometry fed sample by sample, the time of a push that
  completes a window (what a phone pays per new velocity), mean and 95th percentile;
- each exact backend on the inference copy (BatchNorm folded, KAN T_0 as a bias) and, for eager torch,
  also on the plain model ("unfolded"), side by side; int8 (speed only here; its ATE change: benchmarks/int8_accuracy.py);
- every figure, with the goals (1 h <= 15 s, CKANIO >= 1.2x ResNet at their best, streaming <= 2 ms),
  in benchmarks/inference.json.

    python benchmarks/inference.py [--windows 72000] [--models ckanio ronin-resnet]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np
import torch

from ckanio.deploy.backends import Backend
from ckanio.deploy.onnx_export import onnx_bytes
from ckanio.deploy.streaming import StreamingOdometry
from ckanio.models import create_model

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

BACKENDS = ("torch", "compiled", "onnxruntime", "onnxruntime-int8")
UNFOLDED = ("torch",)
"""Also run eager torch without the inference copy (ckanio/deploy/fold.py), side by side: what folding buys."""


def hours(runners: dict, windows: int, batch: int = 1024) -> dict:
    """Each runner over ``windows`` windows in batches; the runners take their batches in turn
    (round-robin), so a drift of the machine's speed hits them alike. Per runner: seconds,
    windows/s, real-time factor, the first (compiling or warm-up) call."""
    x = torch.randn(batch, 6, 200)
    first, total = {}, {k: 0.0 for k in runners}
    for k, run in runners.items():
        t0 = time.perf_counter()
        run(x)
        first[k] = time.perf_counter() - t0
    done = 0
    while done < windows:
        n = min(batch, windows - done)
        for k, run in runners.items():
            t0 = time.perf_counter()
            run(x[:n])
            total[k] += time.perf_counter() - t0
        done += n
    return {k: {"seconds": total[k], "windows_per_s": windows / total[k], "first_call_s": first[k],
                "real_time_factor": windows * 0.05 / total[k]} for k in runners}


def streaming(model: torch.nn.Module, backend: str, onnx: bytes | None, n_windows: int = 300) -> dict:
    torch.set_num_threads(1)
    run = Backend(model, backend, 1, torch.device("cpu"), threads=1, onnx_model=onnx)
    odo = StreamingOdometry(model, 200, 10, backend=run)
    rng = np.random.default_rng(0)
    q = np.array([1.0, 0, 0, 0])
    times = []
    t = 0.0
    while len(times) < n_windows + 20:
        gyro, acc = rng.normal(0, 0.3, 3), rng.normal(0, 1, 3) + [0, 0, 9.81]
        t0 = time.perf_counter()
        out = odo.push(t, gyro, acc, q)
        dt = time.perf_counter() - t0
        if out:
            times.append(dt)
        t += 0.005
    ms = np.array(times[20:]) * 1e3  # after warm-up
    return {"mean_ms": float(ms.mean()), "p95_ms": float(np.percentile(ms, 95)), "windows": len(ms)}


def main(models: list[str], windows: int, out: Path) -> dict:
    res: dict = {"device": "cpu", "dtype": "float32", "torch": torch.__version__, "machine": platform.machine(),
                 "windows": windows, "hour": {}, "streaming": {}}
    torch.set_num_threads(2)
    print(f"device cpu, dtype float32, torch {torch.__version__}, 2 threads (streaming: 1)")
    from ckanio.deploy.fold import inference_copy
    from ckanio.deploy.quantize import int8_bytes
    built, raw, int8 = {}, {}, {}
    for name in models:
        torch.manual_seed(0)
        model = create_model(name).eval()
        built[name] = (model, onnx_bytes(inference_copy(model), 200, name))
        raw[name] = onnx_bytes(model, 200, name)
        int8[name] = int8_bytes(built[name][1], torch.randn(512, 6, 200).numpy())  # speed only: random calibration
    runners = {(m, b): Backend(model, b, 1024, torch.device("cpu"), threads=2,
                               onnx_model=int8[m] if b == "onnxruntime-int8" else onnx)
               for m, (model, onnx) in built.items() for b in BACKENDS}
    runners.update({(m, f"{b} (unfolded)"): Backend(model, b, 1024, torch.device("cpu"), threads=2, onnx_model=raw[m],
                                                     fold=False)
                    for m, (model, _) in built.items() for b in UNFOLDED})
    timed = hours(runners, windows)
    for (name, b), r in timed.items():
        res["hour"].setdefault(name, {})[b] = r
        print(f"{name:13s} {b:11s} {windows:,} windows in {r['seconds']:6.1f} s ({r['windows_per_s']:6.0f} win/s, "
              f"{r['real_time_factor']:4.0f}x real time; first call {r['first_call_s']:.1f} s)", flush=True)
    for name, (model, onnx) in built.items():
        res["streaming"][name] = {}
        for b in ("torch", "onnxruntime"):
            st = streaming(model, b, onnx)
            res["streaming"][name][b] = st
            print(f"{name:13s} {b:11s} streaming, 1 thread: {st['mean_ms']:.2f} ms per new window "
                  f"(p95 {st['p95_ms']:.2f} ms)", flush=True)
    torch.set_num_threads(2)
    if {"ckanio", "ronin-resnet"} <= set(models):
        exact = lambda kv: "int8" not in kv[0]  # noqa: E731  (int8 is not exact: not a "best backend" by default)
        best = {m: min(filter(exact, res["hour"][m].items()), key=lambda kv: kv[1]["seconds"])
                for m in ("ckanio", "ronin-resnet")}
        ratio = best["ronin-resnet"][1]["seconds"] / best["ckanio"][1]["seconds"]
        stream = min(v["mean_ms"] for v in res["streaming"]["ckanio"].values())
        res["goals"] = {
            "ckanio_vs_resnet_at_best": {"value": ratio, "goal": 1.2, "met": ratio >= 1.2,
                                         "backends": {m: b for m, (b, _) in best.items()}},
            "ckanio_hour_seconds": {"value": best["ckanio"][1]["seconds"], "goal": 15.0,
                                    "met": best["ckanio"][1]["seconds"] <= 15.0},
            "ckanio_streaming_ms": {"value": stream, "goal": 2.0, "met": stream <= 2.0},
        }
        for k, g in res["goals"].items():
            print(f"goal {k}: {g['value']:.2f} (goal {g['goal']}) {'met' if g['met'] else 'NOT met'}")
    out.write_text(json.dumps(stamp(res), indent=2) + "\n")
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
    p.add_argument("--windows", type=int, default=72_000)
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("inference.json"))
    a = p.parse_args()
    main(a.models, a.windows, a.out)
