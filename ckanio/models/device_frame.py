"""Any registered model inside the device's heading frame: ``--model-args frame device`` (recorded in config.json with
the model's other arguments, so `compare` names it: "ckanio (frame=device)").

    DeviceFrameModel(inner, kinds, window)(x)   x (B, 3K + 3, L) world frame -> (B, D) world-frame velocity

The input's last three channels are the device's heading h (geometry.device_heading: where the top of the phone
faces, by its orientation's twist about z; ``WindowConfig.device_heading``, which the run plan sets for this
model). The frame F (B, 2, 2) has rows e1 = the mean of h over the target window (the input's last ``window``
samples), normalised, and e2 = e1 turned by +90 deg (left); the rest of the input is expressed in F (the gyro as a
pseudo-vector, acceleration and any device axis as vectors: canonical_frame.to_frame), the inner model predicts
there, and its horizontal output goes back by F^T. The heading channels themselves are not passed on (in F they
are (1, 0, 0) by construction).

Why (issue "Real phones, round two", docs/walking-short.md round six): every model in the world frame has to find
the walking direction from the acceleration alone, and on the real OxIOD walks it is 17-33 deg off on straight
stretches (generator v5), where the phone's own heading is steady against the walking direction: walking the true
speeds along it, plus one constant angle, gives a yaw-aligned ATE of 0.6-1.4 m on the four walks with CoreMotion's
orientation (0.2-0.6 m with the Vicon rig's), below standing still's 2.0-2.2 m (benchmarks/device_heading.py). RoNIN's
heading-agnostic frame (the world frame) drops the device's yaw on purpose, since in a pocket or a bag the phone
faces anywhere; in this frame nothing is lost: the yaw of the world is arbitrary (the yaw augmentation makes it
so), the phone's heading relative to the walker is what the network gains, and in a pocket it is free to learn
that the heading says nothing. Our choice: no paper in Table 1 does this; it is measured beside the world frame.

Exactly equivariant under every rotation G about z (h turns with the world, so F(G x) = F(x) G^T): model(G x) =
G model(x) whatever the inner model and its weights (tests/test_device_frame.py). Mirrors are not a symmetry here
(e2 is always e1's left: a phone has a handedness). What the canonical frame's wrapper has, this one has
(``forward_frames``, ``forward_with_sigma``, ``forward_with_cov``, ``nll_loss``, ``forward_with_frame``, ``frame``;
``backbone``, CKANIO's features, reads the input in F),
and the frame is kept by evaluation for the viewer as the canonical one is. The inner model's standardisation gets
pooled x/y statistics of the channels it reads (``heading_channels`` tells the run plan to drop the last three).
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.canonical import KINDS, CanonicalFrameModel
from ckanio.models.layers.canonical_frame import to_frame

HEADING_CHANNELS = 3
DEGENERATE = 1e-3
"""Where the target window's mean heading is shorter than this (the phone's heading swung through 180 deg within the
window, its twist undefined), e1 falls back to the world's x axis: the one case the frame is not equivariant."""


class DeviceFrameModel(CanonicalFrameModel):
    canonical = True
    reads_device_heading = True
    heading_channels = HEADING_CHANNELS
    """The input's last channels the frame reads and the inner model does not (the run plan standardises the rest)."""

    def __init__(self, inner: nn.Module, kinds: tuple[str, ...], window: int) -> None:
        nn.Module.__init__(self)
        self.inner = inner
        self.kinds = tuple(kinds)
        self.window = int(window)

    def frame(self, x: torch.Tensor) -> torch.Tensor:
        """The device's heading frame of windows x (B, 3K + 3, L): (B, 2, 2), rows e1 (the phone's heading) and e2
        (its left) in world coordinates."""
        h = x[:, -HEADING_CHANNELS:-1, -self.window:].mean(dim=2)            # (B, 2)
        n = h.norm(dim=1, keepdim=True)
        ok = n > DEGENERATE
        e1 = torch.where(ok, h / n.clamp_min(DEGENERATE), torch.tensor([1.0, 0.0], dtype=h.dtype, device=h.device))
        e2 = torch.stack([-e1[:, 1], e1[:, 0]], dim=1)
        return torch.stack([e1, e2], dim=1)

    def _canonical(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.frame(x)
        return to_frame(x[:, :-HEADING_CHANNELS], f, self.kinds), f

    def __getattr__(self, name: str):
        if name == "backbone" and "_modules" in self.__dict__ and hasattr(self._modules["inner"], "backbone"):
            return lambda x: self._modules["inner"].backbone(self._canonical(x)[0])   # CKANIO's features, in F
        return super().__getattr__(name)

    def recorded_args(self) -> dict:
        return {**getattr(self._modules["inner"], "recorded_args", dict)(), "frame": "device"}


def wrap(inner: nn.Module, inputs: tuple[str, ...], window: int) -> DeviceFrameModel:
    """``inner`` in the device's heading frame; ``inputs`` as the registry's ModelInfo.inputs ("imu", "forward_axis"),
    the channels before the heading; ``window`` the target window's samples."""
    kinds = tuple(k for name in inputs for k in KINDS.get(name, ()))
    return DeviceFrameModel(inner, kinds, window)
