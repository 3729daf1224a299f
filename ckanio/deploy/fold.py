"""An inference copy of a trained network: the same function, less work. Exact up to float rounding
(tests/test_fold.py checks every registered network against its eval-mode original to 1e-5).

    inference_copy(model) -> a folded deep copy in eval mode (the original is untouched)

1. BatchNorm folded into the layer before it. In eval mode BN is y = g (x - mu) / sqrt(var + eps) + b per
   channel; a convolution (or a Chebyshev-KAN convolution, whose last step is a convolution of its basis)
   followed by it becomes one convolution with W' = W s and bias b' = (b0 - mu) s + b, s = g / sqrt(var + eps).
   Pairs are a BatchNorm1d registered right after a Conv1d / ChebyKANConv1d of as many output channels
   (in an nn.Sequential, or as sibling attributes: conv1/bn1, kan1/bn1, depthwise/bn1 ...), which is how
   every network here is written; the test proves each fold exact on every model.
2. The Chebyshev-KAN convolution without its T_0 channel. T_0(tanh x) = 1 everywhere, so its share of the
   convolution is a constant per output channel, except where the kernel reaches into the zero padding.
   The copy convolves T_1..T_n only and adds that share as a bias over output positions, computed once per
   input length: 1/(n+1) fewer multiply-adds in every KAN layer (20 % at degree 4), the same result. The basis
   is computed by the three-term recurrence (no arccos/cos), which equals the paper's trig form to float
   rounding, written straight into the convolution's input layout (ckanio/models/layers/chebykan_layout.py: one
   pass per term, no stack or copy; the terms' signs folded into the kernel).
3. The basis buffer is kept per layer (and per thread) and written again by the next call of the same shape, until
   ``release_buffers`` (the Backend's, after each job). A fresh
   buffer each call is above glibc's mmap threshold at inference chunk sizes (13 MB for stage 1 at 256 windows), so
   every call faulted fresh pages in: its first write took 4x the time of the sigmoid after it (torch profiler,
   2026-12-18), a fifth of CKANIO's inference.
4. Every convolution (plain and KAN) run channels-last (ckanio/deploy/channels_last.py): the same numbers, a faster
   oneDNN convolution on a CPU; under tracing, ONNX export and compile the plain NCW forms run.
"""

from __future__ import annotations

import copy
import threading

import torch
import torch.nn as nn
import torch.nn.functional as F

from ckanio.deploy.channels_last import conv_nwc, eager, kernel4, to_channels_last
from ckanio.models.layers.chebykan import ChebyKANConv1d
from ckanio.models.layers.chebykan_layout import layout_basis, layout_kernel, nwc_basis, t0_kernel


