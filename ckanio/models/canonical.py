"""Any registered model inside EqNIO's canonical yaw frame: ``--model-args frame canonical`` (recorded in config.json
with the model's other arguments, so `compare` names it: "ckanio (frame=canonical)").

    CanonicalFrameModel(inner, kinds)(x)   x (B, 3K, L) world frame -> (B, D) world-frame velocity

The frame network (ckanio/models/layers/canonical_frame.py) reads the window's gyro and acceleration (its first six
channels) and gives F (B, 2, 2); the whole input is expressed in F (gyro as a pseudo-vector, acceleration and any
device axis as vectors), the inner model predicts there, and its horizontal output goes back by F^T. So for every
rotation or mirror G about z: model(G x) = G model(x), exactly (to float rounding), whatever the inner model is
and whatever its weights (tests/test_canonical_frame.py: every registered model, every exact backend).

What the inner model has, the wrapper has:
- ``forward_frames`` (RoNIN LSTM/TCN): a velocity per frame, all rotated back by the window's F;
- ``forward_with_sigma`` (TLIO, RNIN): the mean rotated back, log sigma in the canonical frame (per canonical axis);
  ``forward_with_cov`` gives the world-frame covariance F^T diag(sigma^2) F (R Sigma R^T), and ``nll_loss`` the
  Gaussian NLL of the world-frame target under it (the trainer uses it), which is the canonical-frame NLL of F y;
- every other attribute (``context_windows``, ``window``, ``set_input_stats``, ``calibrate``, ``cfg``, ...) is the
  inner model's. Module names gain the prefix ``inner.`` (health records, KAN inspection) and ``frame_net.``.

The inner model's input standardisation sees canonical-frame input: the run plan gives a wrapped model pooled x/y
statistics (ckanio/engine/plan.py; mean 0 and one std for x and y, the only form the frame does not change).
``forward_with_frame(x)`` gives the velocity and F from one pass (evaluation keeps F for the viewer and analysis),
``frame(x)`` F alone; forward has no side effect (compiled and exported graphs trace it as is).
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

from ckanio.models.layers.canonical_frame import FrameNet, from_frame, to_frame

FRAMES = ("world", "canonical")
"""``frame`` model argument: "world" (the model as published) or "canonical" (inside EqNIO's learned frame)."""
KINDS = {"imu": ("pseudo", "vector"), "forward_axis": ("vector",)}
"""How each input the registry names transforms about z: the gyro is a pseudo-vector, the rest vectors."""
FRAME_HIDDEN = 64
"""Vector and scalar channels of the frame network (``--model-args frame_hidden N``); 64 is EqNIO's
``resnet18_eq_frame_o2``. At 64, with its kernel of 32 over a 200-sample window, the frame network's forward is 0.33
GFLOP per window (torch's FLOP counter): 8x CKANIO's 0.042, 4x RoNIN ResNet's 0.076. The cost falls with its square."""
FRAME_POOL = 1
"""The frame network sees the window averaged over this many samples (``--model-args frame_pool N``; EqNIO: 1, every
sample). Averaging in time is linear and the same for x and y, so it commutes with every G in O(2): the frame stays
exactly equivariant. 4 makes the frame network about 4x cheaper on a CPU, where its full-rate elementwise work
costs more than the network it wraps (2026-12-17, one thread, batch 128: CKANIO 1.8 s per training step, in the frame
at hidden 16 4.0 s)."""
_OPTIONAL = ("forward_frames", "forward_with_sigma", "forward_with_cov", "nll_loss")


class CanonicalFrameModel(nn.Module):
    canonical = True

    def __init__(self, inner: nn.Module, kinds: tuple[str, ...] = KINDS["imu"], hidden: int = FRAME_HIDDEN,
                 pool: int = FRAME_POOL) -> None:
        super().__init__()
        self.inner = inner
        self.kinds = tuple(kinds)
        self.hidden, self.pool = hidden, pool
        self.frame_net = FrameNet(hidden, hidden)

    def frame(self, x: torch.Tensor) -> torch.Tensor:
        """The canonical frame of windows x (B, 3K, L): (B, 2, 2), rows the frame's axes in world coordinates."""
        imu = x[:, 0:6]
        if self.pool > 1:  # (B, 6, L) -> (B, 6, L // pool): a mean in time, the same for every component
            imu = F.avg_pool1d(imu, self.pool, self.pool)
        return self.frame_net(imu[:, 0:3], imu[:, 3:6])

    def _canonical(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        f = self.frame(x)
        return to_frame(x, f, self.kinds), f

    def forward_with_frame(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, D) world-frame velocity and the (B, 2, 2) frame it was predicted in, from one pass."""
        xc, f = self._canonical(x)
        return from_frame(self.inner(xc), f), f

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_with_frame(x)[0]

    def _forward_frames(self, x: torch.Tensor) -> torch.Tensor:
        xc, f = self._canonical(x)
        return from_frame(self.inner.forward_frames(xc), f)

    def _forward_with_sigma(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        xc, f = self._canonical(x)
        mean, log_sigma = self.inner.forward_with_sigma(xc)
        return from_frame(mean, f), log_sigma

    def _forward_with_cov(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, D) world-frame mean and (B, 2, 2) world-frame covariance of its horizontal part, F^T diag(s^2) F."""
        xc, f = self._canonical(x)
        mean, log_sigma = self.inner.forward_with_sigma(xc)
        var = torch.exp(2 * log_sigma[:, :2])
        cov = torch.einsum("bji,bj,bjk->bik", f, var, f)
        return from_frame(mean, f), cov

    def _nll_loss(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """TLIO's Gaussian NLL of the world-frame target y (B, D) under the world-frame covariance: the residual is
        taken in the canonical frame, where the covariance is the inner model's diagonal."""
        xc, f = self._canonical(x)
        mean, log_sigma = self.inner.forward_with_sigma(xc)
        yc = torch.cat([torch.einsum("bij,bj->bi", f, y[:, :2]), y[:, 2:]], -1)
        return (0.5 * (yc - mean) ** 2 * torch.exp(-2 * log_sigma) + log_sigma).mean()

    def __getattr__(self, name: str):
        if name.startswith("__") or "_modules" not in self.__dict__:  # copy/pickle probing a half-built object
            raise AttributeError(name)
        if name in _OPTIONAL:
            needs = "forward_frames" if name == "forward_frames" else "forward_with_sigma"
            if hasattr(self._modules["inner"], needs):
                return getattr(self, "_" + name)
            raise AttributeError(name)
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self._modules["inner"], name)

    def recorded_args(self) -> dict:
        inner = getattr(self._modules["inner"], "recorded_args", dict)()
        out = {**inner, "frame": "canonical", "frame_hidden": self.hidden}
        return {**out, "frame_pool": self.pool} if self.pool != FRAME_POOL else out


def wrap(inner: nn.Module, inputs: tuple[str, ...], hidden: int = FRAME_HIDDEN, pool: int = FRAME_POOL) -> CanonicalFrameModel:
    """``inner`` in the canonical frame; ``inputs`` as the registry's ModelInfo.inputs ("imu", "forward_axis")."""
    kinds = tuple(k for name in inputs for k in KINDS.get(name, ()))
    return CanonicalFrameModel(inner, kinds, hidden, pool)
