"""What torch.compile buys and costs, side by side in one run: for CKANIO and RoNIN ResNet, the
eager and compiled training step (batch 512) and inference (batch 1024), the compile time of
each, and the number of steps after which compiling has paid for itself. Sets
ckanio.compiled.AUTO_MIN_STEPS.

    python benchmarks/compile_payoff.py [--models ckanio ronin-resnet] [--steps 8] [--out benchmarks/compile_payoff.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import torch

from ckanio.compiled import compile_module
from ckanio.models import create_model
from ckanio.train import StepLoss


def _median(v: list[float]) -> float:
    return sorted(v)[len(v) // 2]


def train_times(model: torch.nn.Module, compiled: bool, steps: int, batch: int = 512) -> tuple[float, float]:
    """(first step s, median later step s)."""
    torch.manual_seed(0)
    model.train()
    step = StepLoss(model)
    fn = compile_module(step) if compiled else step
    opt = torch.optim.Adam(model.parameters(), 1e-4)
    x, y = torch.randn(batch, 6, 200), torch.randn(batch, 2)
    times = []
    for _ in range(steps + 1):
        t0 = time.perf_counter()
        loss = fn(x, y)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        times.append(time.perf_counter() - t0)
    return times[0], _median(times[1:])


@torch.no_grad()
def infer_times(model: torch.nn.Module, compiled: bool, steps: int, batch: int = 1024) -> tuple[float, float]:
    model.eval()
    fn = compile_module(model) if compiled else model
    x = torch.randn(batch, 6, 200)
    times = []
    for _ in range(steps + 1):
        t0 = time.perf_counter()
        fn(x)
        times.append(time.perf_counter() - t0)
    return times[0], _median(times[1:])


def main(models: list[str], steps: int, out: Path) -> dict:
    torch.set_num_threads(torch.get_num_threads())
    res: dict = {"device": "cpu", "dtype": "float32", "threads": torch.get_num_threads(), "torch": torch.__version__,
                 "machine": platform.machine(), "models": {}}
    for name in models:
        r = {}
        for kind, fn, batch in (("train", train_times, 512), ("infer", infer_times, 1024)):
            e_first, e = fn(create_model(name), False, steps)
            c_first, c = fn(create_model(name), True, steps)
            compile_s = c_first - c
            r[kind] = {"eager_s": e, "compiled_s": c, "speedup": e / c, "compile_s": compile_s,
                       "eager_win_s": batch / e, "compiled_win_s": batch / c,
                       "payoff_steps": compile_s / (e - c) if e > c else None}
            print(f"{name:14s} {kind:5s} eager {batch / e:7.0f} win/s  compiled {batch / c:7.0f} win/s  "
                  f"x{e / c:4.2f}  compile {compile_s:5.1f} s  pays off after "
                  f"{r[kind]['payoff_steps'] or float('inf'):.0f} steps", flush=True)
        res["models"][name] = r
    out.write_text(json.dumps(res, indent=2) + "\n")
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
    p.add_argument("--steps", type=int, default=8)
    p.add_argument("--out", type=Path, default=Path(__file__).with_name("compile_payoff.json"))
    a = p.parse_args()
    main(a.models, a.steps, a.out)
