"""A run's training health (RUN/health.h5, ckanio/explain/health.py) in a Rerun recording, on a ``step`` timeline
(optimiser steps, 1-based over the run):

    /model/M/health/verdicts                   TextDocument, static: the one-line verdicts
    /model/M/health/loss                       Scalars: the recorded steps' batch loss
    /model/M/health/<metric>/<layer>           Scalars per layer: log10_update_ratio, log10_grad_norm, saturation,
                                               clipped, act_std, t0_energy (KAN-only metrics only for KAN layers)
    /model/M/health/heatmap/<metric>           Tensor (layer x record), static: the same metric for every layer

Used by recording.py (the run's recording) and live.py (``train --live``, rows appended as epochs end).
"""

from __future__ import annotations

import numpy as np

from ckanio.explain.health import metric, verdicts_markdown

SERIES = {"log10_update_ratio": ("update_ratio", True), "log10_grad_norm": ("grad_norm", True),
          "saturation": ("saturation", False), "clipped": ("clipped", False), "act_std": ("act_std", False),
          "t0_energy": ("t0_energy", False)}
"""entity name -> (health.h5 metric, drawn as log10)."""


def _values(h: dict, key: str, log: bool, rows=slice(None)) -> np.ndarray:
    v = metric(h, key, rows).astype(np.float64)
    return np.log10(np.where(v > 0, v, np.nan)) if log else v


def verdict_document(rr, h: dict):
    """The verdicts as the TextDocument both the recording and the live stream log."""
    return rr.TextDocument(verdicts_markdown(h), media_type="text/markdown")


def _safe(name: str) -> str:
    return name.replace(".", "_") or "model"


def log_health_rows(rec, rr, h: dict, base: str, rows=slice(None)) -> None:
    """The time series of ``rows`` of the record ``h`` under ``base`` (e.g. /model/M/health) on the step timeline."""
    steps = np.asarray(h["step"][rows], np.int64)
    if not len(steps):
        return
    at = [rr.TimeColumn("step", sequence=steps)]
    rec.send_columns(f"{base}/loss", indexes=at, columns=rr.Scalars.columns(scalars=np.asarray(h["loss"][rows], float)))
    for entity, (key, log) in SERIES.items():
        v = _values(h, key, log, rows)
        for i, layer in enumerate(h["layers"]):
            if np.isfinite(v[:, i]).any():
                rec.send_columns(f"{base}/{entity}/{_safe(layer)}", indexes=at,
                                 columns=rr.Scalars.columns(scalars=v[:, i]))


def log_health(s, h: dict | None, label: str) -> None:
    """The whole record of one run into a recording (nothing where the run has none)."""
    if h is None or not len(h["step"]):
        return
    base = f"/model/{label}/health"
    s.rec.log(f"{base}/verdicts", verdict_document(s.rr, h), static=True)
    log_health_rows(s.rec, s.rr, h, base)
    for entity, (key, log) in SERIES.items():
        v = _values(h, key, log)
        keep = np.isfinite(v).any(axis=0)
        if keep.any():
            s.rec.log(f"{base}/heatmap/{entity}", s.rr.Tensor(np.nan_to_num(v[:, keep].T).astype(np.float32),
                                                              dim_names=["layer", "record"]), static=True)


def health_views(rrb, label: str) -> object:
    """The model tab's "training health" column."""
    base = f"/model/{label}/health"
    return rrb.Vertical(
        rrb.TextDocumentView(origin=f"{base}/verdicts", name="training health: verdicts"),
        rrb.TimeSeriesView(origin=f"{base}/loss", name="batch loss (recorded steps)"),
        rrb.TimeSeriesView(origin=f"{base}/log10_update_ratio", name="log10 update/weight per layer (rule: -3)"),
        rrb.TimeSeriesView(origin=f"{base}/saturation", name="tanh saturation per KAN layer"),
        rrb.TensorView(origin=f"{base}/heatmap/log10_update_ratio", name="log10 update/weight (layer x record)"),
        name="training health")
