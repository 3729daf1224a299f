"""Convolutions of the inference copy in channels-last layout: the same numbers, a faster convolution on a CPU.

oneDNN, which runs PyTorch's CPU convolutions, reorders an NCW input into its own blocked layout on every call; given
a channels-last tensor (N, C, 1, W), physically (N, W, C), it convolves it as it is. benchmarks/kan_layout.py measures
CKANIO's and RoNIN ResNet's inference copies, whose every convolution runs this way, 1.4-1.5x faster (2026-12-17).

- ``ChannelsLastConv1d``: a Conv1d of the inference copy (ckanio/deploy/fold.py replaces every one, folded or not)
  as conv2d over (N, C, 1, W) channels-last; input (N, C, W) in any memory layout, output (N, C_out, W_out) whose
  memory is (N, W_out, C_out): element-wise layers after it keep that layout, so the next convolution needs no copy.
- ``nwc_basis`` (ckanio/models/layers/chebykan_layout.py's writer in this layout) feeds the KAN layers the same way.

Under tracing, ONNX export and torch.compile both fall back to the plain NCW conv1d, so the exported graph is the
same as before. Shapes and weights are those of the original layers.
"""

from __future__ import annotations

import contextlib

import torch
import torch.nn as nn
import torch.nn.functional as F

CL = torch.channels_last
_ENABLED = [True]


def eager() -> bool:
    """True outside tracing, ONNX export and torch.compile (where the plain NCW forms run), unless ``ncw()`` is on."""
    return _ENABLED[0] and not (torch.jit.is_tracing() or torch.compiler.is_compiling()
                                or torch.onnx.is_in_onnx_export())


@contextlib.contextmanager
def ncw():
    """Within it, the inference copy runs its plain NCW forms (benchmarks/kan_layout.py measures both side by side;
    tests check they agree)."""
    _ENABLED[0] = False
    try:
        yield
    finally:
        _ENABLED[0] = True


def as_nwc4(x: torch.Tensor) -> torch.Tensor:
    """(N, C, W) -> (N, C, 1, W) in channels-last memory (a view when x's memory is already (N, W, C))."""
    x4 = x.unsqueeze(2)
    return x4 if x4.is_contiguous(memory_format=CL) else x4.contiguous(memory_format=CL)


def kernel4(weight: torch.Tensor) -> torch.Tensor:
    """(C_out, C_in, k) -> (C_out, C_in, 1, k) channels-last, as the channels-last conv2d wants it."""
    return weight.unsqueeze(2).contiguous(memory_format=CL)


def conv_nwc(x4: torch.Tensor, w4: torch.Tensor, bias: torch.Tensor | None, stride: int, padding: int,
             dilation: int = 1, groups: int = 1) -> torch.Tensor:
    """conv1d of a channels-last (N, C, 1, W) input: (N, C_out, W_out), memory (N, W_out, C_out)."""
    return F.conv2d(x4, w4, bias, stride=(1, stride), padding=(0, padding), dilation=(1, dilation),
                    groups=groups).squeeze(2)


class ChannelsLastConv1d(nn.Module):
    """An inference-only nn.Conv1d (zero padding given as a number) run channels-last; see the module doc."""

    def __init__(self, conv: nn.Conv1d) -> None:
        super().__init__()
        self.stride, self.padding = conv.stride[0], conv.padding[0]
        self.dilation, self.groups = conv.dilation[0], conv.groups
        self.register_buffer("weight", conv.weight.detach().clone())
        self.register_buffer("bias", None if conv.bias is None else conv.bias.detach().clone())
        self.register_buffer("weight4", kernel4(self.weight), persistent=False)

    @staticmethod
    def convertible(conv: nn.Module) -> bool:
        return (isinstance(conv, nn.Conv1d) and conv.padding_mode == "zeros"
                and not isinstance(conv.padding, str))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not eager():
            return F.conv1d(x, self.weight, self.bias, self.stride, self.padding, self.dilation, self.groups)
        return conv_nwc(as_nwc4(x), self.weight4.to(x.dtype), self.bias, self.stride, self.padding, self.dilation,
                        self.groups)


def to_channels_last(model: nn.Module) -> int:
    """Replace every convertible nn.Conv1d of ``model`` (in place) by a ChannelsLastConv1d; returns how many."""
    n = 0
    for m in list(model.modules()):
        for name, child in list(m._modules.items()):
            if child is not None and ChannelsLastConv1d.convertible(child):
                m._modules[name] = ChannelsLastConv1d(child)
                n += 1
    return n
