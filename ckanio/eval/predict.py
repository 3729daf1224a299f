"""Run a model over a window set: (M, D) velocities in window order."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn as nn

from ckanio.data.windows import WindowSet
from ckanio.deploy.backends import TORCH_CHUNK


@torch.no_grad()
def predict(model: nn.Module, windows: WindowSet, batch_size: int = 1024, device: torch.device | None = None,
            backend=None) -> np.ndarray:
    """(M, D) velocity for every window, in window order; ``backend`` (ckanio.deploy.backends.Backend)
    runs the model another way (compiled, ONNX Runtime)."""
    return predict_with_frames(model, windows, batch_size, device, backend)[0]


@torch.no_grad()
def predict_with_frames(model: nn.Module, windows: WindowSet, batch_size: int = 1024,
                        device: torch.device | None = None, backend=None) -> tuple[np.ndarray, np.ndarray | None]:
    """``predict``, and for a model in the canonical frame (ckanio/models/canonical.py) the (M, 2, 2) frame of every
    window (rows e1, e2 in world coordinates; None for any other model). In eager torch both come from one pass;
    another backend's velocities get the frames from the torch model beside them. Without a backend the model runs in
    batches of at most ``TORCH_CHUNK`` windows (ckanio/deploy/backends.py says why)."""
    device = device or next(model.parameters()).device
    model.eval()
    canonical = getattr(model, "canonical", False)
    if backend is None:
        batch_size = min(batch_size, TORCH_CHUNK)
    batch_size = max(1, batch_size // windows.cfg.history)  # an RNIN input holds `history` windows
    if backend is not None and not canonical:  # CKANIO's first stages once per walk, where they line up
        shared = backend.predict_windows(windows)
        if shared is not None:
            return shared.numpy(), None
    v, frames = [], []
    for x, _ in windows.batches(batch_size):
        if canonical and backend is None:
            vb, fb = model.forward_with_frame(x.to(device))
            v.append(vb.cpu())
            frames.append(fb.cpu())
            continue
        v.append(backend(x) if backend is not None else model(x.to(device)).cpu())
        if canonical:
            frames.append(model.frame(x.to(device)).cpu())
    vel = torch.cat(v).numpy() if v else np.zeros((0, windows.cfg.target_dim), np.float32)
    if not canonical:
        return vel, None
    return vel, (torch.cat(frames).numpy() if frames else np.zeros((0, 2, 2), np.float32))
