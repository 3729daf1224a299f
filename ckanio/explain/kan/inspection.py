"""``workbench inspect RUN``: the KAN inspection of a run's best model, into RUN/kan_edges.h5.

    inspect_run(run, symbolic_k=0, prune=False) -> Inspection

Inputs: up to 512 validation windows (the run's own split, re-read from its dataset); where the
dataset cannot be read, the test windows stored in predictions.h5, said in ``source``.
kan_edges.h5: for every ChebyKAN layer (a group named after the module, e.g. ``stem.0``)
``importance`` (C_out, C_in) float64 [the std of phi_{o,c} over the layer's real inputs, in the
layer's output units], ``input_lo``/``input_hi`` (C_in,) [the 1st/99th percentile of each input
channel]; attributes ``source`` and ``windows``. Input-channel importance of the model: the stem's
importance summed over its outputs, (6,), checked against an ablation (each channel replaced by its
mean over the windows; the increase of the velocity RMSE against the targets, m/s) by Spearman's
rank correlation. Pruning: velocity RMSE on the same windows against the fraction of edges zeroed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ckanio.explain.kan.edges import (
    edge_curve,
    fit_symbolic,
    importance,
    layer_inputs,
    pruned,
    threshold_for,
)
from ckanio.models.layers.chebykan import chebykan_layers
from ckanio.storage.atomic import atomic_h5
from ckanio.storage.run_folder import (
    CHECKPOINT,
    load_model,
    read_config,
    read_predictions,
    run_data,
)
from ckanio.utils.arrays import evenly_spaced
from ckanio.utils.errors import CkanioError, RunError

EDGES_FILE = "kan_edges.h5"
PRUNE_FRACTIONS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
N_WINDOWS = 512


@dataclass
class Inspection:
    layers: dict[str, np.ndarray]            # name -> (C_out, C_in) importance
    ranges: dict[str, tuple[np.ndarray, np.ndarray]]
    channel_importance: np.ndarray           # (6,)
    ablation_increase: np.ndarray            # (6,) m/s
    spearman: float
    source: str
    windows: int
    symbolic: list[dict] = field(default_factory=list)
    pruning: list[dict] = field(default_factory=list)


def _windows(run: Path, config: dict, model) -> tuple[torch.Tensor, torch.Tensor, str]:
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowSet
    cfg = ExperimentConfig.from_dict(config, str(run / "config.json"))
    try:
        seqs = load_dataset(run_data(run, config), names=config["data"]["split"]["val"],
                            rate_hz=cfg.windows.rate_hz)
        ws = WindowSet(seqs, cfg.windows)
        source = f"validation split ({len(seqs)} walks)"
    except CkanioError:
        ws, source = None, "test windows of predictions.h5 (the dataset could not be read)"
    if ws is not None:
        x, y = ws.gather(evenly_spaced(len(ws), N_WINDOWS))
        return x.float(), y.float(), source
    x, y = prediction_windows(read_predictions(run), cfg.windows.window, getattr(model, "context_windows", 1), 64)
    return x[:N_WINDOWS], y[:N_WINDOWS], source


def prediction_windows(predictions: dict, window: int, history: int, per_walk: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Model inputs (N, 6, H W) and targets (N, D) of ``per_walk`` evenly spaced test windows of every walk
    in predictions.h5 (what a run keeps when its dataset is not at hand)."""
    from ckanio.explain.attribution import model_input
    xs, ys = [], []
    for p in predictions.values():
        for k in evenly_spaced(len(p["t_window"]), per_walk):
            xs.append(model_input(p, int(k), window, history))
            ys.append(torch.as_tensor(p["v_gt"][k], dtype=torch.float32)[None])
    return torch.cat(xs), torch.cat(ys)


