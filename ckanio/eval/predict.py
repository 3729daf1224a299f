"""Run a model over a window set: (M, D) velocities in window order."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn

from ckanio.data.windows import WindowSet


@torch.no_grad()
def predict(model: nn.Module, windows: WindowSet, batch_size: int = 1024, device: torch.device | None = None,
            backend=None) -> np.ndarray:
    """(M, D) velocity for every window, in window order; ``backend`` (ckanio.deploy.backends.Backend)
    runs the model another way (compiled, ONNX Runtime)."""
    device = device or next(model.parameters()).device
    model.eval()
    batch_size = max(1, batch_size // windows.cfg.history)  # an RNIN input holds `history` windows
    run = backend or (lambda x: model(x.to(device)).cpu())
    out = [run(x) for x, _ in windows.batches(batch_size)]
    return torch.cat(out).numpy() if out else np.zeros((0, windows.cfg.target_dim), np.float32)


def predict_frames(model: nn.Module, windows: WindowSet, batch_size: int = 1024) -> np.ndarray | None:
    """(M, 2, 2) canonical frame of every window (rows e1, e2 in world coordinates) for a model in the canonical
    frame (ckanio/models/canonical.py), in window order; None for any other model."""
    if not getattr(model, "canonical", False):
        return None
    device = next(model.parameters()).device
    model.eval()
    with torch.no_grad():
        out = [model.frame(x.to(device)).cpu() for x, _ in windows.batches(max(1, batch_size // windows.cfg.history))]
    return torch.cat(out).numpy() if out else np.zeros((0, 2, 2), np.float32)
