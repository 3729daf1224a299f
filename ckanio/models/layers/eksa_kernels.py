"""The attention kernels EKSA can use, each a small function with its shapes and formula.

All take projected queries, keys, values q, k, v of shape (B, L, C) and return the attention
output (B, L, C); each ``*_map`` returns the (B, L, L) weights that output applies to v, for
inspection only (the linear forms never build it). x~ is x centred and L2-normalised over its C
channels (``pearson_normalize``), rho = q~ . k~ the Pearson correlation of a query and a key.

- ``paper``  the paper's eq. (8) read literally: f(x) = sum_{n<=N} x~^(2n) / sqrt(n!) element-wise,
             out = f_Q (f_K^T V), rows normalised (ckanio/models/layers/eksa.py). <f(q), f(k)> is about
             C + 2 for any q, k, so the rows are within 1e-5 of uniform: it averages.
- ``essa``   the cited ESSAformer code (Rexzhan/ESSAformer, ESSA.py, class ESSAttn):
             q2 = q~-like squares q^2 / (sum_C q^2 + 1e-7), L2-normalised over channels;
             k2 = the same for k, L2-normalised over TOKENS; out = v + q2 (k2^T v) / sqrt(L).
             No exponential and no row normaliser. Differences from the original, on purpose:
             one head (the original has one too), and the output projection and residual are
             EKSA's own (y = x + W_o out), so every kernel here shares one module; the original
             block applies W_o to (v + t2) and adds its shortcut after a LayerNorm and convs.
- ``taylor`` a true finite feature map of the truncated series: <phi(q), phi(k)> = sum_{n<=N}
             rho^(2n) / n! exactly, with phi(x) = [x~^(tensor 2n) / sqrt(n!)]_{n<=N} (tensor
             powers, since rho^(2n) = <q~^(x)2n, k~^(x)2n>). That has 1 + d^2 + ... + d^(2N) features,
             so q and k are first projected to d = ``taylor_dim`` channels (default 8: 4,161
             features at N = 2, against 2.7e8 at C = 128); the kernel is then exact for the
             correlation of the projected vectors. Rows normalised (every entry is >= 1).
             Two evaluations of the same function: the feature map, O(L D C), and for short
             sequences (L_q L_k <= D (L_q + L_k), e.g. CKANIO's L = 25 against D = 4,161) the dual,
             quadratic form sum_n (q~.k~)^2n / n!, O(L^2 d), 4-5x cheaper there in training.
- ``exact``  the quadratic reference exp(rho^2), rows normalised, O(L^2 C).
- ``mean``   the plain average over L of v, for every query: what ``paper`` is equivalent to.
"""

from __future__ import annotations

import math

import torch

EPS = 1e-6
KERNELS = ("paper", "essa", "taylor", "exact", "mean")


def pearson_normalize(x: torch.Tensor) -> torch.Tensor:
    """Centre and L2-normalise along the last (channel) axis: (..., C) -> (..., C)."""
    xc = x - x.mean(dim=-1, keepdim=True)
    return xc / (xc.norm(dim=-1, keepdim=True) + EPS)


