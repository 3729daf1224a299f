"""Input standardisation shared by every network: x -> (x - mean) / std per channel, the training
split's statistics, stored as buffers (so in the state dict, the checkpoint and the exported ONNX graph).

    InputStandardization(channels)(x)   x: (B, C, L) raw world-frame gyro (rad/s) and acc (m/s^2)

Identity until ``set`` is called (mean 0, std 1): the "as published" input treatment of the baselines,
which read raw values. ``TrainConfig.input_norm`` chooses; the run plan (ckanio/engine/plan.py) sets the
statistics from the training windows. A checkpoint written before this layer existed loads as the
identity (its model read raw input).
"""

from __future__ import annotations

import torch
import torch.nn as nn


class InputStandardization(nn.Module):
    def __init__(self, channels: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(channels))
        self.register_buffer("std", torch.ones(channels))

    def set(self, mean, std) -> None:
        """Per-channel statistics, (channels,) each; std must be positive."""
        std = torch.as_tensor(std, dtype=torch.float32)
        if (std <= 0).any():
            raise ValueError("input standardisation: every channel's std must be positive")
        self.mean.copy_(torch.as_tensor(mean, dtype=torch.float32))
        self.std.copy_(std)

    @property
    def active(self) -> bool:
        return bool((self.mean != 0).any() or (self.std != 1).any())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean[:, None]) / self.std[:, None]

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        for name, value in (("mean", self.mean), ("std", self.std)):
            state_dict.setdefault(prefix + name, torch.zeros_like(value) if name == "mean" else torch.ones_like(value))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
