"""One colour per model, the same in the recording, the viewer and the plots."""

from __future__ import annotations

GT_COLOR = (128, 128, 128)
"""Ground truth: mid grey, readable on Rerun's dark and light themes and on Viser's white page."""

PALETTE = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (188, 189, 34), (23, 190, 207)]


def model_color(k: int) -> tuple[int, int, int]:
    """RGB 0-255 of the k-th model."""
    return PALETTE[k % len(PALETTE)]


def hex_color(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)
