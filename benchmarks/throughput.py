"""Training and inference throughput of every registered model, measured in one run so the
ratios hold, plus: achieved FLOP/s against this machine's fp32 matmul peak, where CKANIO's time
goes (torch.profiler), single-window latency, and the window pipeline's rate.

- training: windows/s of Adam steps on batch 512 (forward + backward + step);
- inference: one hour of 200 Hz IMU at stride 10 = 72,000 windows, batch 1024, no grad (measured
  in full for ckanio and ronin-resnet; other models on 8,192 windows, scaled to the hour);
- latency: one window (batch 1), median of 200 calls;
- FLOPs: torch.utils.flop_counter (counts matmul/conv FLOPs only, not element-wise ops such as
  the Chebyshev expansion's tanh/arccos/cos, which therefore show as "time without FLOPs"; it
  counts nothing inside the fused LSTM kernel, so ronin-lstm shows 0);
- pipeline: WindowSet.batches (gather + yaw augmentation) in windows/s, against CKANIO training.

    python benchmarks/throughput.py [--device cpu|cuda] [--inference-windows 72000]
"""

from __future__ import annotations

import argparse
import json
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

import numpy as np
import torch

from ckanio.models import create_model, list_models

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import matmul_peak as _peak  # noqa: E402  (the machine, measured in the same run)
from machine import stamp

VARIANTS = {name: (name, {}) for name in list_models()}
VARIANTS["ckanio (recurrence)"] = ("ckanio", {"chebyshev": "recurrence"})
VARIANTS["ckanio (fused)"] = ("ckanio", {"chebyshev": "fused"})
FULL_HOUR = {"ckanio", "ronin-resnet"}
"""Models whose inference time is measured on the whole hour (the goal compares them)."""


def sync(dev: torch.device) -> None:
    if dev.type == "cuda":
        torch.cuda.synchronize()


def matmul_peak(dev: torch.device, n: int = 2048) -> float:
    return _peak(dev, n)  # benchmarks/machine.py


