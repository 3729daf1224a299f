"""CKANIO's first stages computed once per walk instead of once per window: exact, and less work (issue 33).

Windows overlap: at the default stride of 10 samples every 200-sample window shares 190 samples with the next, so a
per-window network computes each sample's early features 20 times. The stages before the first stride that stops
lining up with the window stride see the same numbers in every window that holds a sample, except near that window's
edges, where their kernels reach into the window's zero padding instead of into its neighbours:

- prefix: stages 0..n-1 of ``CKANIO.stages()`` (the stem, then ResCKAN blocks), while their output stride S (the
  product of their strides: 2 for the stem and stage 1, 4 after stage 2) divides the window stride and every window
  start (so a window's output position j is the walk's position start / S + j);
- reach R: output j depends on input samples S j - R .. S j + R (R = sum over convolutions of (k // 2) times the
  stride before them; 7 for CKANIO's stem k7 s2 and stage 1's two k3);
- a window's position j equals the walk's when S j - R >= 0 and S j + R <= W - 1, the window's samples only. The
  other positions (4 on the left and 3 on the right of 100, for the defaults) are computed from the window's first
  and last ``edge`` samples (14 here) under the window's own zero padding, which is what the per-window network does.

The walk is run through the prefix in segments of ``SEGMENT`` output positions with R-sample margins (a position far
enough inside its segment is the walk's own, the same argument), so memory stays bounded for any walk length. Each
window then gathers its L positions, gets its border positions written in and runs ``CKANIO.finish`` from stage n.
The result is the per-window network's to float rounding (tests/test_shared_prefix.py: every window against the
chunked per-window copy, strides that do and do not line up, other depths and kernels). benchmarks/shared_prefix.py
measures it against the per-window copy on the same windows.

Only CKANIO's plain inference copy shares a prefix: the canonical frame rotates every window into its own frame (no
two windows see the same numbers), RNIN's inputs hold several windows, and the other networks' early strides (RoNIN
ResNet: a stride-2 stem and a stride-2 max pool, S = 4) do not line up with the default stride of 10.

Shapes: walk features (N, C) float32 -> prefix output (N / S, C_1) channels-last; windows (B, C_1, L) channels-last
memory (B, L, C_1), which the next KAN layer reads without a copy (ckanio/deploy/channels_last.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn as nn

SEGMENT = 4096
"""Prefix output positions per segment of a walk (the walk runs through the prefix in pieces of this size)."""


def _convolutions(stage: nn.Module) -> list[tuple[int, int]] | None:
    """(kernel, stride) of a stage's main path in order; None for a stage of another shape. A ResCKAN block's
    shortcut is a 1x1 convolution (reach 0) at kan1's stride, so the main path bounds the reach."""
    if hasattr(stage, "kan1") and hasattr(stage, "kan2"):
        return [(stage.kan1.kernel_size, stage.kan1.stride), (stage.kan2.kernel_size, stage.kan2.stride)]
    convs = [m for m in stage.children() if hasattr(m, "kernel_size") and hasattr(m, "stride")]
    if not convs or any(not isinstance(m, nn.Identity) and m not in convs for m in stage.children()):
        return None
    return [(int(np.atleast_1d(m.kernel_size)[0]), int(np.atleast_1d(m.stride)[0])) for m in convs]


@dataclass(frozen=True)
class PrefixPlan:
    """Which stages a window set's windows share, and where each window's borders are (module doc)."""
    stages: int
    """Stages 0..stages-1 are shared."""
    stride: int
    """S: samples per prefix output position."""
    reach: int
    """R: samples on each side that one output position depends on."""
    length: int
    """L: prefix output positions per window."""
    left: int
    """Positions 0..left-1 of a window are its own (its left zero padding reaches them)."""
    right: int
    """Positions L-right..L-1 likewise at its right edge."""
    edge: int
    """Samples of the border slices (a multiple of S) that give those positions exactly."""


