"""What a trained model computes, read from a run folder (read-only; shared by the Rerun
recording and the Viser viewer so neither writes it twice).

- ``RunView``: a run folder loaded once: config, best model, initial model, predictions, metrics.
- ``activation_curves``: the learned phi(x) = sum_i W_i T_i(tanh x) of every ChebyKAN layer,
  per input channel, summarised across outputs (mean, 10th and 90th percentile).
- ``eksa_maps``: for one window, the EKSA map f_Q f_K^T and the exact kernel exp(rho^2), both
  row-normalised as in the model.
- ``chosen_windows``: which windows to show (evenly spaced plus the worst velocity errors).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ckanio.eval.metrics import pde_curve, position_error
from ckanio.explain.attribution import model_input
from ckanio.models.ensemble import NAME as ENSEMBLE
from ckanio.models.ensemble import reading
from ckanio.models.layers.chebykan import ChebyKANConv1d, chebyshev_basis
from ckanio.storage.run_folder import (
    CHECKPOINT,
    CHECKPOINT_INIT,
    evaluation_dir,
    load_checkpoint,
    load_model,
    read_config,
    read_history,
    read_json,
    read_metrics,
    read_predictions,
    run_data,
)
from ckanio.utils.arrays import evenly_spaced
from ckanio.utils.errors import RunError

X_RANGE = (-3.0, 3.0)
"""Input range of the activation curves: past |x| = 3, tanh(x) > 0.995 and every T_n is flat."""


def run_label(config: dict) -> str:
    """A run's name in the viewer and recordings: its model's, a seed ensemble's with its size ("ensemble of 3") and
    its rotations ("ensemble of 1 at 8 rotations", "... and their mirrors")."""
    model = config["model"]
    args = model.get("args") or {}
    members = args.get("members")
    if model["name"] != ENSEMBLE or not members:
        return model["name"]
    return f"{model['name']} of {len(members)}" + reading(args.get("rotations", 1), args.get("mirrors", False))


@dataclass
class RunView:
    path: Path
    name: str
    config: dict
    model: torch.nn.Module
    init_model: torch.nn.Module | None
    predictions: dict[str, dict[str, np.ndarray]]
    metrics: dict[str, dict[str, float]]
    summary: dict = field(default_factory=dict)
    snapshots: dict | None = None
    """RUN/epochs.h5 (ckanio/explain/kan/snapshots.py) or None."""
    health: dict | None = None
    """RUN/health.h5 (ckanio/explain/health.py) or None."""
    epochs: list[dict] = field(default_factory=list)
    """RUN/history.csv rows (one per epoch: losses, LR, seconds), [] where absent."""
    evaluation: str | None = None
    """The RUN/evaluations/<name>/ the predictions and metrics come from (None: the evaluation training wrote)."""

    @property
    def steps_per_epoch(self) -> int:
        return int(self.health.get("steps_per_epoch", 0)) if self.health else 0

    @staticmethod
    def load(path: str | Path, name: str | None = None, evaluation: str | None = None) -> "RunView":
        """A run folder, its scores from the evaluation training wrote or, with ``evaluation``, from
        RUN/evaluations/<evaluation>/ (``workbench eval``)."""
        path = Path(path)
        config = read_config(path)
        source = evaluation_dir(path, evaluation)
        model = load_model(path, CHECKPOINT)
        init = load_model(path, CHECKPOINT_INIT) if (path / CHECKPOINT_INIT).is_file() else None
        from ckanio.storage.run_folder import METRICS_CSV, PREDICTIONS
        if not (source / PREDICTIONS).is_file() and not (source / METRICS_CSV).is_file():
            predictions, metrics, summary = _evaluate_in_memory(path, config, model)  # still training
        else:
            predictions = read_predictions(source)
            metrics = {r["sequence"]: r for r in read_metrics(source)}
            missing = sorted(set(predictions) - set(metrics))
            if missing:
                raise RunError(source / "metrics.csv", f"no row for sequence(s) {', '.join(missing)}")
            summary = read_json(source / "metrics.json")
        from ckanio.explain.health import read_health
        from ckanio.explain.kan.snapshots import read_snapshots
        return RunView(path, name or run_label(config), config, model, init, predictions, metrics, summary,
                       read_snapshots(path), read_health(path), read_history(path), evaluation)

    @property
    def training(self) -> bool:
        """A run still training (no predictions.h5 yet): shown with its latest best checkpoint."""
        return bool(self.summary.get("in_progress"))

    @property
    def window(self) -> int:
        return int(self.config["windows"]["window"])

    @property
    def history(self) -> int:
        """Windows per model input: 1, or RNIN's context (the window and the ones before it)."""
        return int(self.config["windows"].get("history", getattr(self.model, "context_windows", 1)))

    def window_input(self, seq: str, k: int) -> torch.Tensor:
        """Window k's model input (1, 6, history * window) float32 from predictions.h5 alone (with RNIN's history)."""
        return model_input(self.predictions[seq], k, self.window, self.history)

    def sequences(self) -> list[str]:
        return sorted(self.predictions)