def rho_squared(q: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """rho(q_l, k_j)^2, the squared Pearson correlation of every query with every key: (B, Lq, Lk)."""
    return (pearson_normalize(q) @ pearson_normalize(k).transpose(-2, -1)).square()


def _row(a: torch.Tensor) -> torch.Tensor:
    return a / a.sum(dim=-1, keepdim=True)


# ---- essa -------------------------------------------------------------------------------------
def essa_features(q: torch.Tensor, k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(q2, k2), each (B, L, C), as ESSA.py builds them."""
    q = q - q.mean(dim=-1, keepdim=True)
    k = k - k.mean(dim=-1, keepdim=True)
    q2, k2 = q.square(), k.square()
    q2 = torch.nn.functional.normalize(q2 / (q2.sum(dim=-1, keepdim=True) + 1e-7), dim=-1)
    k2 = torch.nn.functional.normalize(k2 / (k2.sum(dim=-1, keepdim=True) + 1e-7), dim=-2)  # over tokens
    return q2, k2


def essa_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """v + q2 (k2^T v) / sqrt(L): (B, L, C) x3 -> (B, L, C), O(L C^2)."""
    q2, k2 = essa_features(q, k)
    return v + q2 @ (k2.transpose(-2, -1) @ v) / math.sqrt(q.shape[-2])


def essa_map(q: torch.Tensor, k: torch.Tensor) -> torch.Tensor:
    """The weights of the attention term, q2 k2^T / sqrt(L) (B, L, L), non-negative, NOT row-normalised
    (the v term adds the identity on top)."""
    q2, k2 = essa_features(q, k)
    return q2 @ k2.transpose(-2, -1) / math.sqrt(q.shape[-2])


# ---- taylor -----------------------------------------------------------------------------------
def taylor_features(x: torch.Tensor, order: int) -> torch.Tensor:
    """phi(x) (..., 1 + d^2 + ... + d^(2 order)) with <phi(q), phi(k)> = sum_{n<=order} (q~.k~)^(2n) / n!."""
    xt = pearson_normalize(x)
    sq = (xt.unsqueeze(-1) * xt.unsqueeze(-2)).flatten(-2)      # x~ (x) x~, (..., d^2)
    parts, power = [torch.ones_like(xt[..., :1])], torch.ones_like(xt[..., :1])
    for n in range(1, order + 1):
        power = (power.unsqueeze(-1) * sq.unsqueeze(-2)).flatten(-2)   # x~^(x)2n, (..., d^(2n))
        parts.append(power / math.sqrt(math.factorial(n)))
    return torch.cat(parts, dim=-1)


def taylor_feature_count(d: int, order: int) -> int:
    return sum(d ** (2 * n) for n in range(order + 1))


def taylor_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, order: int = 2,
                     form: str = "auto") -> torch.Tensor:
    """Row-normalised phi_Q (phi_K^T V); q, k already projected to d. ``form``: "features" O(L D C) with
    D = sum_n d^(2n), "dual" O(L^2 (d + C)) (the same kernel, evaluated pairwise), "auto" the cheaper one."""
    lq, lk, d = q.shape[-2], k.shape[-2], q.shape[-1]
    if form == "dual" or (form == "auto" and lq * lk <= taylor_feature_count(d, order) * (lq + lk)):
        return taylor_map(q, k, order, "dual") @ v
    fq, fk = taylor_features(q, order), taylor_features(k, order)
    return (fq @ (fk.transpose(-2, -1) @ v)) / (fq @ fk.sum(dim=-2).unsqueeze(-1))


def taylor_map(q: torch.Tensor, k: torch.Tensor, order: int = 2, form: str = "features") -> torch.Tensor:
    if form == "dual":
        rho2 = rho_squared(q, k)
        return _row(sum(rho2 ** n / math.factorial(n) for n in range(order + 1)))
    return _row(taylor_features(q, order) @ taylor_features(k, order).transpose(-2, -1))


# ---- exact and mean ---------------------------------------------------------------------------
def exact_map(q: torch.Tensor, k: torch.Tensor, normalize: str = "row") -> torch.Tensor:
    """The exact kernel exp(rho(q_l, k_j)^2), quadratic in L: (B, L, L), rows normalised unless normalize="none"."""
    a = torch.exp(rho_squared(q, k))
    if normalize == "none":
        return a
    if normalize != "row":
        raise ValueError(f"unknown normalize {normalize!r}")
    return _row(a)


def exact_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor, normalize: str = "row") -> torch.Tensor:
    """Attention with the exact kernel exp(rho^2), O(L^2 C)."""
    return exact_map(q, k, normalize) @ v


def mean_attention(v: torch.Tensor) -> torch.Tensor:
    """The average of v over L for every query: (B, L, C) -> (B, L, C)."""
    return v.mean(dim=-2, keepdim=True).expand_as(v)


def mean_map(v: torch.Tensor) -> torch.Tensor:
    b, length, _ = v.shape
    return torch.full((b, length, length), 1.0 / length, dtype=v.dtype, device=v.device)
