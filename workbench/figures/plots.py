"""Plotly figures of a run: PDE curves, velocities, Chebyshev activations, EKSA maps.

Every function takes plain arrays or viewer data and returns a ``plotly.graph_objects.Figure``;
curves are decimated by the caller (``SequenceData.drawn``), so figures stay small.
"""

from __future__ import annotations

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ckanio.models.layers.chebykan import chebykan_layers
from workbench import run_view
from workbench.figures.colors import GT_COLOR, hex_color

LAYOUT = dict(margin=dict(l=50, r=10, t=30, b=40), height=260, template="plotly_white",
              legend=dict(orientation="h", y=-0.25), font=dict(size=11))


def pde_figure(seq, visible: set[str], by: str = "time") -> go.Figure:
    """PDE (%) of every visible model over time (s) or over distance travelled (m)."""
    idx = seq.drawn
    x = seq.t[idx] if by == "time" else seq.distance_m[idx]
    fig = go.Figure()
    for tr in seq.tracks:
        if tr.label in visible:
            fig.add_trace(go.Scatter(x=x, y=100 * tr.pde[idx], name=tr.label, mode="lines",
                                     line=dict(color=hex_color(tr.color))))
    fig.update_layout(title=f"PDE over {by}", xaxis_title="time (s)" if by == "time" else "distance travelled (m)",
                      yaxis_title="PDE (%)", **LAYOUT)
    return fig


def velocity_figure(seq, visible: set[str]) -> go.Figure:
    """Ground-truth vs predicted window velocity per axis (m/s)."""
    d = seq.v_gt.shape[1]
    fig = make_subplots(rows=d, cols=1, shared_xaxes=True, vertical_spacing=0.06)
    keep = run_view.decimate(len(seq.t_window), 1000)
    tw = seq.t_window[keep]
    for a in range(d):
        fig.add_trace(go.Scatter(x=tw, y=seq.v_gt[keep, a], name=f"v{'xyz'[a]} gt", mode="lines",
                                 line=dict(color=hex_color(GT_COLOR))), row=a + 1, col=1)
        for tr in seq.tracks:
            if tr.label in visible:
                fig.add_trace(go.Scatter(x=tw, y=tr.v[keep, a], name=f"v{'xyz'[a]} {tr.label}", mode="lines",
                                         line=dict(color=hex_color(tr.color), width=1)), row=a + 1, col=1)
        fig.update_yaxes(title_text=f"v{'xyz'[a]} (m/s)", row=a + 1, col=1)
    fig.update_layout(title="velocity: ground truth vs predicted", **{**LAYOUT, "height": 120 + 120 * d})
    fig.update_xaxes(title_text="time (s)", row=d, col=1)
    return fig


def hold_figure(seq, visible: set[str]) -> go.Figure:
    """A heading-fused run's hold against the one that was right, per window (deg; heading_fusion.true_hold): where
    they part, the walk turns away from the truth."""
    fig = go.Figure()
    keep = run_view.decimate(len(seq.t_window), 1000)
    tw = seq.t_window[keep]
    for tr in seq.tracks:
        if tr.label in visible and tr.hold is not None:
            fig.add_trace(go.Scatter(x=tw, y=np.degrees(tr.right_hold[keep]), name=f"right hold for {tr.label}",
                                     mode="lines", line=dict(color=hex_color(GT_COLOR), width=1)))
            fig.add_trace(go.Scatter(x=tw, y=np.degrees(tr.hold[keep]), name=f"hold {tr.label}", mode="lines",
                                     line=dict(color=hex_color(tr.color), width=2)))
    fig.update_layout(title="heading hold (deg): the run's and the right one", **LAYOUT)
    fig.update_xaxes(title_text="time (s)")
    fig.update_yaxes(title_text="hold (deg)")
    return fig


