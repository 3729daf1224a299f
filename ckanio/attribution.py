"""Which samples of an IMU window the prediction rests on: integrated gradients (captum, the kept
library for attribution; ``pip install 'ckanio[attribution]'``) of one output of any registered
model with respect to its input window.

    model_input(pred, k, window, history)   the model's input for window k (1, 6, H W), from predictions.h5
    attribute(model, x, target, baseline)   -> Attribution(values (6, H W), f_x, f_baseline, delta)

Targets: "vx", "vy" (m/s, the predicted world-frame velocity components) or "speed" (|v| over x, y).
Baseline: "mean" (each channel held at its mean over the window: no motion pattern, the same
orientation and average specific force; the default) or "zero" (all channels 0, which in the world
frame means free fall: every window's gravity then dominates). Completeness, sum of attributions =
f(x) - f(baseline), holds up to the integral's error (``delta``; Gauss-Legendre, ``steps`` points).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from ckanio.errors import UsageError

TARGETS = ("speed", "vx", "vy")
BASELINES = ("mean", "zero")
CHANNELS = ("gyro x", "gyro y", "gyro z", "acc x", "acc y", "acc z")


@dataclass
class Attribution:
    values: np.ndarray   # (6, L): contribution of each channel and sample to f(x) - f(baseline), in the target's unit
    f_x: float
    f_baseline: float
    delta: float         # sum(values) - (f_x - f_baseline)
    target: str
    baseline: str


def model_input(pred: dict, k: int, window: int, history: int = 1) -> torch.Tensor:
    """Window k's model input (1, 6, history * window) float32: the window and the ``history - 1``
    windows before it (RNIN), samples before the walk's start repeating its first sample, as in training."""
    if "features" not in pred:
        raise UsageError("predictions.h5 has no 'features' (made by an older version; run `workbench eval` again)")
    s = int(pred["window_start"][k])
    idx = np.clip(s + np.arange(-(history - 1) * window, window), 0, len(pred["features"]) - 1)
    return torch.from_numpy(np.ascontiguousarray(pred["features"][idx].T, dtype=np.float32))[None]


def _forward(model: torch.nn.Module, target: str):
    def f(x: torch.Tensor) -> torch.Tensor:  # (B, 6, L) -> (B,)
        v = model(x)
        if target == "speed":
            return torch.sqrt((v[:, :2] ** 2).sum(dim=1) + 1e-12)
        return v[:, "xyz".index(target[1])]
    return f


def attribute(model: torch.nn.Module, x: torch.Tensor, target: str = "speed", baseline: str = "mean",
              steps: int = 512) -> Attribution:
    if target not in TARGETS:
        raise UsageError(f"attribution target must be one of {', '.join(TARGETS)}, got {target!r}")
    if baseline not in BASELINES:
        raise UsageError(f"attribution baseline must be one of {', '.join(BASELINES)}, got {baseline!r}")
    try:
        from captum.attr import IntegratedGradients
    except ImportError:
        raise UsageError("input attribution needs captum (pip install 'ckanio[attribution]' or pip install captum)") \
            from None
    model = model.eval()
    param = next(model.parameters(), None)
    x = x.detach().to(param.dtype if param is not None else torch.float32)
    base = x.mean(dim=2, keepdim=True).expand_as(x).contiguous() if baseline == "mean" else torch.zeros_like(x)
    f = _forward(model, target)
    ig = IntegratedGradients(f)
    with torch.enable_grad():
        values, delta = ig.attribute(x, baselines=base, n_steps=steps, method="gausslegendre",
                                     internal_batch_size=min(steps, 64), return_convergence_delta=True)
    with torch.no_grad():
        fx, fb = float(f(x)[0]), float(f(base)[0])
    return Attribution(values[0].detach().numpy(), fx, fb, float(delta[0]), target, baseline)
