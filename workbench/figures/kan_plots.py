"""Plotly figures of a Chebyshev-KAN layer's edges (ckanio/explain/kan/edges.py), pykan-style:

- ``graph_figure``: inputs (bottom) -> outputs (top), one line per edge with its opacity by importance
  and a tiny drawing of its activation phi_{o,c} at the edge's middle (for narrow layers, e.g. the stem 6 -> 32);
- ``heatmap_figure``: the C_out x C_in importance matrix (for wide layers);
- ``edge_figure``: one edge's phi_{o,c}(x), its basis terms c_i T_i(tanh x), and the histogram of the
  inputs it sees (grey, right axis).
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ckanio.explain.kan.edges import basis_values, edge_coefficients
from workbench.figures.plots import LAYOUT

GRAPH_MAX_EDGES = 512
OPACITY_BINS = 5


def graph_figure(layer, scores: np.ndarray, lo: np.ndarray, hi: np.ndarray, title: str,
                 in_names: list[str] | None = None) -> go.Figure:
    c_out, c_in = scores.shape
    xin = np.linspace(0, 1, c_in) if c_in > 1 else np.array([0.5])
    xout = np.linspace(0, 1, c_out) if c_out > 1 else np.array([0.5])
    rel = scores / (scores.max() or 1.0)
    coef = edge_coefficients(layer)
    fig = go.Figure()
    bins = np.minimum((rel * OPACITY_BINS).astype(int), OPACITY_BINS - 1)
    g = np.linspace(-1, 1, 16)
    grids = [np.linspace(lo[c], hi[c], 16) for c in range(c_in)]
    bases = [basis_values(layer, grids[c][None])[0] for c in range(c_in)]   # (n+1, 16) per input channel
    for b in range(OPACITY_BINS):
        lx, ly, cx, cy = [], [], [], []
        for o, c in zip(*np.nonzero(bins == b)):
            lx += [xin[c], xout[o], None]
            ly += [0.0, 1.0, None]
            phi = coef[o, c] @ bases[c]
            span = float(np.ptp(phi)) or 1.0
            tpos = 0.2 + 0.6 * ((o + 3 * c) % 7) / 6        # along the edge, staggered so the drawings overlap less
            mx, my = xin[c] + tpos * (xout[o] - xin[c]), tpos
            cx += list(mx + 0.012 * g) + [None]
            cy += list(my + 0.06 * (phi - phi.mean()) / span) + [None]
        if not lx:
            continue
        alpha = 0.08 + 0.92 * (b + 1) / OPACITY_BINS
        fig.add_trace(go.Scatter(x=lx, y=ly, mode="lines", line=dict(color=f"rgba(31,119,180,{alpha:.2f})", width=1),
                                 hoverinfo="skip", showlegend=False))
        fig.add_trace(go.Scatter(x=cx, y=cy, mode="lines", line=dict(color=f"rgba(214,39,40,{alpha:.2f})", width=1),
                                 hoverinfo="skip", showlegend=False))
    names = in_names or [f"in {c}" for c in range(c_in)]
    fig.add_trace(go.Scatter(x=xin, y=np.zeros(c_in), mode="markers+text", text=names, textposition="bottom center",
                             marker=dict(size=9, color="#333"), name="inputs", hovertext=names, hoverinfo="text"))
    fig.add_trace(go.Scatter(x=xout, y=np.ones(c_out), mode="markers", marker=dict(size=6, color="#333"),
                             name="outputs", hovertext=[f"out {o}" for o in range(c_out)], hoverinfo="text"))
    fig.update_xaxes(visible=False)
    fig.update_yaxes(visible=False, range=[-0.15, 1.08])
    fig.update_layout(title=title + " (opacity: importance; red: each edge's activation)",
                      **{**LAYOUT, "height": 420, "showlegend": False})
    return fig


def heatmap_figure(scores: np.ndarray, title: str) -> go.Figure:
    fig = go.Figure(go.Heatmap(z=scores, colorscale="Viridis", colorbar=dict(title="std φ"),
                               hovertemplate="out %{y} <- in %{x}: %{z:.3g}<extra></extra>"))
    fig.update_layout(title=title, xaxis_title="input channel", yaxis_title="output channel",
                      **{**LAYOUT, "height": 420})
    return fig


def edge_figure(layer, o: int, c: int, inputs: np.ndarray, title: str) -> go.Figure:
    """inputs (S,): the samples of input channel c the layer saw."""
    lo, hi = np.percentile(inputs, [0.5, 99.5])
    pad = 0.25 * (hi - lo or 1.0)
    xs = np.linspace(lo - pad, hi + pad, 160)
    coef = edge_coefficients(layer)[o, c]
    basis = basis_values(layer, xs[None])[0]                         # (n+1, G)
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    counts, edges = np.histogram(inputs, bins=40)
    fig.add_trace(go.Bar(x=(edges[:-1] + edges[1:]) / 2, y=counts, marker_color="rgba(128,128,128,0.35)",
                         name="inputs seen", width=np.diff(edges)), secondary_y=True)
    for i in range(len(coef)):
        fig.add_trace(go.Scatter(x=xs, y=coef[i] * basis[i], mode="lines", line=dict(width=1, dash="dot"),
                                 name=f"c{i}·T{i}"), secondary_y=False)
    fig.add_trace(go.Scatter(x=xs, y=coef @ basis, mode="lines", line=dict(width=3, color="#d62728"),
                             name=f"φ {o}<-{c}"), secondary_y=False)
    fig.update_yaxes(title_text="φ(x)", secondary_y=False)
    fig.update_yaxes(title_text="samples", secondary_y=True, showgrid=False)
    fig.update_layout(title=title, xaxis_title="layer input x", **{**LAYOUT, "height": 340})
    return fig
