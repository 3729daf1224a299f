"""EKSA's cost against sequence length, side by side with exact attention.

Methods, all on (B=1, L, C=64) queries/keys/values, forward + backward:
- ``eksa``:      the paper's linear form f_Q (f_K^T V), O(L C^2), never an L x L matrix;
- ``eksa-compiled``: the same under torch.compile (inductor; compiled at L before timing; its CPU
  peak memory is not measurable this way: ru_maxrss already holds the compile step's peak);
- ``essa``, ``taylor``, ``mean``: the other EKSA kernels (ckanio/models/layers/eksa_kernels.py; taylor with q, k
  projected to 8 channels first, as in the module);
- ``softmax``:   torch's scaled_dot_product_attention (the fastest exact attention a user has);
- ``pearson``:   the exact quadratic kernel attention exp(rho^2) V, O(L^2 C).

Each (method, L) runs in a fresh subprocess so its peak memory is its own: on the CPU the peak
resident set size above the process's level just before the timed step (ru_maxrss), on CUDA
torch.cuda.max_memory_allocated. Prints wall time, peak memory and the log-log slope of each
method over L >= 1024, and the ratios at L = 4096 and 16384. Writes attention_scaling.json.

    python benchmarks/attention_scaling.py [--device cpu|cuda] [--max-l 16384]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import sys as _sys
from pathlib import Path
from pathlib import Path as _Path

import numpy as np

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

C = 64
LENGTHS = [256, 512, 1024, 2048, 4096, 8192, 16384]
METHODS = ["eksa", "eksa-compiled", "essa", "taylor", "mean", "softmax", "pearson"]


def _one(method: str, length: int, device: str, repeats: int) -> dict:
    """Runs inside the subprocess."""
    import resource
    import time

    import torch
    import torch.nn.functional as F

    from ckanio.models.layers.eksa import eksa_linear, exact_attention
    from ckanio.models.layers.eksa_kernels import (
        essa_attention,
        mean_attention,
        taylor_attention,
    )

    torch.set_num_threads(2)
    dev = torch.device(device)
    q, k, v = (torch.randn(1, length, C, device=dev, requires_grad=True) for _ in range(3))
    compiled = torch.compile(lambda a, b, c: eksa_linear(a, b, c, order=2), dynamic=False)
    reduce = torch.nn.Linear(C, 8, bias=False).to(dev)
    fn = {"eksa": lambda: eksa_linear(q, k, v, order=2), "eksa-compiled": lambda: compiled(q, k, v),
          "essa": lambda: essa_attention(q, k, v), "taylor": lambda: taylor_attention(reduce(q), reduce(k), v, 2),
          "mean": lambda: mean_attention(v),
          "softmax": lambda: F.scaled_dot_product_attention(q, k, v),
          "pearson": lambda: exact_attention(q, k, v)}[method]

    def step():
        out = fn()
        out.sum().backward()
        if dev.type == "cuda":
            torch.cuda.synchronize()

    # warm up on a tiny problem first (thread pool, kernels), so the peak below is the method's own
    q0, k0, v0 = q, k, v
    q, k, v = (torch.randn(1, 16, C, device=dev, requires_grad=True) for _ in range(3))
    step()
    q, k, v = q0, k0, v0
    if method == "eksa-compiled":
        step()  # compile for this length before the baseline is taken
    if dev.type == "cuda":
        step()
        torch.cuda.reset_peak_memory_stats()
        base = torch.cuda.memory_allocated()
    else:
        base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    if dev.type == "cuda":
        peak = torch.cuda.max_memory_allocated() - base
    else:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 - base
    if method == "eksa-compiled" and dev.type != "cuda":
        return {"seconds": float(min(times)), "peak_bytes": None}  # ru_maxrss already holds the compile step's peak
    return {"seconds": float(min(times)), "peak_bytes": int(max(peak, 0))}


def measure(method: str, length: int, device: str) -> dict:
    repeats = 5 if length <= 2048 else 2
    code = (f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"from attention_scaling import _one; print(json.dumps(_one({method!r}, {length}, {device!r}, {repeats})))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        return {"error": r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit {r.returncode}"}
    return json.loads(r.stdout.strip().splitlines()[-1])


def slope(lengths: list[int], values: list[float]) -> float:
    x, y = np.log(lengths), np.log(np.maximum(values, 1e-12))
    return float(np.polyfit(x, y, 1)[0])


def main(device: str = "cpu", max_l: int = 16384) -> dict:
    import torch

    lengths = [l for l in LENGTHS if l <= max_l]
    res: dict = {"device": device, "torch": torch.__version__, "threads": 2, "C": C, "B": 1, "methods": {}}
    print(f"attention fwd+bwd, B=1, C={C}, device {device}, torch {torch.__version__}, 2 threads")
    print(f"{'L':>6} " + " ".join(f"{m + ' ms':>12} {m + ' MB':>11}" for m in METHODS))
    rows = {m: {} for m in METHODS}
    for length in lengths:
        cells = []
        for m in METHODS:
            r = measure(m, length, device)
            rows[m][length] = r
            mb = f"{r['peak_bytes'] / 2**20:11.1f}" if r.get("peak_bytes") is not None else f"{'-':>11}"
            cells.append(f"{1e3 * r['seconds']:12.1f} {mb}" if "seconds" in r else f"{'failed':>12} {'':>11}")
        print(f"{length:6d} " + " ".join(cells), flush=True)
    for m in METHODS:
        ok = [l for l in lengths if l >= 1024 and "seconds" in rows[m][l]]
        res["methods"][m] = {"by_length": rows[m],
                             "time_slope": slope(ok, [rows[m][l]["seconds"] for l in ok]) if len(ok) > 1 else None,
                             "memory_slope": (slope(ok, [max(rows[m][l]["peak_bytes"], 1) for l in ok])
                                              if len(ok) > 1 and rows[m][ok[0]].get("peak_bytes") is not None else None)}
    for length in (4096, 16384):
        for name in ("eksa", "eksa-compiled"):
            e, s = rows[name].get(length, {}), rows["softmax"].get(length, {})
            if "seconds" in e and "seconds" in s:
                tag = "" if name == "eksa" else "_compiled"
                res[f"speedup{tag}_vs_softmax_L{length}"] = s["seconds"] / e["seconds"]
                mem = None if e.get("peak_bytes") is None else s["peak_bytes"] / max(e["peak_bytes"], 1)
                res[f"memory_ratio{tag}_vs_softmax_L{length}"] = mem
                print(f"L={length}: {name} {s['seconds'] / e['seconds']:.1f}x faster" +
                      ("" if mem is None else f", {mem:.1f}x less peak memory") + " than softmax attention")
    for m in METHODS:
        ms = res['methods'][m]['memory_slope']
        print(f"log-log slope over L >= 1024, {m}: time {res['methods'][m]['time_slope']:.2f}, "
              f"memory {'-' if ms is None else f'{ms:.2f}'}")
    Path(__file__).with_name("attention_scaling.json").write_text(json.dumps(stamp(res), indent=2))
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", default="cpu")
    p.add_argument("--max-l", type=int, default=16384)
    a = p.parse_args()
    main(a.device, a.max_l)
