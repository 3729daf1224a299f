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
