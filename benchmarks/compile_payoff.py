"""What torch.compile buys and costs, measured side by side: CKANIO and RoNIN ResNet, eager and
compiled, training step (batch 512) and inference (batch 1024). This machine's speed drifts by
20-40 % within minutes, so the four variants of each kind run interleaved, round after round,
and each figure is the median over rounds: the ratios hold even when the machine does not.
Reports the compile time (first call minus a typical one), the steps after which compiling has
paid for itself, the share of the fp32 matmul peak (FLOPs of convolutions and matmuls only), and
CKANIO's training rate against ResNet's, each at its best backend. Sets
ckanio.utils.torch_compile.AUTO_MIN_STEPS.

    python benchmarks/compile_payoff.py [--models ckanio ronin-resnet] [--rounds 12]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

import torch

from ckanio.engine.trainer import StepLoss
from ckanio.models import create_model
from ckanio.utils.torch_compile import compile_module

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import matmul_peak as _peak  # noqa: E402  (the machine, measured in the same run)
from machine import stamp


def _median(v: list[float]) -> float:
    return sorted(v)[len(v) // 2]


def train_runner(name: str, compiled: bool, batch: int = 512):
    torch.manual_seed(0)
    model = create_model(name).train()
    step = StepLoss(model)
    fn = compile_module(step) if compiled else step
    opt = torch.optim.Adam(model.parameters(), 1e-4)
    x, y = torch.randn(batch, 6, 200), torch.randn(batch, 2)

    def run():
        loss = fn(x, y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
    return run


def infer_runner(name: str, compiled: bool, batch: int = 1024):
    torch.manual_seed(0)
    model = create_model(name).eval()
    fn = compile_module(model) if compiled else model
    x = torch.randn(batch, 6, 200)

    def run():
        with torch.no_grad():
            fn(x)
    return run


def interleaved(runners: dict, rounds: int) -> dict:
    """{key: (first call s, median of later calls s)}, the later calls taken round-robin."""
    first, times = {}, {k: [] for k in runners}
    for k, run in runners.items():
        t0 = time.perf_counter()
        run()
        first[k] = time.perf_counter() - t0
    for _ in range(rounds):
        for k, run in runners.items():
            t0 = time.perf_counter()
            run()
            times[k].append(time.perf_counter() - t0)
    return {k: (first[k], _median(times[k])) for k in runners}


def train_flops(name: str, batch: int = 512) -> float:
    """FLOPs of one forward + backward (matmuls and convolutions; element-wise work is not counted)."""
    from torch.utils.flop_counter import FlopCounterMode
    model = create_model(name).train()
    x, y = torch.randn(batch, 6, 200), torch.randn(batch, 2)
    with FlopCounterMode(display=False) as counter:
        ((model(x) - y) ** 2).mean().backward()
    return float(counter.get_total_flops())


def matmul_peak(n: int = 2048) -> float:
    return _peak(None, n)  # benchmarks/machine.py


def main(models: list[str], rounds: int, out: Path) -> dict:
    res: dict = {"device": "cpu", "dtype": "float32", "threads": torch.get_num_threads(), "torch": torch.__version__,
                 "machine": platform.machine(), "rounds": rounds, "matmul_peak_gflops": matmul_peak() / 1e9,
                 "models": {m: {} for m in models}}
    print(f"device cpu, dtype float32, torch {torch.__version__}; fp32 matmul peak {res['matmul_peak_gflops']:.0f} "
          f"GFLOP/s, {res['threads']} threads, {rounds} interleaved rounds")
    for kind, make, batch in (("train", train_runner, 512), ("infer", infer_runner, 1024)):
        runners = {(m, c): make(m, c) for m in models for c in (False, True)}
        timed = interleaved(runners, rounds)
        for m in models:
            (e_first, e), (c_first, c) = timed[(m, False)], timed[(m, True)]
            compile_s = max(0.0, c_first - c)
            r = {"eager_s": e, "compiled_s": c, "speedup": e / c, "compile_s": compile_s,
                 "eager_win_s": batch / e, "compiled_win_s": batch / c,
                 "payoff_steps": compile_s / (e - c) if e > c else None}
            res["models"][m][kind] = r
            print(f"{m:14s} {kind:5s} eager {batch / e:7.0f} win/s  compiled {batch / c:7.0f} win/s  x{e / c:4.2f}  "
                  f"compile {compile_s:5.1f} s  pays off after {r['payoff_steps'] or float('inf'):.0f} steps", flush=True)
    for m in models:
        flops = train_flops(m)
        t = res["models"][m]["train"]
        for mode in ("eager", "compiled"):
            t[f"{mode}_share_of_peak"] = flops / t[f"{mode}_s"] / 1e9 / res["matmul_peak_gflops"]
        t["gflop_per_step"] = flops / 1e9
        print(f"{m:14s} training: {flops / 1e9:.0f} GFLOP per step (convolutions, matmuls); share of the matmul peak "
              f"eager {t['eager_share_of_peak']:.0%}, compiled {t['compiled_share_of_peak']:.0%}")
    if {"ckanio", "ronin-resnet"} <= set(models):
        for kind in ("train", "infer"):
            best = {m: min(res["models"][m][kind]["eager_s"], res["models"][m][kind]["compiled_s"])
                    for m in ("ckanio", "ronin-resnet")}
            res[f"ckanio_vs_resnet_{kind}_at_best"] = best["ronin-resnet"] / best["ckanio"]
            print(f"{kind}, each at its best backend: CKANIO {res[f'ckanio_vs_resnet_{kind}_at_best']:.2f}x RoNIN ResNet's "
                  f"windows/s (goal {1.3 if kind == 'train' else 1.2})")
    out.write_text(json.dumps(stamp(res), indent=2) + "\n")
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
    p.add_argument("--rounds", type=int, default=12)
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("compile_payoff.json"))
    a = p.parse_args()
    main(a.models, a.rounds, a.out)
