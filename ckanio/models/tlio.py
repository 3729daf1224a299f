"""TLIO's network (Liu et al., RA-L 2020; ``ResNet1D`` + two ``FcBlock`` heads): the RoNIN
ResNet18-1D trunk with one head for the displacement and one for its log standard deviation.
5,424,646 parameters at TLIO's own setting (window 200 at 200 Hz, 3-D output; each head 789,251).

    x (B, 6, W) -> ResNet18-1D trunk (B, 512, L) -> mean head (B, out) and log-sigma head (B, out)

Under the uniform protocol the target is the window's mean velocity: TLIO's 1-s displacement
divided by the 1-s window, so the mean head regresses it directly and ``forward`` returns it.
``forward_with_sigma`` gives both heads for TLIO's Gaussian negative log-likelihood
(``TrainConfig.loss = "nll"``); log sigma is clamped to [-5, 5] (our choice, for stability).
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.layers.standardize import InputStandardization
from ckanio.models.registry import register_model
from ckanio.models.ronin_resnet import (
    FCHead,
    input_block,
    residual_groups,
    trunk_length,
    tuple_args,
)

LOG_SIGMA_RANGE = (-5.0, 5.0)


class TLIONet(nn.Module):
    """(B, in_channels, window) -> (B, out_dim) mean; ``forward_with_sigma`` adds log sigma."""

    def __init__(self, in_channels: int = 6, out_dim: int = 3, window: int = 200, group_sizes=(2, 2, 2, 2),
                 base_plane: int = 64, dropout: float = 0.5) -> None:
        super().__init__()
        self.input_norm = InputStandardization(in_channels)
        self.input_block = input_block(in_channels, base_plane, maxpool=True)
        self.residual_groups, c_out = residual_groups(base_plane, group_sizes)
        length = trunk_length(window, len(group_sizes), True)
        self.mean_head = FCHead(c_out, length, out_dim, dropout=dropout)
        self.log_sigma_head = FCHead(c_out, length, out_dim, dropout=dropout)

    def forward_with_sigma(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z = self.residual_groups(self.input_block(self.input_norm(x)))
        return self.mean_head(z), self.log_sigma_head(z).clamp(*LOG_SIGMA_RANGE)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mean_head(self.residual_groups(self.input_block(self.input_norm(x))))  # the sigma head only under NLL


@register_model("tlio", display="TLIO", group="comparison", outputs=("velocity", "sigma"),
                losses=("mse", "nll"), cost_rank=80, original_protocol={"loss": "nll"}, table_order=60)
def tlio(**kwargs) -> TLIONet:
    """TLIO ResNet with displacement and log-sigma heads."""
    return TLIONet(**tuple_args(kwargs, "group_sizes"))