def sequence_curves(pred: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-frame position error (m), PDE so far (m/m) and distance travelled (m) of one sequence."""
    dist, pde = pde_curve(pred["p_pred"], pred["p_gt"])
    return {"error_m": position_error(pred["p_pred"], pred["p_gt"]), "pde": pde, "distance_m": dist}


def check_comparable(runs: list[RunView], seq: str) -> None:
    """Runs compared on one sequence must share its evaluated frames (same window and stride)."""
    first = runs[0].predictions[seq]["t"]
    for run in runs[1:]:
        t = run.predictions[seq]["t"]
        if t.shape != first.shape or not np.allclose(t, first):
            raise RunError(run.path / "predictions.h5",
                           f"sequence '{seq}' was evaluated on other frames than in {runs[0].path} "
                           f"(compare runs made with the same --window and --stride)")


def as_xyz(p: np.ndarray, dtype=np.float64) -> np.ndarray:
    """(N, 2|3) positions -> (N, 3), z = 0 for 2-D predictions (they are drawn in the z = 0 plane)."""
    out = np.zeros((p.shape[0], 3), dtype)
    out[:, : p.shape[1]] = p
    return out


def x_grid(n: int = 121) -> np.ndarray:
    return np.linspace(*X_RANGE, n)


@torch.no_grad()
def activation_curves(layer: ChebyKANConv1d, x: np.ndarray) -> dict[str, np.ndarray]:
    """phi_{o,c}(x) of one layer summarised over outputs o: each (C_in, G); plus ``all`` (C_out, C_in, G)."""
    curves = layer.activation_curves(torch.as_tensor(x, dtype=torch.float64)).cpu().numpy()
    return {"all": curves, "mean": curves.mean(0), "p10": np.percentile(curves, 10, axis=0),
            "p90": np.percentile(curves, 90, axis=0)}


def basis_curves(degree: int, x: np.ndarray) -> np.ndarray:
    """(degree+1, G) T_0..T_n(tanh x)."""
    return chebyshev_basis(torch.as_tensor(x, dtype=torch.float64), degree).numpy()


def basis_contributions(layer: ChebyKANConv1d, channel: int, x: np.ndarray) -> np.ndarray:
    """(degree+1, G): the mean-over-outputs coefficient of T_i times T_i, for one input channel,
    so the rows sum to the ``mean`` activation curve."""
    coef = layer.coefficients().detach().double().sum(-1).mean(0)[channel].cpu().numpy()  # (n+1,)
    return coef[:, None] * basis_curves(layer.degree, x)


@torch.no_grad()
def eksa_maps(model: torch.nn.Module, x: torch.Tensor) -> tuple[np.ndarray, np.ndarray] | None:
    """(f_Q f_K^T, exp(rho^2)) for window x (1, 6, W), each (L_R, L_R); None without EKSA (or without a backbone
    that takes one window: RNIN's input holds several)."""
    eksa = getattr(model, "eksa", None)
    if eksa is None or not hasattr(model, "backbone"):
        return None
    h = model.backbone(x).transpose(1, 2)       # (1, L_R, C_R)
    approx, exact = eksa.maps(h)
    return approx[0].cpu().numpy(), exact[0].cpu().numpy()


def chosen_windows(pred: dict[str, np.ndarray], n_even: int = 3, n_worst: int = 2) -> list[int]:
    """Window indices to inspect: ``n_even`` evenly spaced and the ``n_worst`` largest velocity errors."""
    k = len(pred["v_gt"])
    err = np.linalg.norm(pred["v_pred"] - pred["v_gt"], axis=1)
    worst = [int(i) for i in np.argsort(err)[::-1][:n_worst]]
    even = [int(i) for i in evenly_spaced(k, n_even, interior=True)]
    return sorted(set(even + worst))


def decimate(n: int, max_points: int) -> np.ndarray:
    """Indices that keep at most ``max_points`` of n samples, first and last included."""
    return evenly_spaced(n, max_points)


def _evaluate_in_memory(path: Path, config: dict, model) -> tuple[dict, dict, dict]:
    """A run that is still training: its best checkpoint so far scored on the test split, in memory only
    (the run folder is not written; its own evaluation comes when training ends)."""
    from ckanio.config.experiment import ExperimentConfig
    from ckanio.data.dataset import load_dataset
    from ckanio.eval.evaluate import evaluate_model

    cfg = ExperimentConfig.from_dict(config, str(path / "config.json"))
    seqs = load_dataset(run_data(path, config), names=config["data"]["split"]["test"],
                        rate_hz=cfg.windows.rate_hz)
    results = evaluate_model(model, seqs, cfg.windows, quiet=True)
    predictions = {r["name"]: {k: np.asarray(v) for k, v in r.items() if k not in ("name", "metrics")} for r in results}
    metrics = {r["name"]: {"sequence": r["name"], **r["metrics"]} for r in results}
    epoch = load_checkpoint(path / CHECKPOINT).get("epoch", "?")  # weights_only: a foreign run folder runs no code
    return predictions, metrics, {"in_progress": True, "best_epoch": epoch}


def holds(pred: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """A heading-fused run's (hold it walked by, the right one) per window (K,) rad (ckanio/eval/heading_fusion.py
    true_hold), or None for a run without fusion."""
    if "heading_hold" not in pred:
        return None
    from ckanio.eval.heading_fusion import true_hold
    h = np.asarray(pred["heading_hold"], np.float64)
    return h, true_hold(pred["v_pred"], h, pred["v_gt"])


FRAME_ARROWS = 40
"""Heading arrows drawn along a walk: about this many, at every K/40-th window centre."""


def window_arrows(t: np.ndarray, p: np.ndarray, t_window: np.ndarray, heading: np.ndarray,
                  length_m: float = 1.0, n: int = FRAME_ARROWS) -> np.ndarray:
    """(m, 2, 3) float32 segments: from the positions p (M, 3) at the times t (M,) of every len/n-th window centre
    t_window (K,), ``length_m`` long along ``heading`` (K,) rad (NaN headings left out)."""
    ks = np.arange(0, len(t_window), max(1, len(t_window) // n))
    ks = ks[np.isfinite(np.asarray(heading)[ks])]
    origins = np.asarray(p)[np.clip(np.searchsorted(t, t_window[ks]), 0, len(t) - 1)]
    h = np.asarray(heading)[ks]
    ends = origins + length_m * np.stack([np.cos(h), np.sin(h), np.zeros(len(ks))], 1)
    return np.stack([origins, ends], 1).astype(np.float32)
