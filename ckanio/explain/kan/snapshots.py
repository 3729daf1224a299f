"""What a KAN looked like after every epoch: RUN/epochs.h5, written by the trainer (TrainConfig
``epoch_snapshots``) for models with Chebyshev-KAN layers.

Per epoch e (row e-1 of every dataset; ``epoch`` (E,) holds the epoch numbers):
    <layer>/curves      (E, C_in, G) float16  mean over outputs of phi_{o,c}(x) on the grid (G = 33, -3 .. 3)
    <layer>/importance  (E, C_out, C_in) float16  std of phi_{o,c} over the layer's inputs from the
                        fixed snapshot windows (ckanio/explain/kan/edges.py)
    eksa                (E, K, L, L) float16  the EKSA map of K = 3 fixed validation windows (if any)
    val_loss, train_loss (E,) float64
CKANIO at its defaults: about 100 KB per epoch, 10 MB for the paper's 100 epochs (measured in
tests/test_snapshots.py; the 128 x 128 importance of the last stage is most of it). A resumed run
drops rows of epochs it does again. Windows: 64 validation windows, evenly spaced (the first 3 of
them, spread over the set, for the EKSA maps).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from ckanio.explain.kan.edges import (
    basis_values,
    edge_coefficients,
    importance,
    layer_inputs,
)
from ckanio.models.layers.chebykan import chebykan_layers
from ckanio.utils.arrays import evenly_spaced

SNAPSHOTS = "epochs.h5"
GRID = np.linspace(-3.0, 3.0, 33)
N_WINDOWS, N_MAPS = 64, 3


class EpochSnapshots:
    def __init__(self, run_dir: Path, model: torch.nn.Module, val_x: torch.Tensor) -> None:
        """``val_x`` (N, 6, W): the fixed windows every epoch is measured on (the trainer passes
        N_WINDOWS evenly spaced validation windows); the EKSA maps use N_MAPS of them."""
        self.path = Path(run_dir) / SNAPSHOTS
        self.layers = chebykan_layers(model)
        self.x = val_x.cpu().float()
        self.map_x = self.x[evenly_spaced(len(self.x), N_MAPS)]

    @property
    def active(self) -> bool:
        return bool(self.layers)

    @torch.no_grad()
    def record(self, model: torch.nn.Module, epoch: int, val_loss: float, train_loss: float) -> None:
        import h5py
        device = next(model.parameters()).device
        was_training = model.training
        model.eval().cpu()  # in place; moved back below
        inputs = layer_inputs(model, self.x, per_channel=2000)
        row: dict[str, np.ndarray] = {}
        for name, layer in chebykan_layers(model):
            curves = edge_coefficients(layer) @ basis_values(layer, GRID[None])[0]   # (C_out, C_in, G)
            row[f"{name}/curves"] = curves.mean(axis=0).astype(np.float16)
            row[f"{name}/importance"] = importance(layer, inputs[name]).astype(np.float16)
        eksa = getattr(model, "eksa", None)
        if eksa is not None and hasattr(model, "backbone"):
            row["eksa"] = eksa.maps(model.backbone(self.map_x).transpose(1, 2))[0].numpy().astype(np.float16)
        row["val_loss"], row["train_loss"] = np.float64(val_loss), np.float64(train_loss)
        model.to(device).train(was_training)
        with h5py.File(self.path, "a") as f:
            if "epoch" in f:  # a resumed run does epochs again: drop their old rows
                keep = int(np.searchsorted(f["epoch"][()], epoch))
                for key in _datasets(f):
                    f[key].resize(keep, axis=0)
            else:
                f.attrs["grid"] = GRID
                f.attrs["meaning"] = __doc__.split("\n\n")[1].strip()
                f.create_dataset("epoch", shape=(0,), maxshape=(None,), dtype="i8")
            n = f["epoch"].shape[0]
            f["epoch"].resize(n + 1, axis=0)
            f["epoch"][n] = epoch
            for key, value in row.items():
                value = np.asarray(value)
                if key not in f:
                    f.create_dataset(key, shape=(0, *value.shape), maxshape=(None, *value.shape), dtype=value.dtype,
                                     chunks=(1, *value.shape) if value.ndim else (64,))
                f[key].resize(n + 1, axis=0)
                f[key][n] = value


def _datasets(f) -> list[str]:
    out = []
    f.visititems(lambda name, obj: out.append(name) if hasattr(obj, "shape") else None)
    return out


def read_snapshots(run_dir: Path) -> dict[str, np.ndarray] | None:
    """{dataset path: array} of RUN/epochs.h5, or None where the run has none."""
    path = Path(run_dir) / SNAPSHOTS
    if not path.is_file():
        return None
    import h5py
    with h5py.File(path, "r") as f:
        out = {k: f[k][()] for k in _datasets(f)}
        out["grid"] = np.asarray(f.attrs["grid"])
    return out
