"""Efficient Kernel-based Self-Attention, the paper's eq. (5)-(8).

Input X_R^T (B, L, C). Q, K, V = linear projections, each (B, L, C). For a query q and key k
(rows, C-vectors), with centred and normalised q~ = (q - mu(q)) / ||q - mu(q)||:

    rho(q, k)^2 = (q~ . k~)^2                        squared Pearson correlation  (5)
    KF(q, k)    = exp(rho^2)                         the exact kernel              (6)
    f(q)        = sum_{n=0..N} q~^(2n) / sqrt(n!)    the paper's finite map (element-wise powers)
    EKSA        = (f_Q f_K^T) V = f_Q (f_K^T V)      cost O(L C^2), no L x L matrix  (8)

What this file adds where the paper is silent, measured in tests/benchmarks:
- Truncation order N (``order``, default 2, the terms n = 0..2).
- A row normaliser (``normalize="row"``, default): out_l = f_q_l (f_K^T V) / (f_q_l . sum_j f_k_j),
  so attention rows sum to 1 as in softmax attention. Without it the output grows with L and C
  (every f entry is >= 1). ``normalize="none"`` is the literal eq. (8).
- Residual connection and an output projection: y = X + W_o EKSA(Q, K, V).

Honest caveat (see tests/test_eksa.py): the paper's map is *not* a feature map of exp(rho^2).
<f(q), f(k)> = sum_c (sum_n q~_c^2n/sqrt n!)(sum_m k~_c^2m/sqrt m!) mixes channels element-wise,
whereas exp((q~.k~)^2) needs tensor powers of dimension C^2n. ``kernel_gap`` measures the gap.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn

from ckanio.models.layers.eksa_kernels import (
    EPS,
    KERNELS,
    essa_attention,
    essa_map,
    exact_attention,
    exact_map,
    mean_attention,
    mean_map,
    pearson_normalize,
    rho_squared,
    taylor_attention,
    taylor_map,
)

__all__ = ["EKSA", "EPS", "KERNELS", "eksa_linear", "eksa_map", "feature_map", "kernel_gap", "exact_attention",
           "exact_map", "pearson_normalize"]


def feature_map(x: torch.Tensor, order: int) -> torch.Tensor:
    """The paper's finite map f(x) = sum_{n=0..order} x~^(2n) / sqrt(n!), (..., C) -> (..., C)."""
    sq = pearson_normalize(x).square()
    out = torch.ones_like(sq)
    term = torch.ones_like(sq)
    for n in range(1, order + 1):
        term = term * sq
        out = out + term / math.sqrt(math.factorial(n))
    return out


def eksa_linear(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, order: int = 2,
                normalize: str = "row") -> torch.Tensor:
    """f_Q f_K^T V: (B, L, C) x3 -> (B, L, C), in O(L C min(L, C)) time.

    The product is associated the cheaper way, which is the same number to float rounding: f_Q (f_K^T V), the
    linear form (2 L C^2 multiply-adds, O(L C + C^2) memory), when L >= C; (f_Q f_K^T) V (2 L^2 C, O(L^2)) when
    L < C, as in CKANIO's default (L = 25 tokens of C = 128 channels: 5x fewer multiply-adds)."""
    if normalize not in ("row", "none"):
        raise ValueError(f"unknown normalize {normalize!r}")
    fq, fk = feature_map(q, order), feature_map(k, order)
    if q.shape[-2] < q.shape[-1]:
        a = fq @ fk.transpose(-2, -1)                        # (B, L, L)
        out = a @ v
        return out / a.sum(dim=-1, keepdim=True) if normalize == "row" else out
    out = fq @ (fk.transpose(-2, -1) @ v)                    # (B, L, C) @ (B, C, C)
    if normalize == "row":
        out = out / (fq @ fk.sum(dim=-2).unsqueeze(-1))      # (B, L, C) @ (B, C, 1) -> (B, L, 1)
    return out


