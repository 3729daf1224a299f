"""Any registered model with its velocity output split into a speed and a direction: ``--model-args head polar``
(recorded in config.json with the model's other arguments, so `compare` names it: "ckanio (head=polar)").

Why (issue "Real phones, round two"; docs/walking-short.md, round five, "Where the distance goes"): a model whose
last layer gives (vx, vy) directly must, where the heading is uncertain, give a short vector; under MSE that is the
optimum (the mean of vectors pointing apart is short), and even under the speed-and-heading loss a smooth map from
windows to vectors has to pass near zero between the headings it cannot tell apart. The same CKANIO trained on the
scalar speed alone reads the hand-held speed of its world, and walks the real phones' distance, that the vector
output loses. This wrapper gives the inner model one more output and reads it as the speed:

    o = inner(x)                      (B, D + 1)   built with out_dim D + 1
    s = softplus(o[:, 2])             (B,)         speed, m/s, >= 0
    u = o[:, :2] / max(|o[:, :2]|, EPS)            (B, 2) unit direction in the world frame
    v = [s u, o[:, 3:]]               (B, D)       horizontal velocity; a vertical component (D = 3) as is

Trained with ``--loss speed-heading`` (ckanio/engine/trainer.py), |v| = s takes the speed term and cos(v, y) =
cos(u, y) the heading term, so the speed is learned apart from the direction's uncertainty. With ``--loss mse`` the
speed still shrinks where the heading is uncertain (the MSE optimum of s is |E v|); the polar head is the output's
form, the loss is the method's other half (both are measured in docs/walking-short.md). Our form: RoNIN's
"heading-agnostic" frame and RIDI's speed regression separate speed and direction by the input's frame; no paper
does it at the output.

What the inner model has, the wrapper has: ``finish`` (CKANIO's shared prefix, ckanio/deploy/shared_prefix.py,
reads through it) gives the polar velocity; every other attribute is the inner model's (module names gain the prefix
``inner.``). It gives no sigma (the NLL) and no per-frame velocity (RoNIN's sequence protocol): the run plan says so.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F

from ckanio.models.wrapper import InnerModelWrapper

HEADS = ("vector", "polar")
"""``head`` model argument: "vector" (the model as published: its last layer is the velocity) or "polar" (this)."""
EPS = 1e-6
_NOT_POLAR = ("forward_with_sigma", "forward_with_cov", "nll_loss", "forward_frames")


def polar_velocity(o: torch.Tensor) -> torch.Tensor:
    """(B, D + 1) raw outputs [direction x, y, speed, vertical...] -> (B, D) velocity, as the module doc says."""
    u = o[:, :2] / o[:, :2].norm(dim=1, keepdim=True).clamp_min(EPS)
    return torch.cat([F.softplus(o[:, 2:3]) * u, o[:, 3:]], 1)


class PolarHeadModel(InnerModelWrapper):
    polar = True

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return polar_velocity(self.inner(x))

    def finish(self, h: torch.Tensor, start: int) -> torch.Tensor:
        return polar_velocity(self._modules["inner"].finish(h, start))

    def delegate(self, inner: nn.Module, name: str):
        if name in _NOT_POLAR:
            raise AttributeError(f"a model with head polar has no {name}")
        return getattr(inner, name)

    def recorded_args(self) -> dict:
        return {**self.inner_recorded_args(), "head": "polar"}


def wrap(inner: nn.Module) -> PolarHeadModel:
    return PolarHeadModel(inner)
