"""1-D Chebyshev-KAN layer, the paper's eq. (1)-(4).

    X'  = arccos(tanh X)                     (1)   X: (B, C, L) -> X' in (0, pi)
    T_n(x) = cos(n arccos x)                 (2)
    T_n(tanh X) = cos(n X')                  (3)
    Y   = sum_{i=0..n} W_i * T_i(tanh X)     (4)

"Shapes compatible with T_i" (the paper's wording) is read as in KAN convolutions: each W_i is a
1-D convolution kernel (C_out, C_in, k), so every kernel tap of every input channel carries its own
learnable activation phi(x) = sum_i w_i T_i(tanh x). Implemented as one Conv1d over the
(C_in * (n+1))-channel stack of basis functions; channel c*(n+1)+i holds T_i of input c.

Working form (not in the paper): ``base=True`` adds the base branch that pykan, efficient-kan and
torch-conv-kan all have beside the spline or polynomial terms, Y += W_b * silu(X), one (C_out, C_in, k)
kernel, so every activation is phi(x) = w_b silu(x) + sum_i w_i T_i(tanh x). Off by default (eq. 4 has none);
docs/results.md "CKANIO that learns" measures it.

Numerical safety: tanh(X) is clipped to [-1 + 1e-6, 1 - 1e-6] before arccos, where
d arccos/dx = -1/sqrt(1 - x^2) is finite (<= 708); outside the clip the gradient is 0, not NaN.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from ckanio.models.layers.chebykan_layout import layout_basis, layout_kernel, t0_kernel, t0_share

CLIP_EPS = 1e-6
METHODS = ("trig", "recurrence", "fused", "layout")


def chebyshev_terms(u: torch.Tensor, degree: int) -> torch.Tensor:
    """T_0..T_degree(u) by the three-term recurrence T_{n+1} = 2 u T_n - T_{n-1}: (..., L) -> (..., degree+1, L)."""
    terms = [torch.ones_like(u), u]
    for _ in range(2, degree + 1):
        terms.append(2 * u * terms[-1] - terms[-2])
    return torch.stack(terms[: degree + 1], dim=-2)


class _FusedChebyshev(torch.autograd.Function):
    """T_0..T_n(tanh x) by the three-term recurrence, with an analytic backward:
    dT_n/du = n U_{n-1}(u) (Chebyshev polynomials of the second kind, by their own recurrence),
    du/dx = 1 - u^2. Saves only u for backward instead of every intermediate."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, degree: int) -> torch.Tensor:
        u = torch.tanh(x)
        ctx.save_for_backward(u)
        ctx.degree = degree
        return chebyshev_terms(u, degree)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        (u,) = ctx.saved_tensors
        gu = torch.zeros_like(u)
        u_prev, u_cur = torch.ones_like(u), 2 * u  # U_0, U_1
        for n in range(1, ctx.degree + 1):
            gu.add_(grad[..., n, :] * (n * u_prev))  # dT_n/du = n U_{n-1}
            u_prev, u_cur = u_cur, 2 * u * u_cur - u_prev
        return gu * (1 - u * u), None


def chebyshev_basis(x: torch.Tensor, degree: int, method: str = "trig") -> torch.Tensor:
    """T_0..T_degree of tanh(x): (..., L) -> (..., degree+1, L).

    ``method="trig"`` is the paper's form cos(n arccos(tanh x)); ``"recurrence"`` computes the
    same polynomials by T_{n+1} = 2 u T_n - T_{n-1} (u = tanh x) without arccos, through autograd;
    ``"fused"`` does the same with a hand-written backward that keeps only u; ``"layout"`` is the recurrence a layer
    writes straight into its convolution's input (chebykan_layout.py); as a stack here it is the recurrence.
    """
    u = torch.tanh(x)
    if method == "trig":
        theta = torch.arccos(u.clamp(-1 + CLIP_EPS, 1 - CLIP_EPS))  # X', eq. (1)
        n = torch.arange(degree + 1, device=x.device, dtype=x.dtype)
        return torch.cos(theta.unsqueeze(-2) * n.view(-1, 1))      # eq. (3)
    if method == "fused":
        return _FusedChebyshev.apply(x, degree)
    if method in ("recurrence", "layout"):
        return chebyshev_terms(u, degree)
    raise ValueError(f"unknown Chebyshev method {method!r}")