def activation_figure(run: run_view.RunView, layer_name: str, channel: int, epoch: int | None = None) -> go.Figure:
    """One input channel of one ChebyKAN layer: learned phi(x) (mean over outputs, 10-90 % band),
    its basis contributions c_i T_i(tanh x), the activation at initialisation and, with ``epoch``
    (an index into RUN/epochs.h5), the mean curve after that epoch."""
    layers = dict(chebykan_layers(run.model))
    layer = layers[layer_name]
    x = run_view.x_grid()
    curves = run_view.activation_curves(layer, x)
    fig = go.Figure()
    fig.add_trace(go.Scatter(x=np.concatenate([x, x[::-1]]), y=np.concatenate([curves["p90"][channel], curves["p10"][channel][::-1]]),
                             fill="toself", fillcolor="rgba(31,119,180,0.15)", line=dict(width=0), name="10-90 % of outputs"))
    for i, contrib in enumerate(run_view.basis_contributions(layer, channel, x)):
        fig.add_trace(go.Scatter(x=x, y=contrib, mode="lines", name=f"c{i}·T{i}", line=dict(width=1, dash="dot")))
    if run.init_model is not None:
        init = run_view.activation_curves(dict(chebykan_layers(run.init_model))[layer_name], x)
        fig.add_trace(go.Scatter(x=x, y=init["mean"][channel], mode="lines", name="at initialisation",
                                 line=dict(color="#999", dash="dash")))
    fig.add_trace(go.Scatter(x=x, y=curves["mean"][channel], mode="lines", name="learned φ(x)",
                             line=dict(color="#1f77b4", width=3)))
    snap = run.snapshots
    if epoch is not None and snap is not None and f"{layer_name}/curves" in snap:
        e = int(np.clip(epoch, 0, len(snap["epoch"]) - 1))
        fig.add_trace(go.Scatter(x=snap["grid"], y=snap[f"{layer_name}/curves"][e, channel].astype(float), mode="lines",
                                 name=f"after epoch {int(snap['epoch'][e])}", line=dict(color="#ff7f0e", width=2)))
    fig.update_layout(title=f"{layer_name or 'layer'} · input channel {channel}", xaxis_title="x (layer input)",
                      yaxis_title="φ(x), mean over outputs", **{**LAYOUT, "height": 300})
    return fig


def eksa_subtitle(kernel: str, diagnostic: str = "") -> str:
    """"EKSA f_Q f_Kᵀ (paper)" and, below, a short diagnostic (ckanio.explain.attention_stats.short_label)."""
    name = {"paper": "f_Q f_Kᵀ", "essa": "q²k²ᵀ", "taylor": "φ_Q φ_Kᵀ", "exact": "exp(ρ²)", "mean": "1/L"}.get(kernel, "")
    return f"EKSA {name} ({kernel})" + (f"<br><sub>{diagnostic}</sub>" if diagnostic else "")


def eksa_figure(approx: np.ndarray, exact: np.ndarray, title: str = "", kernel: str = "paper",
                diagnostic: str = "") -> go.Figure:
    """The EKSA map of the run's kernel above the exact kernel exp(rho^2), both row-normalised
    (L_R x L_R), stacked so they stay legible in a narrow panel; each has its own colour scale.
    ``diagnostic`` (ckanio.explain.attention_stats.label) is written under the first title."""
    fig = make_subplots(rows=2, cols=1, subplot_titles=(eksa_subtitle(kernel, diagnostic), "exact kernel exp(ρ²)"),
                        vertical_spacing=0.14)
    fig.add_trace(go.Heatmap(z=approx, colorscale="Viridis", colorbar=dict(y=0.79, len=0.42)), row=1, col=1)
    fig.add_trace(go.Heatmap(z=exact, colorscale="Viridis", colorbar=dict(y=0.21, len=0.42)), row=2, col=1)
    for r in (1, 2):
        fig.update_xaxes(title_text="key", row=r, col=1)
        fig.update_yaxes(title_text="query", autorange="reversed", row=r, col=1)
    fig.update_layout(title=dict(text=title, y=0.995, font=dict(size=11)),
                      **{**LAYOUT, "height": 560, "margin": dict(l=50, r=10, t=60, b=40)})
    return fig


def set_eksa(fig: go.Figure, approx: np.ndarray, exact: np.ndarray, title: str, kernel: str = "paper",
             diagnostic: str = "") -> go.Figure:
    """Swap the maps (and the diagnostic) of an ``eksa_figure`` in place (much cheaper than a new one)."""
    with fig.batch_update():
        fig.data[0].z = approx
        fig.data[1].z = exact
        fig.layout.title.text = title
        fig.layout.annotations[0].text = eksa_subtitle(kernel, diagnostic)
    return fig


IMU_CHANNELS = ("gyro x", "gyro y", "gyro z", "acc x", "acc y", "acc z")


def imu_window_figure(t: np.ndarray, x: np.ndarray, title: str = "") -> go.Figure:
    """The 6 channels of one IMU window: t (W,) s, x (W, 6) [gyro rad/s, acc m/s^2], world frame."""
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    for j, name in enumerate(IMU_CHANNELS):
        fig.add_trace(go.Scatter(x=t, y=x[:, j], name=name, mode="lines", line=dict(width=1)), row=1 + j // 3, col=1)
    fig.update_yaxes(title_text="gyro (rad/s)", row=1, col=1)
    fig.update_yaxes(title_text="acc (m/s²)", row=2, col=1)
    fig.update_xaxes(title_text="time (s)", row=2, col=1)
    fig.update_layout(title=dict(text=title, font=dict(size=11)), **{**LAYOUT, "height": 320})
    return fig


def set_imu_window(fig: go.Figure, t: np.ndarray, x: np.ndarray, title: str) -> go.Figure:
    """Swap the window shown by an ``imu_window_figure`` in place."""
    with fig.batch_update():
        for j in range(6):
            fig.data[j].x, fig.data[j].y = t, x[:, j]
        fig.layout.title.text = title
    return fig
