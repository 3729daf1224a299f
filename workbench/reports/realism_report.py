"""``workbench data realism``: the gait statistics of datasets side by side (ckanio/data/gait.py), as one
self-contained HTML report (plotly) plus the figures as plotly JSON and the headline numbers as JSON. This
is how the synthetic generator is judged against real walks.

    write_realism(datasets, out) -> {"html": out/realism.html, "figures": out/figures.json, "summary": out/summary.json}

``datasets`` maps a label to (GaitWindows, summary dict); labels keep their order and colours.
"""

from __future__ import annotations

import html
import json
from pathlib import Path

import numpy as np
import plotly.graph_objects as go

from ckanio.data.gait import GaitWindows, spectrum_hz
from ckanio.storage.atomic import atomic_write_bytes, atomic_write_json
from workbench.figures.colors import hex_color, model_color

LAYOUT = dict(template="plotly_white", height=380, margin=dict(l=60, r=20, t=50, b=50), font=dict(size=12),
              legend=dict(orientation="h", y=-0.22))
MAX_POINTS = 1500
"""Scatter points per dataset (evenly spaced over its walking windows)."""

Datasets = dict[str, tuple[GaitWindows, dict]]


def _colors(d: Datasets) -> dict[str, str]:
    return {label: hex_color(model_color(i)) for i, label in enumerate(d)}


def cadence_figure(d: Datasets) -> go.Figure:
    fig, col = go.Figure(), _colors(d)
    for label, (g, s) in d.items():
        ok = np.flatnonzero(g.walking & np.isfinite(g.step_hz))
        idx = ok[np.linspace(0, len(ok) - 1, min(len(ok), MAX_POINTS)).astype(int)] if len(ok) else ok
        fig.add_scatter(x=g.speed_m_s[idx], y=g.step_hz[idx], mode="markers", name=label, opacity=0.35,
                        marker=dict(size=4, color=col[label]))
        line = s["cadence_line"]
        if np.isfinite(line["slope_hz_per_m_s"]):
            x = np.array([0.3, max(0.31, float(np.percentile(g.speed_m_s[ok], 99)) if len(ok) else 2.0)])
            fig.add_scatter(x=x, y=line["intercept_hz"] + line["slope_hz_per_m_s"] * x, mode="lines",
                            name=f"{label}: {line['at_0.8_m_s_hz']:.2f} Hz at 0.8 m/s", line=dict(color=col[label], width=3))
    fig.add_vline(x=0.8, line_dash="dot", line_color="#999")
    fig.update_layout(title="Step frequency against speed (4-s windows; fitted line)", xaxis_title="speed (m/s)",
                      yaxis_title="step frequency (Hz)", **LAYOUT)
    return fig


def spectrum_figure(d: Datasets, which: str) -> go.Figure:
    fig, col, f = go.Figure(), _colors(d), spectrum_hz()
    for label, (g, _) in d.items():
        psd = g.acc_psd if which == "acc" else g.gyro_psd
        if g.walking.any():
            fig.add_scatter(x=f[1:], y=np.median(psd[g.walking], axis=0)[1:], mode="lines", name=label,
                            line=dict(color=col[label]))
    unit = "(m/s²)²/Hz" if which == "acc" else "(rad/s)²/Hz"
    fig.update_layout(title=f"|{which}| spectrum while walking (median over windows)", xaxis_title="frequency (Hz)",
                      yaxis_title=unit, yaxis_type="log", **LAYOUT)
    return fig


def placement_figure(d: Datasets) -> go.Figure:
    fig, col = go.Figure(), _colors(d)
    for label, (_, s) in d.items():
        by = s["acc_std_by_placement_m_s2"]
        fig.add_bar(x=list(by), y=list(by.values()), name=label, marker_color=col[label],
                    text=[f"{v:.2f}" for v in by.values()], textposition="outside")
    fig.update_layout(title="|acc| standard deviation per placement while walking (median over 4-s windows)",
                      yaxis_title="m/s²", barmode="group", **LAYOUT)
    return fig


