"""IMUNet (Zeinali et al., 2023): a MobileNet-style network of depthwise-separable 1-D blocks for
the RoNIN pipeline (window 200, 2-D velocity). 3,661,618 parameters, as the original.

    x (B, 6, 200) -> conv7/s2 (64) + BN + ReLU + maxpool3/s2                     (B, 64, 50)
    -> 12 DS blocks: DW k3 - BN - ELU - PW 1x1 - BN - ELU, + residual, ELU        (B, 1024, 4)
       (channels 64, 64 | 64, 64 | 128 x2 | 256 x2 | 512 x2 | 1024 x2; stride 2 at the first of
        the last four pairs; the first block of pairs 2-6 has a 1x1 conv + BN shortcut)
    -> Conv1d(1024 -> 400, k 2) + BN -> flatten                                  (B, 1200)
    -> "noise" layer: f - w * x_flat + b (w, b learned, (1200,)), ELU -> Linear(1200 -> out)

The noise layer subtracts a learned multiple of the raw flattened input window (6 x 200 = 1200
values) from the 400 x 3 features, so the architecture exists only where 6 W = 400 L_out (the
original window of 200, and 400); other windows are refused with that reason.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import register_model
from ckanio.models.ronin_resnet import input_block, trunk_length


class DSBlock(nn.Module):
    """Depthwise-separable residual block. ``shortcut``: 1x1 conv + BN on the skip path."""

    def __init__(self, c_in: int, c_out: int, stride: int = 1, shortcut: bool = False) -> None:
        super().__init__()
        if not shortcut and (c_in != c_out or stride != 1):
            raise ValueError("a block that changes shape needs the 1x1 shortcut")
        self.depthwise = nn.Conv1d(c_in, c_in, 3, stride, 1, groups=c_in, bias=False)
        self.bn1 = nn.BatchNorm1d(c_in)
        self.pointwise = nn.Conv1d(c_in, c_out, 1, bias=False)
        self.bn2 = nn.BatchNorm1d(c_out)
        self.act = nn.ELU()
        self.shortcut = nn.Sequential(nn.Conv1d(c_in, c_out, 1, stride, bias=False), nn.BatchNorm1d(c_out)) if shortcut else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.act(self.bn2(self.pointwise(self.act(self.bn1(self.depthwise(x))))))
        return self.act(out + (x if self.shortcut is None else self.shortcut(x)))


class NoiseLayer(nn.Module):
    """f - w * x_flat + b, elementwise over ``size`` features."""

    def __init__(self, size: int) -> None:
        super().__init__()
        self.w = nn.Parameter(torch.randn(1, size))
        self.b = nn.Parameter(torch.zeros(1, size))

    def forward(self, f: torch.Tensor, x_flat: torch.Tensor) -> torch.Tensor:
        return f - self.w * x_flat + self.b


# (c_in, c_out, stride, shortcut) of the 12 blocks
PLAN = [(64, 64, 1, False), (64, 64, 1, False), (64, 64, 1, True), (64, 64, 1, False),
        (64, 128, 2, True), (128, 128, 1, False), (128, 256, 2, True), (256, 256, 1, False),
        (256, 512, 2, True), (512, 512, 1, False), (512, 1024, 2, True), (1024, 1024, 1, False)]


class IMUNet(nn.Module):
    """(B, in_channels, 200) -> (B, out_dim)."""

    def __init__(self, in_channels: int = 6, out_dim: int = 2, window: int = 200, out_channels: int = 400) -> None:
        super().__init__()
        length = trunk_length(window, 5, maxpool=True) - 1  # 4 stride-2 blocks, then the k2 conv
        if in_channels * window != out_channels * length:
            raise ValueError(f"IMUNet's noise layer needs in_channels x window ({in_channels} x {window}) = "
                             f"{out_channels} x {length} features (the original window of 200 fits)")
        self.input_norm = InputStandardization(in_channels)
        self.input_block = input_block(in_channels, 64, maxpool=True)
        self.blocks = nn.Sequential(*[DSBlock(*p) for p in PLAN])
        self.output_block = nn.Sequential(nn.Conv1d(1024, out_channels, 2), nn.BatchNorm1d(out_channels))
        self.noise = NoiseLayer(out_channels * length)
        self.act = nn.ELU()
        self.fc = nn.Linear(out_channels * length, out_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.input_norm(x)
        f = self.output_block(self.blocks(self.input_block(x))).flatten(1)
        return self.fc(self.act(self.noise(f, x.flatten(1))))


@register_model("imunet", display="IMUNet", group="comparison", cost_rank=50, table_order=50)
def imunet(**kwargs) -> IMUNet:
    """IMUNet (depthwise-separable MobileNet-style, window 200)."""
    return IMUNet(**kwargs)
