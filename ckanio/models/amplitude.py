"""Any registered model reading acceleration whose step amplitude is taken out: ``--model-args amplitude normalized``
(recorded in config.json with the model's other arguments, so `compare` names it: "ckanio (amplitude=normalized)").

Why (issue "Real phones, round two"; docs/real-walks.md): trained on synthetic walks, every learned model reads the
step's amplitude as the walking speed (benchmarks/amplitude_probe.py: CKANIO's distance on a real walk grows with the
acceleration's scale), and a real walker who carries the phone steadily (OxIOD's user 1) is read as a slow walker.
This wrapper hands the model each window's acceleration with its deviation from the window mean scaled to one
amplitude, so what is left to read the speed from is the gait's timing and shape (cadence, waveform, direction):

    x (B, C, L); channels 3:6 the world-frame specific force a (m/s^2), the rest (gyro 0:3, any device axis) as is
    m = mean_t a                       (B, 3, 1)   gravity and the window's mean acceleration, kept
    d = a - m                          (B, 3, L)
    r = sqrt(mean_{c,t} d^2)           (B, 1, 1)   the window's RMS deviation over the three axes, m/s^2
    a' = m + d * REF / sqrt(r^2 + FLOOR^2)

REF (1.5 m/s^2) lies between the median r of generator v4's hand-held walking windows (1.1; bag 1.2, pocket 3.1,
swinging hand 3.3; OxIOD's user 1 0.7, user 2 1.8: 1-s windows, 2026-12-18); FLOOR (0.3 m/s^2) keeps a window
standing still (r about 0.05, the sensor noise) far below a walking one (scaled by at most REF / FLOOR = 5:
r' = 0.25), so stops stay stops. Above r = 1 m/s^2 every window comes out within 5 % of REF. r is a norm over the
three axes, so the map commutes with every rotation about z (the canonical frame, yaw augmentation). Our choice: no
paper does this; the measurement is docs/real-walks.md ("Round four").

What the inner model has, the wrapper has, each taking the normalised input (``forward_frames``,
``forward_with_sigma``, ``forward_with_cov``, ``nll_loss``, ``forward_with_frame``, ``frame``, ``backbone``); every
other attribute is the inner model's (module names gain the prefix ``inner.``). The map is per window, so CKANIO's
shared prefix (ckanio/deploy/shared_prefix.py, which normalises a whole walk at once) is off (``per_window_input``).

``--model-args amplitude bounce`` (round fifteen, docs/read-at-every-heading.md) scales the window to its own bounce
instead of REF, its shape kept:

    b = sqrt(mean_t d_z^2)             (B, 1, 1)   the window's vertical RMS deviation, m/s^2
    a' = m + d * b / sqrt(r^2 + FLOOR^2)

On input whose walker's bounce is taken out (``--amplitude-horizon-s T --amplitude-axes vertical``: the walk's
vertical deviation at REF, ckanio/data/walk_amplitude.py) b is the window's bounce against the walker's, times REF,
so what the model reads of the amplitude is how this window's bounce stands to the walk's; the horizontal's size
against the vertical, which follows the speed for one OxIOD user and not the other, is left to the shape. The run
plan refuses ``bounce`` without that input (on raw input b is the hand's own scale again).
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.data.walk_amplitude import FLOOR_M_S2, REF_M_S2  # noqa: F401  (declared there, shared with the walk form)
from ckanio.models.wrapper import InnerModelWrapper

AMPLITUDES = ("raw", "normalized", "bounce")
"""``amplitude`` model argument: "raw" (the model as published), "normalized" (this wrapper, to REF) or "bounce"
(this wrapper, to the window's own bounce)."""
WRAPPED = ("normalized", "bounce")
"""The arguments that wrap the model (``raw`` leaves it as published)."""
ACC = slice(3, 6)
"""The specific force's channels in every model's input (ckanio/data/windows.py: [gyro_world, acc_world, ...])."""
_X_METHODS = ("forward_frames", "forward_with_sigma", "forward_with_cov", "nll_loss", "forward_with_frame", "frame",
              "backbone")


def normalize_amplitude(x: torch.Tensor, ref: float = REF_M_S2, floor: float = FLOOR_M_S2,
                        bounce: bool = False) -> torch.Tensor:
    """(B, C, L) windows with the acceleration's deviation from its window mean scaled as the module doc says (to
    REF, or with ``bounce`` to the window's vertical RMS deviation)."""
    a = x[:, ACC]
    m = a.mean(-1, keepdim=True)
    d = a - m
    r2 = (d * d).mean((1, 2), keepdim=True)
    target = torch.sqrt((d[:, 2:3] * d[:, 2:3]).mean(-1, keepdim=True)) if bounce else ref
    a = m + d * (target / torch.sqrt(r2 + floor * floor))
    return torch.cat([x[:, :ACC.start], a, x[:, ACC.stop:]], 1)


class AmplitudeNormalizedModel(InnerModelWrapper):
    per_window_input = True

    def __init__(self, inner: nn.Module, amplitude: str = "normalized") -> None:
        super().__init__(inner)
        self.bounce = amplitude == "bounce"

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.inner(normalize_amplitude(x, bounce=self.bounce))

    def delegate(self, inner: nn.Module, name: str):
        if name in _X_METHODS:
            fn = getattr(inner, name)  # AttributeError where the inner model has none

            def with_normalized_input(x, *args, **kwargs):
                return fn(normalize_amplitude(x, bounce=self.bounce), *args, **kwargs)
            return with_normalized_input
        return getattr(inner, name)

    def recorded_args(self) -> dict:
        return {**self.inner_recorded_args(), "amplitude": "bounce" if self.bounce else "normalized"}


def wrap(inner: nn.Module, amplitude: str = "normalized") -> AmplitudeNormalizedModel:
    return AmplitudeNormalizedModel(inner, amplitude)