class ChebyKANConv1d(nn.Module):
    """(B, C_in, L) -> (B, C_out, L_out): eq. (4) with W_i as 1-D convolution kernels."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int = 3, stride: int = 1,
                 degree: int = 4, method: str = "trig", base: bool = False) -> None:
        super().__init__()
        if method not in METHODS:
            raise ValueError(f"unknown Chebyshev method {method!r}; one of {', '.join(METHODS)}")
        if method == "layout" and degree < 1:
            raise ValueError("chebyshev 'layout' needs degree >= 1")
        self.in_channels, self.out_channels = in_channels, out_channels
        self.kernel_size, self.stride, self.degree, self.method = kernel_size, stride, degree, method
        # (C_out, C_in*(n+1), k); ChebyKAN's initialisation: std 1 / sqrt(fan_in of the basis stack)
        self.weight = nn.Parameter(torch.empty(out_channels, in_channels * (degree + 1), kernel_size))
        nn.init.normal_(self.weight, std=1.0 / math.sqrt(in_channels * (degree + 1) * kernel_size))
        self.base_weight = None
        if base:  # torch-conv-kan's base convolution: kaiming-uniform, as nn.Conv1d's own default
            self.base_weight = nn.Parameter(torch.empty(out_channels, in_channels, kernel_size))
            nn.init.kaiming_uniform_(self.base_weight, a=math.sqrt(5))

    def basis(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C_in, L) -> (B, C_in*(n+1), L), channel c*(n+1)+i = T_i(tanh x_c)."""
        b = chebyshev_basis(x, self.degree, self.method)            # (B, C_in, n+1, L)
        return b.flatten(1, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        pad = self.kernel_size // 2
        if self.method == "layout":  # T_1..T_n written into the convolution's input, T_0 as a bias (chebykan_layout.py)
            w = layout_kernel(self.weight, self.in_channels, self.degree)
            y = F.conv1d(layout_basis(x, self.degree), w, stride=self.stride, padding=pad)
            y = y + t0_share(t0_kernel(self.weight, self.in_channels, self.degree), x.shape[-1], self.stride, pad)
        else:
            y = F.conv1d(self.basis(x), self.weight, stride=self.stride, padding=pad)
        if self.base_weight is not None:
            y = y + F.conv1d(F.silu(x), self.base_weight, stride=self.stride, padding=pad)
        return y

    def coefficients(self) -> torch.Tensor:
        """(C_out, C_in, n+1, k) Chebyshev coefficients of every (output, input, tap) activation."""
        return self.weight.view(self.out_channels, self.in_channels, self.degree + 1, self.kernel_size)

    @torch.no_grad()
    def activation_curves(self, x: torch.Tensor) -> torch.Tensor:
        """phi_{o,c}(x) = sum_i (sum_k W[o, c, i, k]) T_i(tanh x): the response of output o to a
        constant input x on channel c alone. x: (G,) -> (C_out, C_in, G)."""
        x = x.to(self.weight)
        basis = chebyshev_basis(x, self.degree, self.method)  # (n+1, G)
        curves = torch.einsum("oci,ig->ocg", self.coefficients().sum(-1), basis)
        if self.base_weight is not None:
            curves = curves + self.base_weight.sum(-1)[:, :, None] * F.silu(x)
        return curves

    def extra_repr(self) -> str:
        return (f"{self.in_channels}, {self.out_channels}, kernel_size={self.kernel_size}, "
                f"stride={self.stride}, degree={self.degree}, method={self.method!r}"
                + (", base=True" if self.base_weight is not None else ""))


def chebykan_layers(model: nn.Module) -> list[tuple[str, "ChebyKANConv1d"]]:
    """Every Chebyshev-KAN layer of a model, (qualified name, layer), in module order; [] for a baseline."""
    return [(n, m) for n, m in model.named_modules() if isinstance(m, ChebyKANConv1d)]
