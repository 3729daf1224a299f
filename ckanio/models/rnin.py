"""RNIN's network (Chen et al., ISMAR 2021; ``ResNetLSTMSeqNet``): a ResNet encoder per 1-s
window, an LSTM over a sequence of consecutive windows, and two heads (displacement mean and log
sigma). 5,358,342 parameters at RNIN's own setting (1-s windows at 100 Hz = 100 samples, 3-D
output, one LSTM layer of 256).

    x (B, 6, S W) -> S windows (B S, 6, W) -> conv7/s2 (64) + BN + ReLU (no maxpool)
    -> ResBlock groups [2, 2, 2, 2] at 64..512 -> 1x1 conv to 128 + BN -> flatten   (B, S, 128 L)
    -> LSTM(128 L -> 256) -> last step (B, 256) -> FcBlock 256-256-out (mean), idem (log sigma)

Under the uniform protocol the model sees the target window and the S - 1 windows before it
(``context_windows`` = S = 10 by default, as RNIN's sequence of 10 windows), laid end to end as one
(6, S W) input that ``WindowSet`` builds (the part before a sequence's first sample repeats that
sample), and predicts the last window's mean velocity. RNIN itself trains sequence to sequence on
all S outputs; here only the last one is scored, so every method answers the same windows.
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import register_model
from ckanio.models.ronin_resnet import (
    input_block,
    residual_groups,
    trunk_length,
    tuple_args,
)
from ckanio.models.tlio import LOG_SIGMA_RANGE


def fc_block(c_in: int, out_dim: int, mid: int = 256, dropout: float = 0.2) -> nn.Sequential:
    return nn.Sequential(nn.Linear(c_in, mid), nn.ReLU(inplace=True), nn.Dropout(dropout),
                         nn.Linear(mid, mid), nn.ReLU(inplace=True), nn.Dropout(dropout), nn.Linear(mid, out_dim))


class RNIN(nn.Module):
    """(B, in_channels, context_windows * window) -> (B, out_dim)."""

    def __init__(self, in_channels: int = 6, out_dim: int = 3, window: int = 100, context_windows: int = 10,
                 group_sizes=(2, 2, 2, 2), lstm_size: int = 256, lstm_layers: int = 1, code_channels: int = 128) -> None:
        super().__init__()
        self.window, self.context_windows = window, context_windows
        self.input_norm = InputStandardization(in_channels)
        self.input_block = input_block(in_channels, 64, maxpool=False)
        self.residual_groups, c_out = residual_groups(64, group_sizes)
        self.post = nn.Sequential(nn.Conv1d(c_out, code_channels, 1, bias=False), nn.BatchNorm1d(code_channels))
        code = code_channels * trunk_length(window, len(group_sizes), maxpool=False)
        self.lstm = nn.LSTM(code, lstm_size, lstm_layers, batch_first=True)
        self.mean_head = fc_block(lstm_size, out_dim)
        self.log_sigma_head = fc_block(lstm_size, out_dim)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """(B, C, S W) -> (B, lstm_size): the LSTM state after the last window."""
        b, c, n = x.shape
        s = self.context_windows
        if n != s * self.window:
            raise ValueError(f"RNIN expects {s} windows of {self.window} samples ({s * self.window}), got {n}")
        w = self.input_norm(x).reshape(b, c, s, self.window).permute(0, 2, 1, 3).reshape(b * s, c, self.window)
        code = self.post(self.residual_groups(self.input_block(w))).reshape(b, s, -1)
        out, _ = self.lstm(code)
        return out[:, -1]

    def forward_with_sigma(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.encode(x)
        return self.mean_head(h), self.log_sigma_head(h).clamp(*LOG_SIGMA_RANGE)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mean_head(self.encode(x))


@register_model("rnin", display="RNIN", group="comparison", outputs=("velocity", "sigma"), losses=("mse", "nll"),
                cost_rank=100, original_protocol={"loss": "nll"}, table_order=40)
def rnin(**kwargs) -> RNIN:
    """RNIN ResNet + LSTM over a sequence of windows."""
    return RNIN(**tuple_args(kwargs, "group_sizes"))
