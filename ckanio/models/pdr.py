"""Classical pedestrian dead reckoning (PDR): what a practitioner uses without learning, the floor every
learned model must clear on real walks.

Per window (the target window and the ``context_windows - 1`` before it, 4 s in all, for the step
frequency's resolution):

    f     step frequency: the peak of the |acc| spectrum (Hann window, zero-padded to 8x) in 0.8-3.2 Hz
          over the whole context                                                               (Hz)
    A     Weinberg's amplitude (a_max - a_min)^(1/4) of the vertical (world z) specific force over the
          target window (Weinberg, "Using the ADXL202 in pedometer and personal navigation
          applications", Analog Devices AN-602, 2002)                                       (m/s^2)^(1/4)
    L     step length K A, with one constant K fitted on the training split (``calibrate``: least
          squares of K f A against the true speed, closed form)                                    (m)
    speed f L, gated to 0 when a_max - a_min is under 1.5 m/s^2 (standing: no steps)             (m/s)
    h     heading: the device's forward axis (its y axis, the top of a portrait phone held in front;
          input channels 6-8) in the world frame, averaged over the target window and projected
          on the horizontal plane; with ``--model-args heading twist`` the device's heading instead
          (geometry.device_heading, input channels 9-11: its orientation's twist about z), which stays
          defined for a phone held upright, where the y axis points up and its horizontal part is
          what is left of the hand's tilt (OxIOD's user 2: 0.15 of the axis; benchmarks/device_heading.py)
    v     speed x h                                                                               (m/s)

It assumes the phone points where the walker goes: true for a phone held in front (OxIOD handheld,
synthetic handheld), false in a pocket, a bag or a swinging hand, where PDR's heading is wrong by
the placement's angle (learned models need no such assumption). K is the only parameter; it is fitted in
closed form before the first epoch and the trainer's epochs may refine it (``--epochs 1`` suffices).
Input (B, 9, context_windows * window): [gyro_w, acc_w, forward_axis_w] (heading twist: (B, 12, ...), the device's
heading last); output (B, out_dim) with the vertical component (out_dim 3) set to 0. ``heading`` "y" is PDR as built
here since round one; "twist" is our choice for upright phones, measured beside it (docs/walking-short.md, round six).
"""

from __future__ import annotations

import torch
import torch.nn as nn

from ckanio.models.registry import register_model

HEADINGS = ("y", "twist")
STEP_BAND_HZ = (0.8, 3.2)
STANDING_RANGE_M_S2 = 1.5
GATE_WIDTH_M_S2 = 0.5
CALIBRATION_WINDOWS = 8192


class PDR(nn.Module):
    """(B, 9, context_windows * window) -> (B, out_dim)."""

    def __init__(self, in_channels: int = 6, out_dim: int = 2, window: int = 200, context_windows: int = 4,
                 rate_hz: float = 200.0, k_init: float = 0.45, heading: str = "y") -> None:
        super().__init__()
        if in_channels != 6:
            raise ValueError(f"pdr reads world-frame gyro and acc (6 channels) plus the forward axis, got in_channels={in_channels}")
        if heading not in HEADINGS:
            raise ValueError(f"pdr's heading must be y or twist, got {heading!r}")
        self.window, self.context_windows, self.rate_hz, self.out_dim = window, context_windows, rate_hz, out_dim
        self.heading = heading
        self.reads_device_heading = heading == "twist"   # the run plan appends the heading channels
        self.k = nn.Parameter(torch.tensor(float(k_init)))

    def step_frequency(self, acc_norm: torch.Tensor) -> torch.Tensor:
        """(B, N) |acc| -> (B,) the spectral peak in STEP_BAND_HZ, Hz (not differentiable: a count)."""
        n = acc_norm.shape[1]
        x = (acc_norm - acc_norm.mean(dim=1, keepdim=True)) * torch.hann_window(n, dtype=acc_norm.dtype, device=acc_norm.device)
        nfft = 8 * n
        power = torch.fft.rfft(x, n=nfft).abs()
        freqs = torch.fft.rfftfreq(nfft, 1.0 / self.rate_hz).to(acc_norm)
        band = (freqs >= STEP_BAND_HZ[0]) & (freqs <= STEP_BAND_HZ[1])
        return freqs[band][power[:, band].argmax(dim=1)]

    def unit_speed(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """f A x gate (B,) (the speed for K = 1) and the heading (B, 2)."""
        want = 12 if self.reads_device_heading else 9
        if x.shape[1] != want:
            raise ValueError(f"pdr needs {want} input channels (gyro, acc, forward axis"
                             + (", device heading" if want == 12 else "") + f"), got {x.shape[1]}")
        acc = x[:, 3:6]
        f = self.step_frequency(acc.norm(dim=1).detach())
        last = x[:, :, -self.window:]
        az = last[:, 5]
        span = az.max(dim=1).values - az.min(dim=1).values
        gate = ((span - STANDING_RANGE_M_S2) / GATE_WIDTH_M_S2).clamp(0, 1)
        amp = span.clamp_min(1e-6) ** 0.25
        fwd = last[:, 9:11].mean(dim=2) if self.reads_device_heading else last[:, 6:8].mean(dim=2)
        heading = fwd / fwd.norm(dim=1, keepdim=True).clamp_min(1e-6)
        return f * amp * gate, heading

    def recorded_args(self) -> dict:
        return {"heading": "twist"} if self.reads_device_heading else {}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        u, heading = self.unit_speed(x)
        v = (self.k * u)[:, None] * heading
        if self.out_dim == 3:
            v = torch.cat([v, torch.zeros_like(v[:, :1])], dim=1)
        return v

    @torch.no_grad()
    def calibrate(self, train_set) -> None:
        """K = sum(u |v|) / sum(u^2) over (up to CALIBRATION_WINDOWS evenly spaced) training windows."""
        import numpy as np
        idx = np.linspace(0, len(train_set) - 1, min(len(train_set), CALIBRATION_WINDOWS)).astype(int)
        num = den = 0.0
        for chunk in np.array_split(idx, max(1, len(idx) // 1024)):
            x, y = train_set.gather(chunk)
            u, _ = self.unit_speed(x)
            speed = y[..., :2].norm(dim=-1)
            speed = speed.mean(dim=1) if speed.ndim == 2 else speed
            num += float((u * speed).sum())
            den += float((u * u).sum())
        if den > 0:
            self.k.fill_(num / den)


@register_model("pdr", display="PDR (Weinberg)", group="extra", cost_rank=1, table_order=900, inputs=("imu", "forward_axis", "rate"))
def pdr(**kwargs) -> nn.Module:
    return PDR(**kwargs)
