"""Inside a Chebyshev-KAN: every edge's importance, symbolic fits of the important ones, pruning.

An edge is an (output o, input c) pair of one ChebyKANConv1d layer; its activation is the
tap-summed curve the workbench draws, phi_{o,c}(x) = sum_i (sum_k W[o, c, i, k]) T_i(tanh x)
(ckanio/models/layers/chebykan.py: each of the k taps has its own curve; the edge sums them, which is
what a constant input x on channel c sends to output o). A layer with the base branch (a working form, not the
paper's) has one more term, b_{o,c} silu(x): it is the last "basis function" of ``basis_values`` and the last
coefficient of ``edge_coefficients``, so every measure below covers it exactly.

- ``importance``: std over the layer's real inputs x_c (hooked on windows) of phi_{o,c}(x_c),
  pykan's measure of an edge (the spread of its output). With T the (n+1) basis values of the
  samples and a the edge's coefficients, phi = a . T, so std = sqrt(a^T Cov_c(T) a): exact, with
  one (n+1)x(n+1) covariance per input channel. Shape (C_out, C_in) per layer.
- ``fit_symbolic``: phi ~ a f(b x + c) + d for f in LIBRARY on the input range the edge sees;
  (b, c) on a grid (pykan's fit_params does the same), (a, d) by least squares; best R^2.
- ``prune``: zero the edges whose importance is under a threshold (their W[o, c, :, :] = 0).
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch

from ckanio.models.layers.chebykan import (
    ChebyKANConv1d,
    chebykan_layers,
    chebyshev_basis,
)

LIBRARY = {
    "0": lambda z: np.zeros_like(z), "x": lambda z: z, "x^2": lambda z: z ** 2, "x^3": lambda z: z ** 3,
    "|x|": np.abs, "tanh": np.tanh, "sin": np.sin, "exp": lambda z: np.exp(np.clip(z, -30, 30)),
    "sigmoid": lambda z: 1 / (1 + np.exp(-np.clip(z, -30, 30))),
}


POWERS = ("x^2", "x^3", "|x|")
ODD = ("tanh", "sin", "x^3")


@torch.no_grad()
def layer_inputs(model: torch.nn.Module, x: torch.Tensor, per_channel: int = 4000,
                 batch: int = 128, seed: int = 0) -> dict[str, np.ndarray]:
    """Forward hooks on every ChebyKAN layer: up to ``per_channel`` input samples per channel,
    {layer name: (C_in, S)}, drawn evenly over windows and positions. x: (B, 6, W) model inputs."""
    layers = chebykan_layers(model)
    seen: dict[str, list[np.ndarray]] = {n: [] for n, _ in layers}
    hooks = [m.register_forward_hook(lambda mod, inp, out, n=n: seen[n].append(inp[0].detach()
                                                                                   .transpose(0, 1).flatten(1).numpy()))
             for n, m in layers]
    try:
        model.eval()
        for i in range(0, len(x), batch):
            model(x[i:i + batch])
    finally:
        for h in hooks:
            h.remove()
    rng = np.random.default_rng(seed)
    out = {}
    for n, parts in seen.items():
        a = np.concatenate(parts, axis=1)
        keep = rng.choice(a.shape[1], min(per_channel, a.shape[1]), replace=False) if a.shape[1] > per_channel else \
            np.arange(a.shape[1])
        out[n] = a[:, np.sort(keep)].astype(np.float64)
    return out


def edge_coefficients(layer: ChebyKANConv1d) -> np.ndarray:
    """(C_out, C_in, n+1): the Chebyshev coefficients of phi_{o,c}, summed over taps (n+2 with a base branch: its
    tap-summed weight last)."""
    a = layer.coefficients().detach().sum(-1).double()
    if layer.base_weight is not None:
        a = torch.cat([a, layer.base_weight.detach().sum(-1).double()[:, :, None]], dim=-1)
    return a.numpy()


def basis_values(layer: ChebyKANConv1d, x: np.ndarray) -> np.ndarray:
    """x (..., S) -> (..., n+1, S): T_i(tanh x) as the layer computes them (then silu(x), with a base branch)."""
    xt = torch.as_tensor(x, dtype=torch.float64)
    t = chebyshev_basis(xt, layer.degree, layer.method)
    if layer.base_weight is not None:
        t = torch.cat([t, torch.nn.functional.silu(xt).unsqueeze(-2)], dim=-2)
    return t.numpy()


def importance(layer: ChebyKANConv1d, inputs: np.ndarray) -> np.ndarray:
    """(C_out, C_in) std of phi_{o,c}(x_c) over the samples inputs[c] (C_in, S)."""
    t = basis_values(layer, inputs)                                  # (C_in, n+1, S)
    tc = t - t.mean(axis=-1, keepdims=True)
    cov = np.einsum("cis,cjs->cij", tc, tc) / t.shape[-1]           # (C_in, n+1, n+1)
    a = edge_coefficients(layer)                                     # (C_out, C_in, n+1)
    var = np.einsum("oci,cij,ocj->oc", a, cov, a)
    return np.sqrt(np.clip(var, 0, None))


def edge_curve(layer: ChebyKANConv1d, o: int, c: int, x: np.ndarray) -> np.ndarray:
    """phi_{o,c}(x) for x (G,)."""
    return edge_coefficients(layer)[o, c] @ basis_values(layer, x[None])[0]


@dataclass
class SymbolicFit:
    function: str
    a: float
    b: float
    c: float
    d: float
    r2: float

    def formula(self) -> str:
        if self.function == "0":
            return f"{self.d:+.3g}"
        if self.function == "x":
            return f"{self.a:.3g}·x {self.d:+.3g}"
        inner = f"{self.b:.3g}·x{self.c:+.3g}" if abs(self.c) > 1e-9 else f"{self.b:.3g}·x"
        f = self.function.replace("x", f"({inner})") if "x" in self.function else f"{self.function}({inner})"
        return f"{self.a:.3g}·{f} {self.d:+.3g}"


def fit_symbolic(x: np.ndarray, y: np.ndarray, functions: tuple[str, ...] | None = None,
                 n_grid: int = 41) -> SymbolicFit:
    """Best a f(b x + c) + d over ``functions`` (default: LIBRARY) for samples (x, y): (b, c) on a grid
    (b log-spaced in +-[0.05, 20] / the x spread, c in [-5, 5]), (a, d) by least squares for every grid point
    at once, then the R^2 of the best."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    yc = y - y.mean()
    ss_tot = float(yc @ yc) or 1e-30
    scale = float(np.std(x)) or 1.0
    mags = np.geomspace(0.05, 20, n_grid) / scale
    b = np.concatenate([-mags[::-1], mags])[:, None, None]           # (2G, 1, 1)
    c = np.linspace(-5, 5, n_grid)[None, :, None]                    # (1, G, 1)
    best = SymbolicFit("0", 0.0, 0.0, 0.0, float(y.mean()), 1.0 if ss_tot < 1e-24 else 0.0)
    if ss_tot < 1e-24:  # a constant curve: "0" (plus its offset d) is exact
        return best
    for name in functions or tuple(LIBRARY):
        if name == "0":
            continue
        if name == "x":  # a f(b x + c) + d = (a b) x + (a c + d): b = 1, c = 0
            bb, cc = np.ones((1, 1, 1)), np.zeros((1, 1, 1))
        elif name in POWERS:  # the scale of b trades against a: b = 1, the shift on the x scale
            bb, cc = np.ones((1, 1, 1)), (np.linspace(-3, 3, n_grid) * scale)[None, :, None]
        else:
            bb, cc = b, c
        with np.errstate(over="ignore", invalid="ignore"):
            z = LIBRARY[name](bb * x[None, None, :] + cc)
        zc = z - z.mean(axis=-1, keepdims=True)
        denom = (zc * zc).sum(axis=-1)
        a = np.where(denom > 1e-18, (zc * yc).sum(axis=-1) / np.where(denom > 1e-18, denom, 1.0), 0.0)
        resid = ((yc - a[..., None] * zc) ** 2).sum(axis=-1)
        r2 = np.where(np.isfinite(resid), 1 - resid / ss_tot, -np.inf)
        i = np.unravel_index(int(np.argmax(r2)), r2.shape)
        if r2[i] > best.r2 + 1e-12:
            bi = float(np.broadcast_to(bb[..., 0], r2.shape)[i])
            ci = float(np.broadcast_to(cc[..., 0], r2.shape)[i])
            ai = float(a[i])
            d = float(y.mean() - ai * z[i].mean())
            best = SymbolicFit(name, ai, bi, ci, d, float(r2[i]))
    if best.b < 0 and best.function in ODD:      # a f(-|b| x - c) = -a f(|b| x + c)
        best = SymbolicFit(best.function, -best.a, -best.b, -best.c, best.d, best.r2)
    return best