class FoldedChebyKANConv1d(nn.Module):
    """ChebyKANConv1d for inference: T_1..T_n convolved (sign-alternated, term-major: chebykan_layout.py), T_0's share
    added as a per-position bias, plus a bias (from a folded BatchNorm). (B, C_in, L) -> (B, C_out, L_out)."""

    def __init__(self, layer: ChebyKANConv1d, bias: torch.Tensor | None = None) -> None:
        super().__init__()
        c_out, c_in, k = layer.out_channels, layer.in_channels, layer.kernel_size
        w = layer.weight.detach()
        self.in_channels, self.out_channels, self.degree = c_in, c_out, layer.degree
        self.kernel_size, self.stride = k, layer.stride
        self.register_buffer("weight", layout_kernel(w, c_in, layer.degree).contiguous())            # (C_out, n*C_in, k)
        self.register_buffer("weight0", t0_kernel(w, c_in, layer.degree).transpose(0, 1).contiguous())  # (1, C_out, k)
        self.register_buffer("bias", torch.zeros(c_out) if bias is None else bias.detach().clone())
        self.register_buffer("base_weight", None if layer.base_weight is None  # (C_out, C_in, k)
                             else layer.base_weight.detach().clone())
        self.register_buffer("weight4", kernel4(self.weight), persistent=False)  # channels-last (ckanio/deploy/channels_last.py)
        self._t0: dict[int, torch.Tensor] = {}
        self._basis: dict[int, torch.Tensor] = {}   # per thread: the last call's basis buffer, reused (module doc)

    def t0_share(self, length: int, like: torch.Tensor) -> torch.Tensor:
        """(C_out, L_out) = conv of a constant-1 channel (zero-padded) with T_0's summed weights."""
        cached = self._t0.get(length)
        if cached is None or cached.dtype != like.dtype or cached.device != like.device:
            ones = torch.ones(1, 1, length, dtype=like.dtype, device=like.device)
            w0 = self.weight0.to(like).transpose(0, 1)                                   # (C_out, 1, k)
            cached = F.conv1d(ones, w0, stride=self.stride, padding=self.kernel_size // 2)[0]
            if not torch.jit.is_tracing() and not torch.compiler.is_compiling():
                if len(self._t0) >= 16:  # walks of many lengths (ckanio/deploy/shared_prefix.py): stay bounded
                    self._t0.clear()
                self._t0[length] = cached
        return cached

    def _buffer(self, x: torch.Tensor) -> torch.Tensor:
        """This thread's (B, L, n, C) basis buffer for ``x``, the last call's when the shape is the same. The basis
        is only read by the convolution, never returned, so the next call may overwrite it."""
        b, c, length = x.shape
        key = threading.get_ident()
        buf = self._basis.get(key)
        if buf is None or buf.shape != (b, length, self.degree, c) or buf.dtype != x.dtype or buf.device != x.device:
            if len(self._basis) >= 8:  # threads come and go: stay bounded
                self._basis.clear()
            buf = self._basis[key] = torch.empty(b, length, self.degree, c, dtype=x.dtype, device=x.device)
        return buf

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, length = x.shape
        pad = self.kernel_size // 2
        if eager():  # channels-last: output memory (B, L_out, C_out), which the next layer reads as it is
            y = conv_nwc(nwc_basis(x, self.degree, self._buffer(x)), self.weight4.to(x.dtype), None, self.stride, pad)
        else:
            y = F.conv1d(layout_basis(x, self.degree), self.weight, stride=self.stride, padding=pad)
        if self.base_weight is not None:  # the base branch's silu convolution (a working form, not the paper's)
            y = y + F.conv1d(F.silu(x), self.base_weight, stride=self.stride, padding=self.kernel_size // 2)
        return y + (self.t0_share(length, y) + self.bias[:, None])


def release_buffers(model: nn.Module) -> None:
    """Drop this thread's basis buffers of every KAN layer of ``model`` (an inference copy): the Backend does this
    after each job, so that a copy kept alive (the viewer's) holds no activations between jobs."""
    key = threading.get_ident()
    for m in model.modules():
        if isinstance(m, FoldedChebyKANConv1d):
            m._basis.pop(key, None)


def _scale_shift(bn: nn.BatchNorm1d) -> tuple[torch.Tensor, torch.Tensor]:
    s = bn.weight.detach() / torch.sqrt(bn.running_var + bn.eps) if bn.affine else 1 / torch.sqrt(bn.running_var + bn.eps)
    shift = (bn.bias.detach() if bn.affine else 0) - bn.running_mean * s
    return s, shift


def _fold_conv(conv: nn.Conv1d, bn: nn.BatchNorm1d) -> nn.Conv1d:
    s, shift = _scale_shift(bn)
    out = copy.deepcopy(conv)
    out.weight = nn.Parameter(conv.weight.detach() * s.view(-1, 1, 1), requires_grad=False)
    b0 = conv.bias.detach() if conv.bias is not None else torch.zeros_like(s)
    out.bias = nn.Parameter(b0 * s + shift, requires_grad=False)
    return out


def _fold_kan(layer: ChebyKANConv1d, bn: nn.BatchNorm1d | None) -> FoldedChebyKANConv1d:
    if bn is None:
        return FoldedChebyKANConv1d(layer)
    s, shift = _scale_shift(bn)
    scaled = copy.deepcopy(layer)
    scaled.weight = nn.Parameter(layer.weight.detach() * s.view(-1, 1, 1), requires_grad=False)
    if layer.base_weight is not None:
        scaled.base_weight = nn.Parameter(layer.base_weight.detach() * s.view(-1, 1, 1), requires_grad=False)
    return FoldedChebyKANConv1d(scaled, shift)


def _foldable(prev: nn.Module, bn: nn.Module) -> bool:
    if not isinstance(bn, nn.BatchNorm1d) or not bn.track_running_stats or bn.running_mean is None:
        return False
    if isinstance(prev, nn.Conv1d):
        return prev.out_channels == bn.num_features
    return isinstance(prev, ChebyKANConv1d) and prev.out_channels == bn.num_features


def _fold_children(module: nn.Module) -> int:
    """Fold every (producer, BN) pair among ``module``'s direct children; returns how many."""
    names = list(module._modules)
    folded = 0
    for a, b in zip(names, names[1:]):
        prev, bn = module._modules[a], module._modules[b]
        if prev is None or bn is None or not _foldable(prev, bn):
            continue
        module._modules[a] = _fold_conv(prev, bn) if isinstance(prev, nn.Conv1d) else _fold_kan(prev, bn)
        module._modules[b] = nn.Identity()
        folded += 1
    for name, child in list(module._modules.items()):
        if isinstance(child, ChebyKANConv1d):  # a KAN layer without a BN after it
            module._modules[name] = _fold_kan(child, None)
    return folded


@torch.no_grad()
def inference_copy(model: nn.Module) -> nn.Module:
    """A deep copy in eval mode with BatchNorm folded and the KAN layers rewritten (module doc)."""
    out = copy.deepcopy(model).eval()
    for m in list(out.modules()):
        _fold_children(m)
    out.channels_last_convolutions = to_channels_last(out)
    for p in out.parameters():
        p.requires_grad_(False)
    out.folded_batchnorms = sum(isinstance(m, nn.Identity) for m in out.modules())
    return out
