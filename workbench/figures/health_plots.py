"""Plotly figures of a run's training health (RUN/health.h5, ckanio/explain/health.py):

- ``loss_figure``: the recorded steps' batch loss and LR (right axis), with the epochs' validation loss
  (history.csv) at their last step;
- ``heatmap_figure``: one metric per layer (rows, in module order) over the recorded steps (columns), log10 where
  the metric spans decades (gradient norm, update/weight ratio).
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ckanio.explain.health import metric
from workbench.figures.plots import LAYOUT

METRICS = {
    "update_ratio": ("update / weight per step (log10; rule of thumb -3)", True),
    "grad_norm": ("gradient norm (log10)", True),
    "saturation": ("share of tanh inputs saturated (|tanh x| > 0.99)", False),
    "clipped": ("share clipped before arccos", False),
    "act_std": ("output std", False),
    "act_mean": ("output mean", False),
    "t0_energy": ("share of output energy in T_0", False),
}
"""metric key -> (title, drawn as log10)."""


def heatmap_figure(h: dict, key: str, title: str = "") -> go.Figure:
    label, log = METRICS[key]
    v = metric(h, key).astype(np.float64)
    keep = np.isfinite(v).any(axis=0)                 # layers the metric applies to (KAN-only metrics)
    layers = [n for n, k in zip(h["layers"], keep) if k]
    z = v[:, keep].T                                  # (layers, steps)
    if log:
        z = np.log10(np.where(z > 0, z, np.nan))
    fig = go.Figure(go.Heatmap(z=z, x=h["step"], y=layers, colorscale="Viridis",
                               colorbar=dict(title=dict(text="log10" if log else "", side="right"), thickness=12),
                               hovertemplate="%{y}<br>step %{x}<br>%{z:.3g}<extra></extra>"))
    fig.update_layout(**{**LAYOUT, "height": max(260, 18 * len(layers) + 80)},
                      title=title or label, xaxis_title="optimiser step")
    fig.update_yaxes(autorange="reversed", tickfont=dict(size=9))
    return fig


def loss_figure(h: dict, history: list[dict] | None = None, steps_per_epoch: int | None = None) -> go.Figure:
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    fig.add_trace(go.Scatter(x=h["step"], y=h["loss"], name="batch loss (recorded steps)", mode="lines+markers",
                             marker=dict(size=4)), secondary_y=False)
    if history and steps_per_epoch:
        fig.add_trace(go.Scatter(x=[int(r["epoch"]) * steps_per_epoch for r in history],
                                 y=[float(r["val_loss"]) for r in history], name="validation loss (epoch end)",
                                 mode="lines+markers"), secondary_y=False)
    fig.add_trace(go.Scatter(x=h["step"], y=h["lr"], name="learning rate", mode="lines",
                             line=dict(dash="dot", color="grey")), secondary_y=True)
    fig.update_layout(**LAYOUT, title="loss over training", xaxis_title="optimiser step")
    fig.update_yaxes(title_text="MSE", type="log", secondary_y=False)
    fig.update_yaxes(title_text="lr", secondary_y=True, showgrid=False)
    return fig
