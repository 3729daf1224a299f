"""Two viewer panels of the drift analysis, for the walk and window a tab shows:

- ``DriftPanel`` ("Why it drifts"): each model's heading/scale split for the selected walk
  (ckanio/explain/drift.py), the position error each part alone causes over time, and the walk's worst
  10-s segments as buttons that move the time slider there.
- ``AttributionPanel`` (under the IMU window plot): integrated gradients (ckanio/explain/attribution.py)
  of a model's predicted speed (or vx, vy) for the window under the slider, as a channel x time
  heatmap, on request (a button; "follow the slider" recomputes on every window change).
"""

from __future__ import annotations

import warnings

import numpy as np
import plotly.graph_objects as go

from ckanio.explain.attribution import (
    BASELINES,
    CHANNELS,
    TARGETS,
    AttributionWarning,
    attribute,
    input_samples,
    model_input,
)
from ckanio.explain.drift import decompose, worst_segments
from workbench.figures.colors import hex_color
from workbench.figures.plots import LAYOUT

N_BUTTONS = 5
SEGMENT_S = 10.0


def split_figure(seq, decomps: dict, visible: set[str]) -> go.Figure:
    """|position error| caused by the heading part alone (solid) and the scale part alone (dotted), per model."""
    fig = go.Figure()
    for tr in seq.tracks:
        if tr.label in visible and tr.label in decomps:
            d = decomps[tr.label]
            color = hex_color(tr.color)
            fig.add_trace(go.Scatter(x=d.t, y=np.linalg.norm(d.p_heading, axis=1), name=f"{tr.label}: heading",
                                     mode="lines", line=dict(color=color)))
            fig.add_trace(go.Scatter(x=d.t, y=np.linalg.norm(d.p_scale, axis=1), name=f"{tr.label}: scale",
                                     mode="lines", line=dict(color=color, dash="dot")))
    fig.update_layout(title="position error each part alone causes", xaxis_title="time (s)",
                      yaxis_title="m", **LAYOUT)
    return fig


class DriftPanel:
    def __init__(self, session) -> None:
        self.s, gui = session, session.gui
        self.buttons: list = []
        self.segments: list[tuple[float, float, str, float]] = []
        self.decomps: dict = {}
        with gui.add_folder("Why it drifts") as folder:
            self.folder = folder
            self.md = gui.add_markdown("")
            self.plot = gui.add_plotly(go.Figure(), aspect=1.3)
            self.worst_md = gui.add_markdown(f"**Worst {SEGMENT_S:.0f}-s segments of this walk** (click: jump there)")

    def show(self, seq) -> None:
        """A new walk: decompose every model's prediction, the summary, the plot and the buttons."""
        self.decomps = {tr.label: decompose(seq.t_window, seq.v_gt, tr.v) for tr in seq.tracks}
        rows = ["| model | heading | scale | heading RMS | speed error | false motion |", "|---|---|---|---|---|---|"]
        for label, d in self.decomps.items():
            m = d.summary()
            rows.append(f"| {label} | {m['share_heading']:.0%} | {m['share_scale']:.0%} | "
                        f"{m['heading_error_rms_deg']:.1f}° | {m['speed_error_mean_m_s']:+.2f} m/s | "
                        f"{m['false_motion_m']:.2f} m in {m['standing_s']:.0f} s |")
        self.md.content = ("\n".join(rows) + "\n\nShares of the ATE that the heading part and the scale part of the "
                           "velocity error would cause alone (ckanio/explain/drift.py).")
        segs = []
        for label, d in self.decomps.items():
            err = np.linalg.norm(d.error, axis=1)
            segs += [(a, b, label, e) for a, b, e in worst_segments(d.t, err, SEGMENT_S, N_BUTTONS)]
        self.segments = sorted(segs, key=lambda x: -x[3])[:N_BUTTONS]
        for b in self.buttons:
            b.remove()
        self.buttons = []
        with self.folder:
            for i, (a, b, label, e) in enumerate(self.segments):
                btn = self.s.gui.add_button(f"{a:.0f}-{b:.0f} s: {e:.2f} m/s ({label})")
                btn.on_click(lambda _, t=a: self.jump(t))
                self.buttons.append(btn)
        self.redraw()

    def jump(self, t: float) -> None:
        self.s.time_slider.value = float(np.clip(t, self.s.time_slider.min, self.s.time_slider.max))

    def redraw(self) -> None:
        self.plot.figure = split_figure(self.s._seq(), self.decomps, self.s.visible_models())


def attribution_figure(t: np.ndarray, values: np.ndarray, title: str) -> go.Figure:
    """values (6, L) over t (L,) s: red pushes the output up, blue down."""
    lim = float(np.abs(values).max()) or 1.0
    fig = go.Figure(go.Heatmap(z=values, x=t, y=list(CHANNELS), colorscale="RdBu_r", zmin=-lim, zmax=lim,
                               colorbar=dict(title="contribution")))
    fig.update_layout(title=dict(text=title, font=dict(size=11)), xaxis_title="time (s)",
                      **{**LAYOUT, "height": 280})
    return fig


class AttributionPanel:
    """Built inside the "Plots" folder, under the IMU window."""

    def __init__(self, session) -> None:
        self.s, gui = session, session.gui
        self.model_dd = gui.add_dropdown("explain model", session.data.labels)
        self.target_dd = gui.add_dropdown("explain output", TARGETS, hint="the predicted speed |v|, or vx / vy")
        self.baseline_dd = gui.add_dropdown("baseline", BASELINES,
                                            hint="mean: each channel held at its window mean; zero: all channels 0")
        self.button = gui.add_button("attribute the window under the slider")
        self.follow = gui.add_checkbox("follow the slider", False, hint="recompute on every window change (slow)")
        self.md = gui.add_markdown("*Integrated gradients of the chosen output w.r.t. the window (captum).*")
        self.plot = gui.add_plotly(attribution_figure(np.zeros(2), np.zeros((6, 2)), ""), aspect=0.9)
        self.last: object = None
        self.button.on_click(lambda _: self.update())

    def window_changed(self) -> None:
        if self.follow.value:
            self.update()

    def update(self) -> None:
        s = self.s
        seq = s._seq()
        k = seq.window_at(float(s.time_slider.value))
        run = s.data.runs[s.data.labels.index(self.model_dd.value)]
        pred = run.predictions[seq.name]
        history = run.history
        try:
            x = model_input(pred, k, run.window, history)
            with warnings.catch_warnings():  # said in the panel instead
                warnings.simplefilter("ignore", AttributionWarning)
                a = attribute(run.model, x, self.target_dd.value, self.baseline_dd.value)
        except Exception as e:  # captum missing, an old run without features: say so in the panel
            self.md.content = f"*{e}*"
            return
        self.last = a
        t = np.asarray(pred["t_features"])[input_samples(pred, k, run.window, history)]
        err = a.completeness_error
        self.md.content = (f"**{self.model_dd.value}**, window {k} (t = {seq.t_window[k]:.2f} s): "
                           f"{a.target} {a.f_x:.3f} against {a.f_baseline:.3f} at the {a.baseline} baseline; "
                           + ("the " if a.converged else "")
                           + (f"contributions sum to the difference within {100 * err:.2f} % ({a.steps} integration points)."
                              if a.converged else
                              f"**not complete**: after {a.steps} integration points the contributions still miss the "
                              f"difference by {100 * err:.1f} % (asked: {100 * a.tolerance:g} %); read them as rough."))
        self.plot.figure = attribution_figure(t, a.values, f"{self.model_dd.value}: what the {a.target} of window "
                                                           f"{k} rests on")
