"""What the browser viewer shows, computed once from run folders and shared (read-only) by every
browser tab: decimated trajectories, error/PDE curves, metrics tables.

Several runs may be compared; each becomes a "model" with its own label and colour. Only the
test sequences that every run has are offered.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ckanio.storage.run_folder import CONFIG
from ckanio.utils.errors import RunError
from workbench import run_view
from workbench.figures.colors import model_color
from workbench.rerun.recording import labels_for

MAX_DRAWN_POINTS = 2_000
"""Points per drawn trajectory and per plotted curve; the full-rate arrays stay for lookups."""


@dataclass
class ModelTrack:
    """One model's prediction on one sequence."""
    label: str
    color: tuple[int, int, int]
    p: np.ndarray            # (M, 3) full-rate positions, m (z = 0 for 2-D predictions)
    error_m: np.ndarray      # (M,) position error, m
    pde: np.ndarray          # (M,) drift so far / distance so far, m/m (NaN near the start)
    v: np.ndarray            # (K, D) window velocities, m/s
    metrics: dict[str, float]
    frame_heading: np.ndarray | None = None  # (K,) rad, a model in the canonical frame: its first axis per window
    frame: str = "canonical"  # which frame: "canonical" (learned) or "device" (the phone's heading)
    hold: np.ndarray | None = None        # (K,) rad, a heading-fused run: the hold it walked by
    right_hold: np.ndarray | None = None  # (K,) rad, the hold that was right (heading_fusion.true_hold; NaN standing)


@dataclass
class SequenceData:
    name: str
    t: np.ndarray            # (M,) s, shared by ground truth and every model
    p_gt: np.ndarray         # (M, 3) m
    distance_m: np.ndarray   # (M,) travelled along the ground truth
    t_window: np.ndarray     # (K,) s, window centres
    v_gt: np.ndarray         # (K, D) m/s
    window_start: np.ndarray  # (K,) frames into features
    t_features: np.ndarray | None
    features: np.ndarray | None  # (N, 6) float32 model input
    tracks: list[ModelTrack]
    drawn: np.ndarray        # indices of the frames that are drawn

    def frame_at(self, time_s: float) -> int:
        return int(np.clip(np.searchsorted(self.t, time_s), 0, len(self.t) - 1))

    def window_at(self, time_s: float) -> int:
        return int(np.clip(np.searchsorted(self.t_window, time_s), 0, len(self.t_window) - 1))


def expand_runs(paths: list[Path]) -> list[Path]:
    """Run folders as given, or every run folder below a folder that is not one itself
    (a `reproduce` output). Raises RunError when none is found."""
    out: list[Path] = []
    for path in paths:
        path = Path(path)
        if not path.exists():
            raise RunError(path, "run folder does not exist")
        if (path / CONFIG).is_file():
            out.append(path)
            continue
        found = sorted(p.parent for p in path.rglob(CONFIG))
        if not found:
            raise RunError(path, "is not a run folder (no config.json) and holds none")
        out.extend(found)
    return out


class ViewerData:
    """Every run, loaded and preprocessed once."""

    def __init__(self, run_paths: list[Path], evaluation: str | None = None) -> None:
        self.evaluation = evaluation
        """Every run's RUN/evaluations/<evaluation>/ is shown (None: the evaluation training wrote)."""
        self.runs = [run_view.RunView.load(p, evaluation=evaluation) for p in expand_runs(run_paths)]
        if evaluation:
            from ckanio.study.comparison import check_backends
            check_backends({r.path: str(r.summary.get("backend", "torch")) for r in self.runs})
        self.labels = labels_for(self.runs)
        self.colors = [model_color(k) for k in range(len(self.runs))]
        names = sorted(set.intersection(*[set(r.sequences()) for r in self.runs]))
        if not names:
            raise RunError(self.runs[0].path, "the runs share no test sequence")
        self.sequences = {n: self._sequence(n) for n in names}

    def _sequence(self, name: str) -> SequenceData:
        first = self.runs[0].predictions[name]
        run_view.check_comparable(self.runs, name)
        tracks, distance = [], None
        for run, label, color in zip(self.runs, self.labels, self.colors):
            pred = run.predictions[name]
            curves = run_view.sequence_curves(pred)
            distance = curves["distance_m"] if distance is None else distance  # along the shared GT
            pde = np.where(curves["distance_m"] >= 5.0, curves["pde"], np.nan)
            hold, right = run_view.holds(pred) or (None, None)  # heading fusion (workbench infer --heading-fusion)
            tracks.append(ModelTrack(label, color, run_view.as_xyz(pred["p_pred"]), curves["error_m"], pde, pred["v_pred"],
                                     run.metrics[name], pred.get("frame_heading"),
                                     str(run.config["model"].get("args", {}).get("frame", "canonical")), hold, right))
        return SequenceData(
            name=name, t=first["t"], p_gt=run_view.as_xyz(first["p_gt"]),
            distance_m=distance, t_window=first["t_window"], v_gt=first["v_gt"],
            window_start=first.get("window_start", np.arange(len(first["t_window"]))),
            t_features=first.get("t_features"), features=first.get("features"), tracks=tracks,
            drawn=run_view.decimate(len(first["t"]), MAX_DRAWN_POINTS))

    def sorted_names(self, key: str = "name") -> list[str]:
        """Sequence names sorted by name, or by a metric of the first model, worst first."""
        names = list(self.sequences)
        if key == "name":
            return sorted(names)
        return sorted(names, key=lambda n: -np.mean([t.metrics[key] for t in self.sequences[n].tracks]))

    def split_means(self) -> dict[str, dict[str, float]]:
        """Mean metrics over the whole test split, per model label."""
        out = {}
        for k, label in enumerate(self.labels):
            rows = [s.tracks[k].metrics for s in self.sequences.values()]
            out[label] = {m: float(np.mean([r[m] for r in rows])) for m in ("ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m")}
            if all(r.get("ate_yaw_aligned_m") is not None for r in rows):  # runs before 2026-12-17 lack it
                out[label]["ate_yaw_aligned_m"] = float(np.mean([r["ate_yaw_aligned_m"] for r in rows]))
        return out
