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

EPS = 1e-6


def pearson_normalize(x: torch.Tensor) -> torch.Tensor:
    """Centre and L2-normalise along the last (channel) axis: (..., C) -> (..., C)."""
    xc = x - x.mean(dim=-1, keepdim=True)
    return xc / (xc.norm(dim=-1, keepdim=True) + EPS)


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
    """f_Q (f_K^T V): (B, L, C) x3 -> (B, L, C), O(L C^2) time and O(L C + C^2) memory."""
    fq, fk = feature_map(q, order), feature_map(k, order)
    out = fq @ (fk.transpose(-2, -1) @ v)                    # (B, L, C) @ (B, C, C)
    if normalize == "row":
        out = out / (fq @ fk.sum(dim=-2).unsqueeze(-1))      # (B, L, C) @ (B, C, 1) -> (B, L, 1)
    elif normalize != "none":
        raise ValueError(f"unknown normalize {normalize!r}")
    return out


def eksa_map(q: torch.Tensor, k: torch.Tensor, order: int = 2, normalize: str = "row") -> torch.Tensor:
    """The L x L matrix f_Q f_K^T that eksa_linear never forms (inspection only): (B, L, L)."""
    a = feature_map(q, order) @ feature_map(k, order).transpose(-2, -1)
    return a / a.sum(dim=-1, keepdim=True) if normalize == "row" else a


def pearson_kernel_map(q: torch.Tensor, k: torch.Tensor, normalize: str = "row") -> torch.Tensor:
    """The exact kernel exp(rho(q_l, k_j)^2), quadratic in L: (B, L, L)."""
    a = torch.exp((pearson_normalize(q) @ pearson_normalize(k).transpose(-2, -1)).square())
    return a / a.sum(dim=-1, keepdim=True) if normalize == "row" else a


def eksa_quadratic(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, order: int = 2,
                   normalize: str = "row") -> torch.Tensor:
    """(f_Q f_K^T) V, the same numbers as eksa_linear computed the O(L^2) way."""
    return eksa_map(q, k, order, normalize) @ v


def pearson_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, normalize: str = "row") -> torch.Tensor:
    """Attention with the exact kernel exp(rho^2), O(L^2 C)."""
    return pearson_kernel_map(q, k, normalize) @ v


def kernel_gap(q: torch.Tensor, k: torch.Tensor, order: int) -> dict[str, float]:
    """How far the paper's map and the true Taylor truncation are from exp(rho^2), unnormalised.

    Returns relative RMS errors: ``paper_map`` = <f(q), f(k)> vs exp(rho^2);
    ``taylor`` = sum_{n<=order} rho^2n / n! vs exp(rho^2) (what an exact feature map of that
    order would give)."""
    rho2 = (pearson_normalize(q) @ pearson_normalize(k).transpose(-2, -1)).square()
    exact = torch.exp(rho2)
    paper = feature_map(q, order) @ feature_map(k, order).transpose(-2, -1)
    taylor = sum(rho2**n / math.factorial(n) for n in range(order + 1))
    rel = lambda a: float(((a - exact).square().mean() / exact.square().mean()).sqrt())  # noqa: E731
    return {"paper_map": rel(paper), "taylor": rel(taylor)}


class EKSA(nn.Module):
    """(B, L, C) -> (B, L, C): y = x + W_o EKSA(W_q x, W_k x, W_v x)."""

    def __init__(self, dim: int, order: int = 2, normalize: str = "row", kernel: str = "paper") -> None:
        super().__init__()
        self.order, self.normalize, self.kernel = order, normalize, kernel
        self.q, self.k, self.v = nn.Linear(dim, dim), nn.Linear(dim, dim), nn.Linear(dim, dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        q, k, v = self.q(x), self.k(x), self.v(x)
        if self.kernel == "paper":
            att = eksa_linear(q, k, v, self.order, self.normalize)
        elif self.kernel == "exact":
            att = pearson_attention(q, k, v, self.normalize)
        else:
            raise ValueError(f"unknown EKSA kernel {self.kernel!r}")
        return x + self.out(att)

    @torch.no_grad()
    def maps(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(f_Q f_K^T, exp(rho^2)), both (B, L, L) and normalised as in forward, for inspection."""
        q, k = self.q(x), self.k(x)
        return eksa_map(q, k, self.order, self.normalize), pearson_kernel_map(q, k, self.normalize)
