"""RoNIN's LSTM baseline (Herath et al., ICRA 2020; ``LSTMSeqNetwork``): 3 stacked LSTM layers of
100 units over the window, then Linear 100 -> 10 -> out. 205,832 parameters, as the original.

Under the paper's uniform protocol every method sees the same 1-s windows and regresses the
window's mean velocity, so the head reads the last time step (``readout="last"``). RoNIN trains it
sequence to sequence instead (window 400, stride 100, a velocity per frame, loss on cumulative
positions): ``TrainConfig.protocol = "sequence"`` trains ``forward_frames`` that way and the run
then reads a window's velocity as the mean of its per-frame outputs (``readout="mean"``).

    x (B, 6, W) -> transpose (B, W, 6) -> LSTM (B, W, 100) -> Linear 100-10-out per frame (B, W, out)
    forward: last frame (B, out) or mean over frames (B, out)
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import register_model


class RoninLSTM(nn.Module):
    def __init__(self, in_channels: int = 6, out_dim: int = 2, window: int = 200, hidden: int = 100,
                 layers: int = 3, dropout: float = 0.0, readout: str = "last") -> None:
        super().__init__()
        if readout not in ("last", "mean"):
            raise ValueError(f"readout must be 'last' or 'mean', not {readout!r}")
        self.readout = readout
        self.input_norm = InputStandardization(in_channels)
        self.lstm = nn.LSTM(in_channels, hidden, layers, batch_first=True, dropout=dropout)
        self.linear1 = nn.Linear(hidden, 10)
        self.linear2 = nn.Linear(10, out_dim)

    def forward_frames(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 6, W) -> (B, W, out_dim): a velocity per frame."""
        h, _ = self.lstm(self.input_norm(x).transpose(1, 2))          # (B, W, hidden)
        return self.linear2(self.linear1(h))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        v = self.forward_frames(x)                   # (B, W, out_dim)
        return v.mean(1) if self.readout == "mean" else v[:, -1]


@register_model("ronin-lstm", display="RoNIN LSTM", group="comparison", outputs=("velocity", "frames"),
                protocols=("window", "sequence"), cost_rank=90, original_protocol={"protocol": "sequence"},
                table_order=20)
def ronin_lstm(**kwargs) -> RoninLSTM:
    """RoNIN LSTM (3 x 100), window-to-velocity under the uniform protocol."""
    return RoninLSTM(**kwargs)