def eksa_map(q: torch.Tensor, k: torch.Tensor, order: int = 2, normalize: str = "row") -> torch.Tensor:
    """The L x L matrix f_Q f_K^T that eksa_linear never forms (inspection only): (B, L, L)."""
    a = feature_map(q, order) @ feature_map(k, order).transpose(-2, -1)
    return a / a.sum(dim=-1, keepdim=True) if normalize == "row" else a


def eksa_quadratic(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, order: int = 2,
                   normalize: str = "row") -> torch.Tensor:
    """(f_Q f_K^T) V, the same numbers as eksa_linear computed the O(L^2) way."""
    return eksa_map(q, k, order, normalize) @ v


def kernel_gap(q: torch.Tensor, k: torch.Tensor, order: int) -> dict[str, float]:
    """How far the paper's map and the true Taylor truncation are from exp(rho^2), unnormalised.

    Returns relative RMS errors: ``paper_map`` = <f(q), f(k)> vs exp(rho^2);
    ``taylor`` = sum_{n<=order} rho^2n / n! vs exp(rho^2) (what an exact feature map of that
    order would give)."""
    rho2 = rho_squared(q, k)
    exact = torch.exp(rho2)
    paper = feature_map(q, order) @ feature_map(k, order).transpose(-2, -1)
    taylor = sum(rho2**n / math.factorial(n) for n in range(order + 1))
    rel = lambda a: float(((a - exact).square().mean() / exact.square().mean()).sqrt())  # noqa: E731
    return {"paper_map": rel(paper), "taylor": rel(taylor)}


class EKSA(nn.Module):
    """(B, L, C) -> (B, L, C): y = x + W_o A(W_q x, W_k x, W_v x), A one of ckanio/models/layers/eksa_kernels.py's
    kernels ("paper" by default: the paper's eq. (8) read literally)."""

    def __init__(self, dim: int, order: int = 2, normalize: str = "row", kernel: str = "paper",
                 taylor_dim: int = 8) -> None:
        super().__init__()
        if kernel not in KERNELS:
            raise ValueError(f"eksa_kernel must be one of {', '.join(KERNELS)}; got {kernel!r}")
        self.order, self.normalize, self.kernel = order, normalize, kernel
        self.q, self.k, self.v = nn.Linear(dim, dim), nn.Linear(dim, dim), nn.Linear(dim, dim)
        self.out = nn.Linear(dim, dim)
        if kernel == "taylor":  # tensor powers of C = 128 channels are too many: project q, k to taylor_dim
            self.reduce = nn.Linear(dim, taylor_dim, bias=False)

    def attend(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
        if self.kernel == "paper":
            return eksa_linear(q, k, v, self.order, self.normalize)
        if self.kernel == "essa":
            return essa_attention(q, k, v)
        if self.kernel == "taylor":
            return taylor_attention(self.reduce(q), self.reduce(k), v, self.order)
        if self.kernel == "exact":
            return exact_attention(q, k, v, self.normalize)
        return mean_attention(v)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.out(self.attend(self.q(x), self.k(x), self.v(x)))

    @torch.no_grad()
    def maps(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(this kernel's attention weights, exp(rho^2)), both (B, L, L) with rows summing to 1, for
        inspection. For "essa" the first is its attention term q2 k2^T row-normalised (v is added on top)."""
        q, k = self.q(x), self.k(x)
        if self.kernel == "paper":
            a = eksa_map(q, k, self.order, self.normalize)
        elif self.kernel == "essa":
            a = essa_map(q, k)
            a = a / a.sum(dim=-1, keepdim=True)
        elif self.kernel == "taylor":
            a = taylor_map(self.reduce(q), self.reduce(k), self.order)
        elif self.kernel == "exact":
            a = exact_map(q, k, self.normalize)
        else:
            a = mean_map(self.v(x))
        return a, exact_map(q, k, "row")