def plan_prefix(model: nn.Module, window: int, window_stride: int, history: int = 1) -> PrefixPlan | None:
    """The largest shareable prefix of ``model`` (an inference copy of CKANIO) for windows of ``window`` samples every
    ``window_stride``; None when none pays (another model, the canonical frame, RNIN's history, no stage lines up)."""
    if history != 1 or not (hasattr(model, "stages") and hasattr(model, "finish") and hasattr(model, "normalise")):
        return None
    if getattr(model, "canonical", False) or getattr(model, "per_window_input", False):
        return None  # every window in its own frame, or its own amplitude (ckanio/models/amplitude.py)
    n, stride, reach, length = 0, 1, 0, window
    for stage in model.stages():
        convs = _convolutions(stage)
        if convs is None:
            break
        s_total, r_total, l_out = stride, reach, length
        for k, s in convs:
            r_total += (k // 2) * s_total
            l_out = (l_out + 2 * (k // 2) - k) // s + 1
            s_total *= s
        if window_stride % s_total or window % s_total:
            break
        n, stride, reach, length = n + 1, s_total, r_total, l_out
    if n == 0 or length * stride != window:
        return None
    left = -(-reach // stride)                                  # j < left: S j - R < 0
    first_right = (window - 1 - reach) // stride + 1            # j >= first_right: S j + R > W - 1
    right = length - first_right
    if left + right >= length:
        return None
    edge = stride * max(left - 1, 0) + reach + 1                # the last left position's reach, inclusive
    edge = -(-max(edge, window - stride * first_right + reach) // stride) * stride
    return PrefixPlan(n, stride, reach, length, left, right, min(edge, window))


def _prefix(model: nn.Module, x: torch.Tensor, plan: PrefixPlan) -> torch.Tensor:
    """Normalised input (B, C, L_in) through the shared stages: (B, C_1, L_in / S)."""
    h = model.normalise(x)
    for stage in model.stages()[:plan.stages]:
        h = stage(h)
    return h


def walk_prefix(model: nn.Module, features: torch.Tensor, plan: PrefixPlan) -> torch.Tensor:
    """A walk's (N, C) features through the prefix, as the whole walk zero-padded at its two ends: (N / S, C_1), in
    segments of SEGMENT positions whose margins cover the reach."""
    n = features.shape[0] // plan.stride * plan.stride
    x = features[:n].T.unsqueeze(0)                                              # (1, C, N)
    margin = -(-plan.reach // plan.stride) * plan.stride                         # samples, a multiple of S
    seg = SEGMENT * plan.stride
    pieces = []
    for a in range(0, n, seg):
        b = min(a + seg, n)
        lo, hi = max(a - margin, 0), min(b + margin, n)
        h = _prefix(model, x[:, :, lo:hi], plan)[0]                              # (C_1, (hi - lo) / S)
        pieces.append(h[:, (a - lo) // plan.stride:(b - lo) // plan.stride].T)
    return torch.cat(pieces)                                                     # (N / S, C_1)


def shared_windows(model: nn.Module, walk: torch.Tensor, features: torch.Tensor, starts: np.ndarray,
                   plan: PrefixPlan, window: int) -> torch.Tensor:
    """The prefix output of the windows starting at ``starts`` (samples, multiples of S, within ``features``):
    positions from the walk's prefix ``walk`` (N / S, C_1), border positions from the window's own edges.
    Returns (B, C_1, L) with memory (B, L, C_1)."""
    s, length = plan.stride, plan.length
    pos = torch.from_numpy(starts // s)[:, None] + torch.arange(length)          # (B, L)
    h = walk[pos]                                                                # (B, L, C_1)
    rows = torch.from_numpy(starts)[:, None] + torch.arange(plan.edge)           # (B, E)
    edges = torch.cat([features[rows], features[rows + (window - plan.edge)]])   # (2B, E, C)
    e = _prefix(model, edges.transpose(1, 2), plan).transpose(1, 2)              # (2B, E / S, C_1)
    b = len(starts)
    if plan.left:
        h[:, :plan.left] = e[:b, :plan.left]
    if plan.right:
        h[:, length - plan.right:] = e[b:, e.shape[1] - plan.right:]
    return h.transpose(1, 2)


@torch.no_grad()
def predict_shared(model: nn.Module, features: np.ndarray, starts: np.ndarray, plan: PrefixPlan, window: int,
                   chunk: int) -> torch.Tensor:
    """(B, D) velocities of one walk's windows (``starts`` within ``features`` (N, C)), ``chunk`` windows at a
    time after the walk's prefix."""
    f = torch.from_numpy(np.ascontiguousarray(features, dtype=np.float32))
    walk = walk_prefix(model, f, plan)
    out = [model.finish(shared_windows(model, walk, f, starts[i:i + chunk], plan, window), plan.stages)
           for i in range(0, len(starts), chunk)]
    return torch.cat(out) if out else torch.zeros(0, 0)
