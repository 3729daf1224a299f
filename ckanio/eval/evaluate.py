"""Evaluation: model -> window velocities -> trajectory -> metrics, per test sequence.

Also two trivial baselines so a number means something:
- ``zero_velocity``: the walker never moves from the start;
- ``straight_line``: constant mean training speed along the direction of the first ground-truth
  window (it gets the start heading for free, as every method gets the start position).
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import torch.nn as nn

from ckanio.data.sequence import ImuSequence
from ckanio.data.windows import WindowConfig, WindowSet
from ckanio.eval.heading_fusion import Hold
from ckanio.eval.integrate import integrate_velocity, window_centres
from ckanio.eval.metrics import CONVENTIONS, trajectory_metrics
from ckanio.eval.predict import predict_with_frames
from ckanio.storage.atomic import atomic_write_csv, atomic_write_json
from ckanio.storage.run_folder import METRICS_CSV, METRICS_JSON, write_predictions
from ckanio.utils.device import pick_device
from ckanio.utils.progress import Progress


def sequence_result(seq: ImuSequence, windows: WindowSet, v_pred: np.ndarray, live_hold: np.ndarray | None = None,
                    shown_xy: np.ndarray | None = None) -> dict:
    """Integrate one sequence's predicted window velocities and score the trajectory; ``live_hold`` (K,) rad: the
    positions as a phone shows them (heading fusion's LIVE, ckanio/eval/integrate.py); ``shown_xy`` (K, 2) m: the
    knots' x, y as the live hold per grip shows them (ckanio/eval/grip_hold.py)."""
    cfg = windows.cfg
    d = cfg.target_dim
    starts = windows.local_starts(0)
    centres = window_centres(starts, cfg.window)
    frames, p_pred = integrate_velocity(seq.t, starts, cfg.window, v_pred.astype(np.float64),
                                        seq.p_world[centres[0], :d], live_hold, shown_xy)
    p_gt = seq.p_world[frames, :d]
    return {
        "name": seq.name, "t": seq.t[frames], "p_gt": p_gt, "p_pred": p_pred,
        "t_window": seq.t[centres], "v_gt": windows.targets.astype(np.float64), "v_pred": v_pred.astype(np.float64),
        "window_start": starts, "t_features": seq.t, "features": windows.features,
        "imu_device": np.concatenate([seq.gyro, seq.acc], axis=1).astype(np.float32),
        "metrics": trajectory_metrics(p_pred, p_gt, seq.rate_hz),
    }


def per_sequence_windows(sequences: Sequence[ImuSequence], cfg: WindowConfig) -> list[WindowSet]:
    """One WindowSet per sequence (evaluation integrates each sequence on its own)."""
    return [WindowSet([seq], cfg) for seq in sequences]


def evaluate_model(model: nn.Module, sequences: Sequence[ImuSequence], cfg: WindowConfig,
                   device: str = "auto", quiet: bool = False, windows: list[WindowSet] | None = None,
                   backend=None, heading_fusion_s: Hold | None = None) -> list[dict]:
    """One result dict per sequence (see ``sequence_result``), in the given order; ``backend``
    (ckanio.deploy.backends.Backend) runs the model compiled or in ONNX Runtime. ``heading_fusion_s``: the model's
    speeds walked along the phone's heading, turned by the hold with this time constant (s), one hold for the walk
    ("walk"), one per grip ("grip"), the live hold ("live"; ckanio/eval/heading_fusion.py) or the live hold per grip
    ("live-grip"; ckanio/eval/grip_hold.py); the result then keeps
    the model's own velocities as ``v_model`` and the hold as ``heading_hold``."""
    dev = pick_device(device)
    model.to(dev)
    bar = Progress("evaluate", len(sequences), "seq", quiet)
    out = []
    for i, (seq, ws) in enumerate(zip(sequences, windows or per_sequence_windows(sequences, cfg))):
        v, frames = predict_with_frames(model, ws, device=dev, backend=backend)
        raw = hold = live = shown = None
        if heading_fusion_s is not None:
            from ckanio.eval.grip import grip_segments
            from ckanio.eval.grip_hold import live_grip_walk
            from ckanio.eval.heading_fusion import GRIP, LIVE, LIVE_GRIP, fuse_heading, window_phone_heading
            starts = ws.local_starts(0)
            tau = seq.t[window_centres(starts, cfg.window)]
            raw = v
            if heading_fusion_s == LIVE_GRIP:
                v, hold, shown, _ = live_grip_walk(v, seq.q_world_device, starts, cfg.window, tau)
            else:
                segments = (grip_segments(seq.q_world_device, starts, cfg.window, tau) if heading_fusion_s == GRIP
                            else None)
                v, hold = fuse_heading(v, window_phone_heading(seq.q_world_device, starts, cfg.window), tau,
                                       heading_fusion_s, segments)
            live = hold if heading_fusion_s == LIVE else None
        result = sequence_result(seq, ws, v, live, shown)
        if raw is not None:
            result["v_model"], result["heading_hold"] = raw.astype(np.float64), hold
        if frames is not None:  # a model in the canonical frame: its heading per window (ckanio/explain/frame_heading.py)
            from ckanio.explain.frame_heading import frame_heading
            result["frame_heading"] = frame_heading(frames.astype(np.float64))
            result["frame_det"] = np.linalg.det(frames.astype(np.float64))
        out.append(result)
        bar.update(i + 1)
    return out


def trivial_baselines(sequences: Sequence[ImuSequence], cfg: WindowConfig, mean_speed: float,
                      windows_list: list[WindowSet] | None = None) -> dict[str, dict]:
    """Mean metrics of the zero-velocity and mean-speed straight-line baselines."""
    rows: dict[str, list[dict]] = {"zero_velocity": [], "straight_line": []}
    for seq, windows in zip(sequences, windows_list or per_sequence_windows(sequences, cfg)):
        speeds = np.linalg.norm(windows.targets[:, :2], axis=1)
        moving = np.flatnonzero(speeds > 0.2)
        first = moving[0] if moving.size else int(np.argmax(speeds))
        direction = windows.targets[first].copy()
        direction[2:] = 0.0
        direction /= max(float(np.linalg.norm(direction)), 1e-9)
        straight = np.broadcast_to(direction * mean_speed, windows.targets.shape)
        rows["zero_velocity"].append(sequence_result(seq, windows, np.zeros_like(windows.targets))["metrics"])
        rows["straight_line"].append(sequence_result(seq, windows, np.array(straight))["metrics"])
    return {k: summarize(v) for k, v in rows.items()}


def summarize(metrics: list[dict]) -> dict[str, float]:
    """Mean of each metric over sequences."""
    return {k: float(np.mean([m[k] for m in metrics])) for k in metrics[0]} if metrics else {}


def write_results(run: Path, results: list[dict], extra: dict | None = None) -> dict:
    """Write predictions.h5, metrics.csv and metrics.json; returns the summary."""
    run = Path(run)
    write_predictions(run, results)
    rows = [{"sequence": r["name"], **r["metrics"], "duration_s": float(r["t"][-1] - r["t"][0])} for r in results]
    atomic_write_csv(run / METRICS_CSV, rows)
    summary = {"n_sequences": len(rows), "mean": summarize([r["metrics"] for r in results]),
               "conventions": CONVENTIONS, **(extra or {})}
    atomic_write_json(run / METRICS_JSON, summary)
    return summary