@contextmanager
def pruned(model: torch.nn.Module, scores: dict[str, np.ndarray], threshold: float):
    """Within the block, every edge with importance < ``threshold`` has its weights zeroed
    (restored afterwards). ``scores``: {layer name: (C_out, C_in)}. Yields the fraction pruned."""
    layers = dict(chebykan_layers(model))
    saved, total, cut = {}, 0, 0
    try:
        with torch.no_grad():
            for name, s in scores.items():
                layer = layers[name]
                mask = torch.as_tensor(s < threshold)
                total, cut = total + mask.numel(), cut + int(mask.sum())
                saved[name] = (layer.weight.detach().clone(),
                               None if layer.base_weight is None else layer.base_weight.detach().clone())
                w = layer.weight.view(layer.out_channels, layer.in_channels, layer.degree + 1, layer.kernel_size)
                w[mask] = 0.0
                if layer.base_weight is not None:
                    layer.base_weight[mask] = 0.0
        yield cut / max(total, 1)
    finally:
        with torch.no_grad():
            for name, (w, base) in saved.items():
                layers[name].weight.copy_(w)
                if base is not None:
                    layers[name].base_weight.copy_(base)


def threshold_for(scores: dict[str, np.ndarray], fraction: float) -> float:
    """The importance under which ``fraction`` of all edges lie (0: none is pruned)."""
    allv = np.sort(np.concatenate([s.ravel() for s in scores.values()]))
    if fraction <= 0:
        return 0.0
    return float(allv[min(len(allv) - 1, int(math.ceil(fraction * len(allv))) - 1)]) + 1e-300
