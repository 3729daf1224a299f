"""The compiled path: torch.compile (inductor) of the training step and of inference.

Inductor fuses CKANIO's element-wise Chebyshev work (tanh, arccos, cos of every input channel
and kernel tap), which dominates its CPU time; on the CPU it generates C++ and needs a C/C++
compiler. ``TrainConfig.compile`` / ``--compile``:

- ``"on"``   compile (a missing compiler is one clear error, before anything is written);
- ``"off"``  eager PyTorch;
- ``"auto"`` (default) compile when a compiler is present and the run is long enough to repay the
  compile time: at least ``AUTO_MIN_STEPS`` optimiser steps; otherwise eager, and the run's log
  says why. Measured on 2 CPU cores: benchmarks/compile_payoff.py (the step alone, interleaved)
  gave CKANIO x1.73 and a 39 s compile, repaid after 87 steps (2026-12-14); since the Chebyshev basis is written
  straight into the convolution's input (2026-12-17) eager CKANIO is 2.2x faster and compiling gains x1.22 for a
  70 s compile, repaid after 320 steps (RoNIN ResNet x1.11, 258 steps); inside the real training loop
  (the demo with --compile on, cold cache) epochs ran x1.1-1.3 faster and compiling two graphs
  (the full batch and each epoch's shorter last batch) added ~70 s, repaid after ~300 steps. The
  threshold keeps a 3x margin on the latter: the paper's protocol compiles, the demo (235 steps,
  370 s compiled against 353 s eager) and the tests stay eager.

The compiled module shares its parameters with the eager one, so checkpoints stay the eager
module's state dict and load anywhere. Inference pads the last batch to the batch size, so one
graph serves every batch (no recompilation for the remainder).
"""

from __future__ import annotations

import os
import shutil
import time

import torch

COMPILE_MODES = ("auto", "on", "off")
AUTO_MIN_STEPS = 1000
"""Optimiser steps from which "auto" compiles training (see the module docstring)."""


def compiler_missing() -> str | None:
    """None when torch.compile can build kernels here; else why not (one line)."""
    for name in (os.environ.get("CXX"), "g++", "c++", "clang++", "cc"):
        if name and shutil.which(name):
            return None
    return "no C/C++ compiler (g++, c++, clang++ or cc) on PATH: torch.compile's CPU backend needs one"


def decide(mode: str, steps: int) -> tuple[bool, str]:
    """(compile?, reason) for a training run of ``steps`` optimiser steps."""
    missing = compiler_missing()
    if mode == "off":
        return False, "--compile off"
    if mode == "on":
        return True, "--compile on"
    if missing:
        return False, f"eager: {missing}"
    if steps < AUTO_MIN_STEPS:
        return False, f"eager: {steps} steps < {AUTO_MIN_STEPS}, too few to repay the compile time (--compile on forces it)"
    return True, f"compiled: {steps} steps >= {AUTO_MIN_STEPS}"


def compile_module(module: torch.nn.Module) -> torch.nn.Module:
    """torch.compile with inductor and static shapes (one graph per input shape)."""
    return torch.compile(module, backend="inductor", dynamic=False)


class Timer:
    """Times the first call of a compiled callable (compilation + one step) apart from the rest."""

    def __init__(self) -> None:
        self.first: float | None = None
        self.rest: list[float] = []

    def __call__(self, fn, *args, **kwargs):
        t0 = time.perf_counter()
        out = fn(*args, **kwargs)
        dt = time.perf_counter() - t0
        if self.first is None:
            self.first = dt
        else:
            self.rest.append(dt)
        return out

    def compile_seconds(self) -> float:
        """First call minus a typical later one: the time compilation added."""
        if self.first is None:
            return 0.0
        typical = sorted(self.rest)[len(self.rest) // 2] if self.rest else 0.0
        return max(0.0, self.first - typical)