def histogram_figure(d: Datasets, field: str, title: str, axis: str, bins: np.ndarray) -> go.Figure:
    fig, col = go.Figure(), _colors(d)
    for label, (g, _) in d.items():
        counts, _ = np.histogram(getattr(g, field), bins=bins)
        share = counts / max(1, counts.sum())
        fig.add_scatter(x=0.5 * (bins[1:] + bins[:-1]), y=share, mode="lines", line_shape="hvh", name=label,
                        line=dict(color=col[label], width=2))
    fig.update_layout(title=title, xaxis_title=axis, yaxis_title="share of windows", **LAYOUT)
    return fig


def standing_figure(d: Datasets) -> go.Figure:
    fig, col = go.Figure(), _colors(d)
    for label, (_, s) in d.items():
        fig.add_bar(x=[label], y=[100 * s["standing_fraction"]], marker_color=col[label], name=label,
                    text=[f"{100 * s['standing_fraction']:.1f} %"], textposition="outside")
    fig.update_layout(title="Standing time (windows under 0.1 m/s)", yaxis_title="% of windows", showlegend=False,
                      **LAYOUT)
    return fig


def figures(d: Datasets) -> list[tuple[str, go.Figure]]:
    return [("cadence", cadence_figure(d)), ("acc_spectrum", spectrum_figure(d, "acc")),
            ("gyro_spectrum", spectrum_figure(d, "gyro")), ("placement", placement_figure(d)),
            ("turn", histogram_figure(d, "turn_deg_s", "Turn rate (|mean world-z rate| per window)", "deg/s",
                                      np.arange(0, 125, 5.0))),
            ("speed", histogram_figure(d, "speed_m_s", "Speed", "m/s", np.arange(0, 2.3, 0.1))),
            ("standing", standing_figure(d))]


def _summary_table(d: Datasets) -> str:
    rows = [("walks", lambda s: f"{s['walks']}"), ("hours", lambda s: f"{s['hours']:.2f}"),
            ("rate (Hz)", lambda s: ", ".join(f"{r:g}" for r in s["rate_hz"])),
            ("median walking speed (m/s)", lambda s: f"{s['speed_median_m_s']:.2f}"),
            ("median step frequency (Hz)", lambda s: f"{s['step_hz_median']:.2f}"),
            ("step frequency at 0.8 m/s, fitted (Hz)", lambda s: f"{s['cadence_line']['at_0.8_m_s_hz']:.2f}"),
            ("|acc| std walking (m/s²)", lambda s: f"{s['acc_std_walking_m_s2']:.2f}"),
            ("|gyro| RMS walking (rad/s)", lambda s: f"{s['gyro_rms_walking_rad_s']:.2f}"),
            ("turn rate, 90th percentile (deg/s)", lambda s: f"{s['turn_p90_deg_s']:.0f}"),
            ("standing (% of windows)", lambda s: f"{100 * s['standing_fraction']:.1f}")]
    head = "".join(f"<th>{html.escape(k)}</th>" for k in d)
    body = "".join(f"<tr><td>{html.escape(name)}</td>" + "".join(f"<td>{fmt(s)}</td>" for _, s in d.values()) + "</tr>"
                   for name, fmt in rows)
    return f"<table class='summary'><tr><th></th>{head}</tr>{body}</table>"


DISTANCE_NAMES = {
    "lsd_acc_db": "‖acc‖ log-spectral distance, 0.5-5 Hz (dB)", "lsd_gyro_db": "‖gyro‖ log-spectral distance, 0.5-5 Hz (dB)",
    "step_power_gyro_log2": "‖gyro‖ power 1.2-1.8 Hz, abs log2 ratio",
    "step_power_acc_log2": "‖acc‖ power 1.2-1.8 Hz, abs log2 ratio",
    "w1_turn_deg_s": "turn rate, Wasserstein-1 (deg/s)", "w1_speed_m_s": "walking speed, Wasserstein-1 (m/s)",
    "w1_acc_std_m_s2": "‖acc‖ std walking, Wasserstein-1 (m/s²)"}
"""Row names (‖x‖ for a vector's magnitude: a pipe would split a Markdown table's cell)."""


def realism_distances(d: Datasets, reference: str) -> dict[str, dict[str, float]]:
    """Every dataset's distances from ``reference`` (ckanio/data/realism.py), the reference itself included (0)."""
    from ckanio.data.realism import distances
    ref = d[reference][0]
    return {label: distances(g, ref) for label, (g, _) in d.items()}


