"""Which samples of an IMU window the prediction rests on: integrated gradients (captum, the kept
library for attribution; ``pip install 'ckanio[attribution]'``) of one output of any registered
model with respect to its input window.

    model_input(pred, k, window, history)   the model's input for window k (1, 6, H W), from predictions.h5
    attribute(model, x, target, baseline)   -> Attribution(values (6, H W), f_x, f_baseline, delta)

Targets: "vx", "vy" (m/s, the predicted world-frame velocity components) or "speed": the velocity along
the direction predicted for x itself, v . u with u = v(x) / |v(x)| held fixed, which equals |v(x)| at x
and, unlike |v|, has no kink where a path from the baseline passes v = 0 (a kink there broke
completeness by 30 % on a trained model).
Baseline: "mean" (each channel held at its mean over the window: no motion pattern, the same
orientation and average specific force; the default) or "zero" (all channels 0, which in the world
frame means free fall: every window's gravity then dominates). Completeness, sum of attributions =
f(x) - f(baseline), holds up to the integral's error (``delta``; Gauss-Legendre): the points double from
``steps`` until |delta| <= ``tolerance`` |f(x) - f(baseline)| or ``max_steps`` (a trained CKANIO needed 2048
on a window whose path starts steeply at the mean baseline; ReLU networks' kinks need a few hundred).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch

from ckanio.utils.errors import UsageError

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
    steps: int = 0       # integration points used
    tolerance: float = 0.01
    """The completeness asked for: |delta| <= tolerance |f_x - f_baseline|."""

    @property
    def converged(self) -> bool:
        """Whether completeness holds within ``tolerance`` (False: ``max_steps`` ran out first)."""
        return abs(self.delta) <= self.tolerance * abs(self.f_x - self.f_baseline) + 1e-9

    @property
    def completeness_error(self) -> float:
        """|sum(values) - (f_x - f_baseline)| / |f_x - f_baseline|."""
        gap = self.f_x - self.f_baseline
        return abs(float(self.values.sum()) - gap) / max(abs(gap), 1e-12)


def model_input(pred: dict, k: int, window: int, history: int = 1) -> torch.Tensor:
    """Window k's model input (1, 6, history * window) float32: the window and the ``history - 1``
    windows before it (RNIN), samples before the walk's start repeating its first sample, as in training."""
    if "features" not in pred:
        raise UsageError("predictions.h5 has no 'features' (made by an older version; run `workbench eval` again)")
    idx = input_samples(pred, k, window, history)
    return torch.from_numpy(np.ascontiguousarray(pred["features"][idx].T, dtype=np.float32))[None]


def input_samples(pred: dict, k: int, window: int, history: int = 1) -> np.ndarray:
    """(history * window,) indices into the walk's samples (features, t_features) of window k's model input."""
    s = int(pred["window_start"][k])
    return np.clip(s + np.arange(-(history - 1) * window, window), 0, len(pred["features"]) - 1)


def _forward(model: torch.nn.Module, target: str, x: torch.Tensor):
    if target == "speed":
        with torch.no_grad():
            v = model(x)[0, :2]
            u = v / v.norm().clamp_min(1e-12)

    def f(z: torch.Tensor) -> torch.Tensor:  # (B, 6, L) -> (B,)
        v = model(z)
        if target == "speed":
            return v[:, :2] @ u
        return v[:, "xyz".index(target[1])]
    return f


def attribute(model: torch.nn.Module, x: torch.Tensor, target: str = "speed", baseline: str = "mean",
              steps: int = 128, tolerance: float = 0.01, max_steps: int = 4096) -> Attribution:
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
    f = _forward(model, target, x)
    ig = IntegratedGradients(f)
    with torch.no_grad():
        fx, fb = float(f(x)[0]), float(f(base)[0])
    while True:
        with torch.enable_grad():
            values, delta = ig.attribute(x, baselines=base, n_steps=steps, method="gausslegendre",
                                         internal_batch_size=min(steps, 64), return_convergence_delta=True)
        if abs(float(delta[0])) <= tolerance * abs(fx - fb) + 1e-9 or steps >= max_steps:
            break
        steps *= 2
    out = Attribution(values[0].detach().numpy(), fx, fb, float(delta[0]), target, baseline, steps, tolerance)
    if not out.converged:
        warnings.warn(f"integrated gradients reached max_steps={max_steps} without completeness: the contributions "
                      f"miss f(x) - f(baseline) by {100 * out.completeness_error:.1f} % (asked: {100 * tolerance:g} %)",
                      AttributionWarning, stacklevel=2)
    return out


class AttributionWarning(UserWarning):
    """Attributions that do not add up to f(x) - f(baseline) within the tolerance asked for."""
