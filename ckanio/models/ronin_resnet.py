"""RoNIN's ResNet18-1D baseline (Herath et al., ICRA 2020; ``source/model_resnet1d.py``), rebuilt
layer for layer so its parameter count matches the original's 4,634,882 (tests/test_models.py).

    x (B, 6, 200) -> conv7/s2 (64) + BN + ReLU + maxpool3/s2         (B, 64, 50)
    -> BasicBlock1D groups [2, 2, 2, 2] at 64/128/256/512, strides 1/2/2/2   (B, 512, 7)
    -> 1x1 conv to 128 + BN -> flatten (128 * 7) -> FC 512 -> FC 512 -> out, ReLU + dropout 0.5

No input normalisation, as in the original (it trains on raw global-frame IMU). The trunk
(``input_block`` + ``residual_groups``, 3,846,144 parameters) and the head (``FCHead``) are shared
with TLIO's network (ckanio/models/tlio.py) and RNIN's (ckanio/models/rnin.py), as in the originals.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import register_model


class BasicBlock1D(nn.Module):
    def __init__(self, in_ch: int, out_ch: int, stride: int, kernel_size: int = 3) -> None:
        super().__init__()
        pad = kernel_size // 2
        self.conv1 = nn.Conv1d(in_ch, out_ch, kernel_size, stride, pad, bias=False)
        self.bn1 = nn.BatchNorm1d(out_ch)
        self.conv2 = nn.Conv1d(out_ch, out_ch, kernel_size, 1, pad, bias=False)
        self.bn2 = nn.BatchNorm1d(out_ch)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = None
        if stride != 1 or in_ch != out_ch:
            self.downsample = nn.Sequential(nn.Conv1d(in_ch, out_ch, 1, stride, bias=False), nn.BatchNorm1d(out_ch))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.bn2(self.conv2(self.relu(self.bn1(self.conv1(x)))))
        return self.relu(out + (x if self.downsample is None else self.downsample(x)))


def input_block(in_channels: int, base_plane: int, maxpool: bool) -> nn.Sequential:
    """conv7/s2 + BN + ReLU (+ maxpool3/s2): the stem of all three ResNet-family baselines."""
    layers = [nn.Conv1d(in_channels, base_plane, 7, 2, 3, bias=False), nn.BatchNorm1d(base_plane), nn.ReLU(inplace=True)]
    if maxpool:
        layers.append(nn.MaxPool1d(3, 2, 1))
    return nn.Sequential(*layers)


def residual_groups(base_plane: int, group_sizes, kernel_size: int = 3) -> tuple[nn.Sequential, int]:
    """BasicBlock1D groups at base * 2**g channels, stride 2 at the start of every group but the
    first. Returns the groups and their output channels."""
    layers, c_in = [], base_plane
    for g, n in enumerate(group_sizes):
        c_out = base_plane * 2 ** g
        for b in range(n):
            layers.append(BasicBlock1D(c_in, c_out, 2 if (g > 0 and b == 0) else 1, kernel_size))
            c_in = c_out
    return nn.Sequential(*layers), c_in


def trunk_length(window: int, n_groups: int, maxpool: bool) -> int:
    """Output length of the trunk for ``window`` input samples (each stride-2 layer: ceil(L/2))."""
    length = window
    for _ in range(1 + int(maxpool) + n_groups - 1):
        length = (length - 1) // 2 + 1
    return length


class FCHead(nn.Module):
    """1x1 conv to ``trans_planes`` + BN, flatten, FC -> FC -> out with ReLU + dropout
    (RoNIN's ``FCOutputModule``, TLIO's ``FcBlock``). (B, c_in, length) -> (B, out_dim)."""

    def __init__(self, c_in: int, length: int, out_dim: int, trans_planes: int = 128, fc_dim: int = 512,
                 dropout: float = 0.5) -> None:
        super().__init__()
        self.transition = nn.Sequential(nn.Conv1d(c_in, trans_planes, 1, bias=False), nn.BatchNorm1d(trans_planes))
        self.fc = nn.Sequential(
            nn.Flatten(), nn.Linear(trans_planes * length, fc_dim), nn.ReLU(inplace=True), nn.Dropout(dropout),
            nn.Linear(fc_dim, fc_dim), nn.ReLU(inplace=True), nn.Dropout(dropout), nn.Linear(fc_dim, out_dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.transition(x))


class RoninResNet1D(nn.Module):
    """(B, in_channels, window) -> (B, out_dim)."""

    def __init__(self, in_channels: int = 6, out_dim: int = 2, window: int = 200, group_sizes=(2, 2, 2, 2),
                 base_plane: int = 64, kernel_size: int = 3, fc_dim: int = 512, trans_planes: int = 128,
                 dropout: float = 0.5) -> None:
        super().__init__()
        self.input_norm = InputStandardization(in_channels)
        self.input_block = input_block(in_channels, base_plane, maxpool=True)
        self.residual_groups, c_out = residual_groups(base_plane, group_sizes, kernel_size)
        head = FCHead(c_out, trunk_length(window, len(group_sizes), True), out_dim, trans_planes, fc_dim, dropout)
        self.transition, self.fc = head.transition, head.fc  # the original's module names

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.transition(self.residual_groups(self.input_block(self.input_norm(x)))))


def tuple_args(kwargs: dict, *keys: str) -> dict:
    """JSON gives lists back; the factories want tuples."""
    return {k: (tuple(v) if k in keys else v) for k, v in kwargs.items()}


@register_model("ronin-resnet", display="RoNIN ResNet", group="comparison", cost_rank=70, table_order=10)
def ronin_resnet(**kwargs) -> RoninResNet1D:
    """RoNIN ResNet18-1D (window 200, 2-D velocity by default)."""
    return RoninResNet1D(**tuple_args(kwargs, "group_sizes"))
