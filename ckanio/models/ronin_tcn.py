"""RoNIN's TCN baseline (Herath et al., ICRA 2020; ``TCNSeqNetwork`` over locuslab's
``TemporalConvNet``): six temporal blocks at [32, 64, 128, 256, 72, 36] channels, kernel 3,
dilation 2**i, causal (left) padding, weight-normalised convolutions, PReLU activations,
dropout 0.2, then a 1x1 convolution to the output. 540,488 parameters, as the original: the 18
that a ReLU version lacks are the three single-slope PReLUs of each block.

    x (B, 6, W) -> 6 x TemporalBlock (B, 36, W) -> dropout -> 1x1 conv (B, out, W) -> last frame (B, out)

The receptive field is 1 + 2 (k - 1)(2**6 - 1) = 253 frames, so under the uniform protocol the
last frame sees the whole 200-frame window; its output is the window's velocity (as the LSTM's
last step is). RoNIN's own sequence-to-sequence training is ``TrainConfig.protocol = "sequence"``
(``forward_frames``, per-frame velocity, loss on cumulative positions; a window's velocity is then
the mean of its frames, ``readout="mean"``).
"""

from __future__ import annotations

import torch
import torch.nn as nn
from torch.nn.utils.parametrizations import weight_norm

from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import register_model
from ckanio.models.ronin_resnet import tuple_args


class TemporalBlock(nn.Module):
    def __init__(self, c_in: int, c_out: int, kernel_size: int, dilation: int, dropout: float) -> None:
        super().__init__()
        self.pad = (kernel_size - 1) * dilation
        self.conv1 = weight_norm(nn.Conv1d(c_in, c_out, kernel_size, dilation=dilation))
        self.conv2 = weight_norm(nn.Conv1d(c_out, c_out, kernel_size, dilation=dilation))
        self.act1, self.act2, self.act_out = nn.PReLU(), nn.PReLU(), nn.PReLU()
        self.drop = nn.Dropout(dropout)
        self.downsample = nn.Conv1d(c_in, c_out, 1) if c_in != c_out else None

    def causal(self, conv: nn.Module, x: torch.Tensor) -> torch.Tensor:
        return conv(nn.functional.pad(x, (self.pad, 0)))  # output frame t sees input frames <= t

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out = self.drop(self.act1(self.causal(self.conv1, x)))
        out = self.drop(self.act2(self.causal(self.conv2, out)))
        return self.act_out(out + (x if self.downsample is None else self.downsample(x)))


class RoninTCN(nn.Module):
    """(B, in_channels, window) -> (B, out_dim)."""

    def __init__(self, in_channels: int = 6, out_dim: int = 2, window: int = 200,
                 channels=(32, 64, 128, 256, 72, 36), kernel_size: int = 3, dropout: float = 0.2,
                 readout: str = "last") -> None:
        super().__init__()
        if readout not in ("last", "mean"):
            raise ValueError(f"readout must be 'last' or 'mean', not {readout!r}")
        self.readout = readout
        self.input_norm = InputStandardization(in_channels)
        blocks, c_in = [], in_channels
        for i, c in enumerate(channels):
            blocks.append(TemporalBlock(c_in, c, kernel_size, 2 ** i, dropout))
            c_in = c
        self.tcn = nn.Sequential(*blocks)
        self.drop = nn.Dropout(dropout)
        self.output_layer = nn.Conv1d(c_in, out_dim, 1)
        self.receptive_field = 1 + 2 * (kernel_size - 1) * (2 ** len(channels) - 1)

    def forward_frames(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 6, W) -> (B, W, out_dim): a velocity per frame (causal)."""
        return self.output_layer(self.drop(self.tcn(self.input_norm(x)))).transpose(1, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        v = self.forward_frames(x)
        return v.mean(1) if self.readout == "mean" else v[:, -1]


@register_model("ronin-tcn", display="RoNIN TCN", group="comparison", outputs=("velocity", "frames"),
                protocols=("window", "sequence"), cost_rank=40, original_protocol={"protocol": "sequence"},
                table_order=30)
def ronin_tcn(**kwargs) -> RoninTCN:
    """RoNIN TCN (6 blocks, kernel 3, PReLU), window-to-velocity under the uniform protocol."""
    return RoninTCN(**tuple_args(kwargs, "channels"))
