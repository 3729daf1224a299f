"""The machine a benchmark ran on, measured in the same run: every benchmark's JSON gets a "machine" block and
prints it, so a figure can be read against the day it was taken (this 2-core box's fp32 matmul peak has
measured from 38 (busy) to 315 GFLOP/s).

    stamp(result_dict) -> the same dict with "machine": {date, matmul_peak_gflops, threads, cpu_count, torch, ...}
"""

from __future__ import annotations

import os
import platform
import time

import torch


def matmul_peak(dev: torch.device | None = None, n: int = 2048, repeats: int = 6) -> float:
    """Best FLOP/s of an n x n fp32 matmul over ``repeats`` tries (at torch's current thread count)."""
    dev = dev or torch.device("cpu")
    a, b = torch.randn(n, n, device=dev), torch.randn(n, n, device=dev)
    best = 0.0
    for _ in range(repeats):
        if dev.type == "cuda":
            torch.cuda.synchronize()
        t0 = time.perf_counter()
        a @ b
        if dev.type == "cuda":
            torch.cuda.synchronize()
        best = max(best, 2 * n ** 3 / (time.perf_counter() - t0))
    return best


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo; else the platform's processor) and the vector instructions torch's
    kernels use here: two machines with other kernels round differently, so the same seeded training can end elsewhere."""
    name = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            name = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), name)
    except OSError:
        pass
    return f"{name}, {torch.backends.cpu.get_cpu_capability()}"


def machine(threads: int | None = None) -> dict:
    """The machine now: date, fp32 matmul peak at ``threads`` (default: torch's count), load average."""
    old = torch.get_num_threads()
    if threads:
        torch.set_num_threads(threads)
    try:
        peak = matmul_peak() / 1e9
        used = torch.get_num_threads()
    finally:
        torch.set_num_threads(old)
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"date": time.strftime("%Y-%m-%d %H:%M"), "matmul_peak_gflops": round(peak, 1), "threads": used,
            "cpu_count": os.cpu_count(), "load_average_1min": round(load[0], 2), "torch": torch.__version__,
            "processor": platform.processor() or platform.machine(), "cpu": cpu_model()}


def describe(m: dict) -> str:
    return (f"machine {m['date']}: fp32 matmul peak {m['matmul_peak_gflops']:.0f} GFLOP/s at {m['threads']} thread(s), "
            f"{m['cpu_count']} cores, load {m['load_average_1min']}")


def stamp(result: dict, threads: int | None = None) -> dict:
    """``result`` with its "machine" block (measured now), printed."""
    result["machine"] = machine(threads)
    print(describe(result["machine"]), flush=True)
    return result