@torch.no_grad()
def _rmse(model, x, y) -> float:
    return float(torch.sqrt(((model(x) - y) ** 2).mean()))


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation, ties given their average rank (pandas); NaN when either side is constant."""
    import pandas as pd

    ra, rb = pd.Series(np.asarray(a, float)).rank(), pd.Series(np.asarray(b, float)).rank()  # average ranks
    return float(ra.corr(rb))  # Pearson of the ranks (pandas' method="spearman" would need scipy)


def inspect_run(run: Path, symbolic_k: int = 0, prune: bool = False) -> Inspection:
    run = Path(run)
    config = read_config(run)
    model = load_model(run, CHECKPOINT).eval()
    layers = chebykan_layers(model)
    if not layers:
        raise RunError(run, f"model {config['model']['name']} has no Chebyshev-KAN layers: no learnable activations "
                            "to inspect")
    x, y, source = _windows(run, config, model)
    inputs = layer_inputs(model, x)
    scores = {n: importance(layer, inputs[n]) for n, layer in layers}
    ranges = {n: (np.percentile(inputs[n], 1, axis=1), np.percentile(inputs[n], 99, axis=1)) for n, _ in layers}
    stem_name = layers[0][0]
    channel = scores[stem_name].sum(axis=0)
    base = _rmse(model, x, y)
    increase = []
    for c in range(x.shape[1]):
        xa = x.clone()
        xa[:, c] = x[:, c].mean()
        increase.append(_rmse(model, xa, y) - base)
    out = Inspection(scores, ranges, channel, np.array(increase), spearman(channel, np.array(increase)), source,
                     int(len(x)))
    if symbolic_k:
        for name, layer in layers:
            order = np.argsort(-scores[name], axis=None)[:symbolic_k]
            for flat in order:
                o, c = np.unravel_index(flat, scores[name].shape)
                xs = np.linspace(ranges[name][0][c], ranges[name][1][c], 200)
                fit = fit_symbolic(xs, edge_curve(layer, int(o), int(c), xs))
                out.symbolic.append({"layer": name, "out": int(o), "in": int(c), "importance": float(scores[name][o, c]),
                                     "function": fit.function, "formula": fit.formula(), "r2": fit.r2,
                                     "a": fit.a, "b": fit.b, "c": fit.c, "d": fit.d})
    if prune:
        for f in PRUNE_FRACTIONS:
            with pruned(model, scores, threshold_for(scores, f)) as cut:
                out.pruning.append({"fraction_asked": f, "fraction_pruned": cut, "velocity_rmse_m_s": _rmse(model, x, y)})
    return out


def write_edges(run: Path, ins: Inspection) -> Path:
    path = Path(run) / EDGES_FILE
    with atomic_h5(path) as f:
        f.attrs["source"], f.attrs["windows"] = ins.source, ins.windows
        f.attrs["meaning"] = ("importance[o, c]: std of the edge activation phi_{o,c} (summed over kernel taps) over "
                              "the layer's real inputs; ckanio/explain/kan/edges.py")
        for name, s in ins.layers.items():
            g = f.create_group(name)
            g.create_dataset("importance", data=s)
            g.create_dataset("input_lo", data=ins.ranges[name][0])
            g.create_dataset("input_hi", data=ins.ranges[name][1])
        f.create_dataset("channel_importance", data=ins.channel_importance)
        f.create_dataset("ablation_increase_m_s", data=ins.ablation_increase)
    return path


TOP_EDGES = 20


class KanEdges:
    """One model's edge importance and the layer inputs it rests on, for the viewer and the recording:
    from the run's kan_edges.h5 (validation windows, `workbench inspect`) where present, the inputs (and,
    without the file, the importance too) from up to 256 test windows of predictions.h5."""

    def __init__(self, layers: dict, inputs: dict[str, np.ndarray], scores: dict[str, np.ndarray], source: str):
        self.layers, self.inputs, self.scores, self.source = layers, inputs, scores, source

    @staticmethod
    def of_run(run: Path, model, predictions: dict, window: int) -> "KanEdges":
        x, _ = prediction_windows(predictions, window, getattr(model, "context_windows", 1),
                                  max(1, 256 // len(predictions)))
        inputs = layer_inputs(model, x)
        layers = dict(chebykan_layers(model))
        scores = {n: importance(layer, inputs[n]) for n, layer in layers.items()}
        source = f"{len(x)} test windows"
        path = Path(run) / EDGES_FILE
        if path.is_file():
            import h5py
            with h5py.File(path) as f:
                if all(n in f for n in layers):
                    scores = {n: f[n]["importance"][()] for n in layers}
                    source = f"{EDGES_FILE}: {f.attrs.get('source', '')}"
        return KanEdges(layers, inputs, scores, source)

    def top(self, name: str, k: int = TOP_EDGES) -> list[tuple[int, int, float]]:
        s = self.scores[name]
        order = np.argsort(-s, axis=None)[:k]
        return [(int(o), int(c), float(s[o, c])) for o, c in zip(*np.unravel_index(order, s.shape))]