def inputs(model: torch.nn.Module, dev: torch.device, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Random windows of 6 x 200, with the windows before them for a model that reads several
    (RNIN: 10); such a model gets batch / 10 inputs, so every batch holds ~``batch`` windows of IMU."""
    context = getattr(model, "context_windows", 1)
    b = max(1, batch // context)
    return torch.randn(b, 6, 200 * context, device=dev), torch.randn(b, 2, device=dev)


def train_rate(model: torch.nn.Module, dev: torch.device, batch: int = 512, steps: int = 5) -> tuple[float, float]:
    """(windows/s, seconds per step)."""
    model.train().to(dev)
    opt = torch.optim.Adam(model.parameters(), 1e-4)
    x, y = inputs(model, dev, batch)
    batch = len(x)
    times: list[float] = []
    i = 0
    while len(times) < steps:
        sync(dev)
        t0 = time.perf_counter()
        opt.zero_grad(set_to_none=True)
        ((model(x) - y) ** 2).mean().backward()
        opt.step()
        sync(dev)
        if i == 0 and time.perf_counter() - t0 > 3.0:
            steps = 2  # a slow model (the LSTM on CPU): fewer timed steps keep run_all under 15 min
        if i >= 2 or (i >= 1 and steps == 2):
            times.append(time.perf_counter() - t0)
        i += 1
    step = float(np.median(times))
    return batch / step, step


def train_flops(model: torch.nn.Module, dev: torch.device, batch: int = 512) -> int:
    from torch.utils.flop_counter import FlopCounterMode

    x, y = inputs(model, dev, batch)
    with FlopCounterMode(display=False) as counter:
        ((model(x) - y) ** 2).mean().backward()
    return int(counter.get_total_flops())


@torch.no_grad()
def inference(model: torch.nn.Module, dev: torch.device, n_windows: int, batch: int = 1024) -> tuple[float, float]:
    """(seconds for n_windows, batch-1 latency in ms)."""
    model.eval().to(dev)
    x, _ = inputs(model, dev, batch)
    batch = len(x)
    model(x[:8])
    sync(dev)
    t0 = time.perf_counter()
    done = 0
    while done < n_windows:
        model(x[: min(batch, n_windows - done)])
        done += batch
    sync(dev)
    total = time.perf_counter() - t0
    one = x[:1]
    lat = []
    for _ in range(200):
        t1 = time.perf_counter()
        model(one)
        sync(dev)
        lat.append(time.perf_counter() - t1)
    return total, 1e3 * float(np.median(lat))


def profile_ckanio(dev: torch.device, batch: int = 512) -> list[dict]:
    from torch.profiler import ProfilerActivity, profile

    model = create_model("ckanio").to(dev).train()
    x, y = torch.randn(batch, 6, 200, device=dev), torch.randn(batch, 2, device=dev)
    ((model(x) - y) ** 2).mean().backward()
    with profile(activities=[ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if dev.type == "cuda" else [])) as prof:
        ((model(x) - y) ** 2).mean().backward()
    rows = sorted(prof.key_averages(), key=lambda e: e.self_cpu_time_total, reverse=True)[:10]
    total = sum(e.self_cpu_time_total for e in prof.key_averages())
    return [{"op": e.key, "self_ms": e.self_cpu_time_total / 1e3, "share": e.self_cpu_time_total / total} for e in rows]


def pipeline_rate(batch: int = 512, n_batches: int = 40) -> float:
    from ckanio.data.synthetic.generate import synthesize
    from ckanio.data.windows import WindowConfig, WindowSet

    seqs = []
    for i in range(4):
        rec = synthesize(i)
        seqs.append(rec.true_sequence())
    ws = WindowSet(seqs, WindowConfig())
    rng = np.random.default_rng(0)
    t0, seen = time.perf_counter(), 0
    while seen < n_batches * batch:
        for x, y in ws.batches(batch, rng, augment=True, limit=batch * 10):
            seen += len(y)
    return seen / (time.perf_counter() - t0)


def main(device: str = "cpu", inference_windows: int = 72_000) -> dict:
    torch.set_num_threads(2)
    torch.manual_seed(0)
    dev = torch.device(device)
    peak = matmul_peak(dev)
    out = {"device": device, "torch": torch.__version__, "threads": torch.get_num_threads(),
           "matmul_peak_gflops": peak / 1e9, "models": {}}
    print(f"device {device}, torch {torch.__version__}, {torch.get_num_threads()} threads; "
          f"fp32 matmul peak {peak / 1e9:.1f} GFLOP/s")
    for label, (name, args) in VARIANTS.items():
        model = create_model(name, **{"window": 200, "out_dim": 2, **args})  # the uniform protocol's shapes
        n_params = sum(p.numel() for p in model.parameters())
        rate, step = train_rate(model, dev)
        flops = train_flops(model, dev)
        # the goal's models run the full hour; the others 8,192 windows, scaled to the hour
        measured = inference_windows if name in FULL_HOUR or label == name == "ckanio" else min(8192, inference_windows)
        if hasattr(model, "context_windows"):  # RNIN reads 10 windows per output: 1,024 outputs, scaled
            measured = min(1024, measured)
        inf_s, lat_ms = inference(model, dev, measured)
        inf_s *= inference_windows / measured
        row = {"parameters": n_params, "train_windows_per_s": rate, "train_step_s": step,
               "train_gflop_per_step": flops / 1e9, "achieved_gflops": flops / step / 1e9,
               "fraction_of_peak": flops / step / peak, f"inference_{inference_windows}_windows_s": inf_s,
               "realtime_factor": (inference_windows * 10 / 200) / inf_s, "latency_batch1_ms": lat_ms,
               "inference_windows_measured": measured}
        out["models"][label] = row
        print(f"{label:22s} {n_params:>10,} params  train {rate:7.0f} win/s  {flops / step / 1e9:6.1f} GFLOP/s "
              f"({100 * row['fraction_of_peak']:4.1f} % of peak)  inference {inference_windows:,} windows in "
              f"{inf_s:5.1f} s ({row['realtime_factor']:.0f}x real time)  latency {lat_ms:.2f} ms", flush=True)
    base = out["models"]["ronin-resnet"]["train_windows_per_s"]
    for label, row in out["models"].items():
        row["train_vs_ronin_resnet"] = row["train_windows_per_s"] / base
    out["ckanio_profile"] = profile_ckanio(dev)
    print("where CKANIO's training step spends its time (self CPU time):")
    for r in out["ckanio_profile"]:
        print(f"  {r['op']:40s} {r['self_ms']:8.1f} ms  {100 * r['share']:5.1f} %")
    out["pipeline_windows_per_s"] = pipeline_rate()
    out["pipeline_vs_ckanio_training"] = out["pipeline_windows_per_s"] / out["models"]["ckanio"]["train_windows_per_s"]
    print(f"window pipeline: {out['pipeline_windows_per_s']:,.0f} windows/s = "
          f"{out['pipeline_vs_ckanio_training']:.0f}x what CKANIO training consumes")
    Path(__file__).with_name("throughput.json").write_text(json.dumps(stamp(out), indent=2))
    return out


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--inference-windows", type=int, default=72_000)
    a = p.parse_args()
    main(a.device, a.inference_windows)
