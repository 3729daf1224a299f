"""Training health: what every layer is doing while the network trains, recorded every ``health_every`` optimiser
steps (TrainConfig) into RUN/health.h5, and read back as one-line verdicts.

A layer is every module that owns parameters itself (Chebyshev-KAN and plain convolutions, BatchNorm, Linear,
LSTM) plus every EKSA block as a whole. Per record (a training step s, on that step's own batch):

    grad_norm      (S, N)  ||dL/dw|| over the layer's own parameters, before clipping
    update_ratio   (S, N)  ||w_after - w_before|| / ||w_before|| of that step (rule of thumb: about 1e-3)
    act_mean       (S, N)  mean of the layer's output;  act_std (S, N) its standard deviation
    saturation     (S, N)  KAN layers: share of inputs with |tanh x| > 0.99 (NaN elsewhere; this and the next two on
                   the batch's first SAMPLE_WINDOWS windows)
    clipped        (S, N)  KAN layers: share with |tanh x| > 1 - 1e-6, clipped before arccos: zero gradient there
    order_energy   (S, N, D)  KAN layers: ||Y_i||^2 / sum_j ||Y_j||^2 with Y_i = W_i * T_i(tanh x) the output of
                   Chebyshev order i alone (D = the largest degree + 1; NaN elsewhere)
    step, loss, lr (S,)    the step number (1-based, counted over the whole run), its batch loss, its LR
    out_std, target_std (S,)  std of the model's output and of the batch's targets (a model on its starting plateau
                   predicts close to the mean: its output spread is a small share of the targets')
    layers, kinds  attributes: the N layer names (module paths) and kinds ("kan", "conv", "batchnorm", "linear",
                   "eksa", "other"); every, steps_per_epoch: attributes too

The armed step runs eagerly (a compiled step does not call module hooks), so the cost is that of one eager step
plus one extra convolution per Chebyshev order of each KAN layer, every ``health_every`` steps (measured in the
docs/results.md). Resumed runs keep the rows of the steps before the resumed epoch.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from ckanio.models.layers.chebykan import CLIP_EPS, ChebyKANConv1d, chebyshev_basis
from ckanio.storage.atomic import atomic_h5

HEALTH = "health.h5"
SATURATED = 0.99
SAMPLE_WINDOWS = 32
"""saturation, clipped and order_energy are measured on the first this many windows of the step's batch (the
batch is shuffled: an unbiased sample), which keeps an armed step cheap (benchmarks/health_cost.py)."""
WEIGHT_KINDS = ("kan", "conv", "linear")
"""Layers whose update/weight ratio the verdicts judge (weight matrices; not BatchNorm's per-channel scale)."""
METRICS = ("grad_norm", "update_ratio", "act_mean", "act_std", "saturation", "clipped")


def _kind(module: nn.Module) -> str:
    if isinstance(module, ChebyKANConv1d):
        return "kan"
    if isinstance(module, nn.modules.conv._ConvNd):
        return "conv"
    if isinstance(module, nn.modules.batchnorm._BatchNorm):
        return "batchnorm"
    if isinstance(module, nn.Linear):
        return "linear"
    if type(module).__name__ == "EKSA":
        return "eksa"
    return "other"


def health_layers(model: nn.Module) -> list[tuple[str, nn.Module]]:
    """(name, module) of every layer the record follows, in module order: modules with parameters of their own, and
    EKSA blocks whole (their Linear layers are then not listed again)."""
    out, inside_eksa = [], []
    for name, m in model.named_modules():
        if any(name.startswith(p + ".") for p in inside_eksa):
            continue
        if _kind(m) == "eksa":
            inside_eksa.append(name)
            out.append((name, m))
        elif any(True for _ in m.parameters(recurse=False)):
            out.append((name or type(m).__name__, m))
    return out


def _params(module: nn.Module, kind: str) -> list[torch.Tensor]:
    return [p for p in module.parameters(recurse=(kind == "eksa")) if p.requires_grad]


@torch.no_grad()
def kan_input_stats(layer: ChebyKANConv1d, x: torch.Tensor) -> tuple[float, float, np.ndarray]:
    """(saturation share, clipped share, order energy shares (degree+1,)) of a KAN layer's input x (B, C_in, L)."""
    u = torch.tanh(x.float()).abs()
    sat, clipped = float((u > SATURATED).float().mean()), float((u > 1 - CLIP_EPS).float().mean())
    basis = chebyshev_basis(x.float(), layer.degree, layer.method)                      # (B, C_in, n+1, L)
    w = layer.coefficients().float()                                                     # (C_out, C_in, n+1, k)
    energy = np.array([float((F.conv1d(basis[:, :, i], w[:, :, i], stride=layer.stride,
                                       padding=layer.kernel_size // 2) ** 2).sum()) for i in range(layer.degree + 1)])
    return sat, clipped, energy / max(energy.sum(), 1e-30)


class HealthRecorder:
    """Follows ``model``'s layers; ``due(step)`` says whether to arm the coming step; the trainer calls ``arm``
    before its forward, ``after_backward`` before clipping and the optimiser step, ``after_step`` after it."""

    def __init__(self, model: nn.Module, every: int, run_dir: Path | None = None, steps_per_epoch: int = 0) -> None:
        self.every, self.path = every, (Path(run_dir) / HEALTH if run_dir is not None else None)
        self.steps_per_epoch = steps_per_epoch
        self.layers = health_layers(model)
        self.kinds = [_kind(m) for _, m in self.layers]
        self.depth = max([m.degree + 1 for _, m in self.layers if isinstance(m, ChebyKANConv1d)], default=1)
        self.rows: list[dict] = []
        self._hooks: list = []
        self._current: dict | None = None
        self._before: list[list[torch.Tensor]] = []

    def due(self, step: int) -> bool:
        return self.every > 0 and step % self.every == 0

    def arm(self, step: int, model: nn.Module | None = None, y: torch.Tensor | None = None) -> None:
        n = len(self.layers)
        self._current = {"step": step, **{k: np.full(n, np.nan) for k in METRICS},
                         "order_energy": np.full((n, self.depth), np.nan), "out_std": np.nan,
                         "target_std": float(y.float().std()) if y is not None and y.numel() > 1 else np.nan}
        for i, (_, m) in enumerate(self.layers):
            self._hooks.append(m.register_forward_hook(self._hook(i)))
        if model is not None:
            self._hooks.append(model.register_forward_hook(self._output_hook))

    def _output_hook(self, module, inputs, output) -> None:
        if self._current is not None and torch.is_tensor(output) and output.numel() > 1:
            self._current["out_std"] = float(output.detach().float().std())

    def _hook(self, i: int):
        def hook(module, inputs, output):
            cur = self._current
            out = output[0] if isinstance(output, tuple) else output
            if cur is None or not torch.is_tensor(out):
                return
            out = out.detach().float()
            cur["act_mean"][i], cur["act_std"][i] = float(out.mean()), float(out.std())
            if isinstance(module, ChebyKANConv1d):
                sat, clipped, energy = kan_input_stats(module, inputs[0].detach()[:SAMPLE_WINDOWS])
                cur["saturation"][i], cur["clipped"][i] = sat, clipped
                cur["order_energy"][i, :len(energy)] = energy
        return hook

    def after_backward(self) -> None:
        cur = self._current
        if cur is None:
            return
        for h in self._hooks:
            h.remove()
        self._hooks = []
        self._before = []
        for i, ((_, m), kind) in enumerate(zip(self.layers, self.kinds)):
            ps = _params(m, kind)
            grads = [p.grad.detach().float().pow(2).sum() for p in ps if p.grad is not None]
            cur["grad_norm"][i] = float(torch.stack(grads).sum().sqrt()) if grads else np.nan
            self._before.append([p.detach().clone() for p in ps])

    def after_step(self, loss: torch.Tensor, lr: float) -> None:
        cur = self._current
        if cur is None:
            return
        for i, ((_, m), kind) in enumerate(zip(self.layers, self.kinds)):
            ps, before = _params(m, kind), self._before[i]
            w0 = sum(float(b.float().pow(2).sum()) for b in before)
            dw = sum(float((p.detach().float() - b.float()).pow(2).sum()) for p, b in zip(ps, before))
            cur["update_ratio"][i] = np.sqrt(dw / w0) if w0 > 0 else np.nan
        cur["loss"], cur["lr"] = float(loss.detach()), float(lr)
        self.rows.append(cur)
        self._current, self._before = None, []

    def disarm(self) -> None:
        """Drop an armed step that did not finish (its hooks removed, nothing recorded)."""
        for h in self._hooks:
            h.remove()
        self._hooks, self._current, self._before = [], None, []

    def resume(self, first_step: int) -> None:
        """Keep the stored rows of the steps before ``first_step`` (a resumed run does the later ones again)."""
        if self.path is None or not self.path.is_file():
            return
        old = read_health(self.path.parent)
        if old is None or list(old["layers"]) != [n for n, _ in self.layers]:
            return
        keep = old["step"] < first_step
        for j in np.flatnonzero(keep):
            self.rows.append({"step": int(old["step"][j]), "loss": float(old["loss"][j]), "lr": float(old["lr"][j]),
                              "out_std": float(old["out_std"][j]), "target_std": float(old["target_std"][j]),
                              "order_energy": old["order_energy"][j], **{k: old[k][j] for k in METRICS}})

    def write(self) -> None:
        """RUN/health.h5, whole, atomically (small: a few KB per record)."""
        if self.path is None or not self.rows:
            return
        with atomic_h5(self.path) as f:
            f.attrs["meaning"] = __doc__.split("\n\n")[1].strip()
            f.attrs["layers"] = [n for n, _ in self.layers]
            f.attrs["kinds"] = self.kinds
            f.attrs["every"] = self.every
            f.attrs["steps_per_epoch"] = self.steps_per_epoch
            for key in ("step", "loss", "lr", "out_std", "target_std"):
                f.create_dataset(key, data=np.array([r[key] for r in self.rows]))
            for key in (*METRICS, "order_energy"):
                f.create_dataset(key, data=np.stack([r[key] for r in self.rows]).astype(np.float32))


def read_health(run_dir: Path) -> dict | None:
    """RUN/health.h5 as {name: array} plus "layers", "kinds" (lists) and "every"; None where the run has none."""
    path = Path(run_dir) / HEALTH
    if not path.is_file():
        return None
    import h5py
    with h5py.File(path, "r") as f:
        out = {k: f[k][()] for k in f.keys()}
        out["layers"] = [str(x) for x in f.attrs["layers"]]
        out["kinds"] = [str(x) for x in f.attrs["kinds"]]
        out["every"] = int(f.attrs["every"])
        out["steps_per_epoch"] = int(f.attrs.get("steps_per_epoch", 0))
    return out


def metric(h: dict, key: str, rows=slice(None)) -> np.ndarray:
    """(S, N) values of ``key`` for the records ``rows``: a stored metric, or "t0_energy", order 0's share of
    ``order_energy`` (what the views draw)."""
    return h["order_energy"][rows, :, 0] if key == "t0_energy" else h[key][rows]


def verdicts_markdown(h: dict | None) -> str:
    """The verdicts as a Markdown list (the recording's and the live stream's text view)."""
    return "\n".join(f"- {v}" for v in verdicts(h))


def verdicts(h: dict | None) -> list[str]:
    """One line per problem the record shows (at its last step unless said), or one line that there is none.

    Rules: a KAN layer with > 10 % of tanh inputs saturated, or > 1 % clipped before arccos; a layer whose update
    is < 1e-5 or > 1e-1 of its weights (median over the last third of the records; the rule of thumb is ~1e-3); an
    (KAN, convolution and linear layers only); an output that collapsed (std < 1e-4); gradient norms that span more than 1e4 between layers; a KAN layer with
    > 90 % of its output energy in T_0 (a constant in its input); a model output whose std is under 30 % of the
    batch targets' (it still predicts close to the mean)."""
    if h is None or not len(h["step"]):
        return ["training health: no record (trained before it existed, or --health-every 0)"]
    names, kinds, last, step = h["layers"], h["kinds"], -1, int(h["step"][-1])
    lines: list[str] = []
    for i, name in enumerate(names):
        if kinds[i] != "kan":
            continue
        sat, clipped, t0 = h["saturation"][last, i], h["clipped"][last, i], h["order_energy"][last, i, 0]
        if sat > 0.10:
            lines.append(f"{name}: {sat:.0%} of tanh inputs saturated (|tanh x| > {SATURATED}) at step {step}")
        if clipped > 0.01:
            lines.append(f"{name}: {clipped:.1%} of inputs clipped before arccos (zero gradient) at step {step}")
        if t0 > 0.9:
            lines.append(f"{name}: {t0:.0%} of its output energy in T_0 at step {step} (a constant in its input)")
    tail = h["update_ratio"][-max(1, len(h["step"]) // 3):]
    for i, name in enumerate(names):
        col = tail[:, i][np.isfinite(tail[:, i])]
        if not len(col) or kinds[i] not in WEIGHT_KINDS:  # the rule of thumb is about weight matrices: a BatchNorm
            continue                                      # gamma started at 0 (zero residual init) moves by ~itself
        ratio = float(np.median(col))
        if ratio < 1e-5:
            lines.append(f"{name}: weights barely move (update/weight {ratio:.1e}, rule of thumb ~1e-3)")
        elif ratio > 1e-1:
            lines.append(f"{name}: updates of {ratio:.1e} of its weights per step (rule of thumb ~1e-3)")
        if h["act_std"][last, i] < 1e-4:
            lines.append(f"{name}: output collapsed (std {h['act_std'][last, i]:.1e}) at step {step}")
    g = h["grad_norm"][last]
    ok = np.isfinite(g) & (g > 0)
    if ok.sum() >= 2 and g[ok].max() / g[ok].min() > 1e4:
        lo, hi = int(np.flatnonzero(ok)[np.argmin(g[ok])]), int(np.flatnonzero(ok)[np.argmax(g[ok])])
        lines.append(f"gradient norms span {g[ok].max() / g[ok].min():.0e} at step {step} "
                     f"({names[lo]} {g[lo]:.1e} .. {names[hi]} {g[hi]:.1e})")
    out, target = h.get("out_std", [np.nan])[last], h.get("target_std", [np.nan])[last]
    if np.isfinite(out) and np.isfinite(target) and target > 0 and out < 0.3 * target:
        lines.append(f"output: its spread is {out / target:.0%} of the targets' at step {step} (std {out:.2f} against "
                     f"{target:.2f}): the model still predicts close to the mean (a starting plateau)")
    if not lines:
        lines.append(f"training health: no warning over {len(h['step'])} records (steps {int(h['step'][0])}-{step})")
    return lines