def distance_rows(dist: dict[str, dict[str, float]], reference: str) -> tuple[list[str], list[list[str]]]:
    """The distance table's header and rows (one per figure, one column per dataset, the step-band power ratios and
    the placements compared below), as text cells for Markdown and HTML alike."""
    from ckanio.data.realism import DISTANCES
    labels = list(dist)
    rows = [[DISTANCE_NAMES[key], *(f"{dist[k][key]:.3f}" for k in labels)] for key in DISTANCES]
    rows += [[f"‖{name}‖ step-band power / {reference}'s", *(f"{dist[k][f'step_power_{name}_ratio']:.2f}x" for k in labels)]
             for name in ("gyro", "acc")]
    rows.append([f"{reference}'s walks with median ‖acc‖ std outside the 5-95 % band",
                 *(f"{dist[k]['acc_std_walks_outside']} ({dist[k]['acc_std_band_m_s2'][0]:.2f}-"
                   f"{dist[k]['acc_std_band_m_s2'][1]:.2f} m/s²)" for k in labels)])
    rows.append(["windows compared (placement)", *(dist[k]["placements"] for k in labels)])
    return [f"distance from {reference}", *labels], rows


def distance_table(dist: dict[str, dict[str, float]], reference: str) -> list[str]:
    """The distance table as Markdown lines."""
    head, rows = distance_rows(dist, reference)
    return ["| " + " | ".join(head) + " |", "|---" * len(head) + "|", *("| " + " | ".join(r) + " |" for r in rows)]


def _distance_html(dist: dict[str, dict[str, float]], reference: str) -> str:
    head, rows = distance_rows(dist, reference)
    th = "".join(f"<th>{html.escape(c)}</th>" for c in head)
    tr = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return (f"<h2>Realism as numbers: distance from {html.escape(reference)}</h2><table class='summary'><tr>{th}</tr>"
            f"{tr}</table><p>0: the same as the reference (ckanio/data/realism.py).</p>")


def report_html(d: Datasets, reference: str | None = None) -> str:
    parts = [f"<div class='fig' id='fig-{name}'>" + fig.to_html(full_html=False, include_plotlyjs=(i == 0),
                                                                  div_id=f"plot-{name}") + "</div>"
             for i, (name, fig) in enumerate(figures(d))]
    specs = "".join(f"<li><b>{html.escape(k)}</b>: {html.escape(s['spec'])}</li>" for k, (_, s) in d.items())
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>Gait realism</title><style>"
            "body{font-family:sans-serif;max-width:1200px;margin:20px auto;color:#222}"
            "table.summary{border-collapse:collapse;font-size:14px}table.summary td,table.summary th"
            "{border:1px solid #ccc;padding:4px 10px;text-align:right}table.summary td:first-child{text-align:left}"
            "</style></head><body><h1>Gait realism</h1><ul>" + specs + "</ul>"
            "<p>4-s windows every 2 s at each dataset's native rate; step frequency = the |acc| spectral peak in "
            "0.8-3.2 Hz; speed from the ground-truth positions (ckanio/data/gait.py).</p>"
            f"{_summary_table(d)}{_distance_html(realism_distances(d, reference), reference) if reference else ''}"
            f"{''.join(parts)}</body></html>")


def write_realism(d: Datasets, out: Path, reference: str | None = None) -> dict[str, Path]:
    """The report; with ``reference`` (a label of ``d``) also every dataset's distances from it, in the HTML and in
    summary.json ("distances": {"reference": label, label: {figure: value}})."""
    out = Path(out)
    paths = {"html": out / "realism.html", "figures": out / "figures.json", "summary": out / "summary.json"}
    atomic_write_bytes(paths["html"], report_html(d, reference).encode())
    atomic_write_bytes(paths["figures"], json.dumps({name: json.loads(fig.to_json()) for name, fig in figures(d)}).encode())
    summary = {label: s for label, (_, s) in d.items()}
    if reference:
        summary["distances"] = {"reference": reference, **realism_distances(d, reference)}
    atomic_write_json(paths["summary"], summary)
    return paths
