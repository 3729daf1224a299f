"""``workbench analyze``: the drift analysis (ckanio/explain/analysis.py) as one self-contained HTML report
(plotly, its JavaScript embedded once) and a Markdown summary. Every figure shows all models side
by side in their fixed colours (workbench/figures/colors.py: the k-th model given, as in the viewer).

    write_report(analysis, out) -> {"html": out/report.html, "md": out/summary.md}
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import plotly.graph_objects as go

from ckanio.explain.analysis import (
    SPEED_BINS,
    TURN_BINS,
    WORST_K,
    WORST_LENGTH_S,
    Analysis,
    binned,
    summary_markdown,
)
from ckanio.storage.atomic import atomic_write_bytes
from ckanio.utils.arrays import evenly_spaced
from workbench.figures.colors import hex_color, model_color

LAYOUT = dict(template="plotly_white", height=380, margin=dict(l=60, r=20, t=50, b=50), font=dict(size=12),
              legend=dict(orientation="h", y=-0.22))


def _color(a: Analysis, model: str) -> str:
    return hex_color(model_color(a.models.index(model)))


def cdf_figure(a: Analysis) -> go.Figure:
    fig = go.Figure()
    for m in a.models:
        e = np.sort(a.windows.loc[a.windows["model"] == m, "error_m_s"].to_numpy())
        keep = evenly_spaced(len(e), 400)
        fig.add_trace(go.Scatter(x=e[keep], y=(keep + 1) / len(e), mode="lines", name=m,
                                 line=dict(color=_color(a, m))))
    fig.update_layout(title="Velocity error CDF (|v_pred - v_gt| per window)", xaxis_title="velocity error (m/s)",
                      yaxis_title="fraction of windows", **LAYOUT)
    return fig


def binned_figure(a: Analysis, column: str, bins: list[float], title: str, unit: str) -> go.Figure:
    b = binned(a.windows, column, bins)
    fig = go.Figure()
    for m in a.models:
        r = b[b["model"] == m]
        fig.add_trace(go.Bar(x=r["bin"], y=r["mean"], name=m, marker_color=_color(a, m),
                             customdata=r["count"], hovertemplate="%{x}: %{y:.3f} m/s (%{customdata} windows)"))
    counts = b.groupby("bin", sort=False)["count"].max()
    fig.update_xaxes(ticktext=[f"{k}<br>n={counts[k]}" for k in counts.index], tickvals=list(counts.index))
    fig.update_layout(title=f"Velocity error by {title} (windows per bin under the axis)", barmode="group",
                      xaxis_title=unit, yaxis_title="mean velocity error (m/s)", **LAYOUT)
    return fig


def category_figure(a: Analysis, column: str) -> go.Figure:
    g = a.windows.groupby([column, "model"])["error_m_s"].agg(["mean", "count"]).reset_index()
    fig = go.Figure()
    for m in a.models:
        r = g[g["model"] == m]
        fig.add_trace(go.Bar(x=r[column], y=r["mean"], name=m, marker_color=_color(a, m), customdata=r["count"],
                             hovertemplate="%{x}: %{y:.3f} m/s (%{customdata} windows)"))
    fig.update_layout(title=f"Velocity error by {column}", barmode="group", yaxis_title="mean velocity error (m/s)",
                      **LAYOUT)
    return fig


def split_figure(a: Analysis) -> go.Figure:
    """Per walk: the ATE the heading part alone and the scale part alone would cause."""
    fig = go.Figure()
    for m in a.models:
        r = a.walks[a.walks["model"] == m]
        fig.add_trace(go.Bar(x=r["walk"], y=r["ate_heading_m"], name=f"{m}: heading", marker_color=_color(a, m),
                             offsetgroup=m, hovertemplate="%{x}: heading part %{y:.2f} m"))
        fig.add_trace(go.Bar(x=r["walk"], y=-r["ate_scale_m"], name=f"{m}: scale", marker_color=_color(a, m),
                             marker_pattern_shape="/", offsetgroup=m, customdata=r["ate_scale_m"],
                             hovertemplate="%{x}: scale part %{customdata:.2f} m"))
    fig.add_hline(y=0, line_color="#444")
    fig.update_layout(title="Heading vs scale: ATE each part alone causes, per walk (up: heading, down, hatched: "
                            "scale)", barmode="relative", yaxis_title="ATE of the part (m)", **LAYOUT)
    return fig


def standing_figure(a: Analysis) -> go.Figure:
    g = a.walks.groupby("model", sort=False).agg(m_s=("false_motion_m_s", "mean"), metres=("false_motion_m", "sum"),
                                                 standing=("standing_s", "sum")).reindex(a.models)
    fig = go.Figure()
    fig.add_trace(go.Bar(x=list(g.index), y=g["metres"], marker_color=[_color(a, m) for m in g.index],
                         customdata=np.stack([g["m_s"], g["standing"]], axis=1), showlegend=False,
                         hovertemplate="%{x}: %{y:.2f} m over %{customdata[1]:.0f} s standing "
                                       "(mean %{customdata[0]:.3f} m/s)"))
    fig.update_layout(title=f"False motion while standing: metres travelled over {g['standing'].iloc[0]:.0f} s of "
                            "standing still (all walks)", yaxis_title="false motion (m)", **LAYOUT)
    return fig


def figures(a: Analysis) -> list[tuple[str, go.Figure]]:
    out = [("cdf", cdf_figure(a)),
           ("speed", binned_figure(a, "speed_m_s", SPEED_BINS, "ground-truth speed", "speed (m/s)")),
           ("turn", binned_figure(a, "turn_rate_deg_s", TURN_BINS, "turn rate", "turn rate of the direction of "
                                  "motion (deg/s)"))]
    for column in ("placement", "segment"):
        if column in a.windows:
            out.append((column, category_figure(a, column)))
    out += [("split", split_figure(a)), ("standing", standing_figure(a))]
    return out


def _worst_table(a: Analysis) -> str:
    rows = "".join(f"<tr><td style='color:{_color(a, r.model)}'>{html.escape(r.model)}</td><td>{html.escape(r.walk)}"
                   f"</td><td>{r.start_s:.1f}</td><td>{r.end_s:.1f}</td><td>{r.error_m_s:.3f}</td></tr>"
                   for r in a.worst.itertuples())
    return (f"<h2>The {WORST_K} worst {WORST_LENGTH_S:.0f}-s segments per model</h2><table class='worst'>"
            "<tr><th>model</th><th>walk</th><th>from (s)</th><th>to (s)</th><th>mean velocity error (m/s)</th></tr>"
            f"{rows}</table>")


def report_html(a: Analysis) -> str:
    parts = []
    for i, (name, fig) in enumerate(figures(a)):
        parts.append(f"<div class='fig' id='fig-{name}'>" +
                     fig.to_html(full_html=False, include_plotlyjs=(i == 0), div_id=f"plot-{name}") + "</div>")
    notes = "".join(f"<p class='note'>{html.escape(n)}</p>" for n in a.notes)
    return ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>Why it drifts</title><style>"
            "body{font-family:sans-serif;max-width:1200px;margin:20px auto;color:#222}"
            "table.worst{border-collapse:collapse;font-size:13px}table.worst td,table.worst th"
            "{border:1px solid #ccc;padding:3px 8px;text-align:right}.note{color:#666}</style></head><body>"
            f"<h1>Why it drifts</h1><p>{html.escape(', '.join(a.models))} on {a.walks['walk'].nunique()} test walks. "
            "Heading vs scale: ckanio/explain/drift.py (the velocity error split into the predicted speed with the true "
            "direction and the predicted direction with the true speed, each integrated alone).</p>"
            f"{notes}{_health_html(a)}{_frame_html(a)}{''.join(parts)}{_worst_table(a)}{_scale_html(a)}</body></html>")


def _scale_html(a: Analysis) -> str:
    """Per model and walk, what the ATE rewards (ckanio/eval/ate_scale.py): the path scaled about its start."""
    if "best_scale" not in a.walks:
        return ""
    rows = "".join(f"<tr><td style='color:{_color(a, r.model)}'>{html.escape(r.model)}</td><td>{html.escape(r.walk)}"
                   f"</td><td>{r.ate_yaw_m:.2f}</td><td>{r.ate_yaw_at_best_scale_m:.2f}</td><td>{r.best_scale:g}</td>"
                   f"<td>{r.true_direction_ate_m:.2f}</td><td>{r.true_direction_best_scale:g}</td>"
                   f"<td>{r.distance_rms_m:.1f}</td></tr>" for r in a.walks.dropna(subset=["best_scale"]).itertuples())
    return ("<h2 id='ate-scale'>What the ATE rewards: the path scaled by s about its start</h2><table class='worst'>"
            "<tr><th>model</th><th>walk</th><th>ATE after the best yaw (m)</th><th>at the best s (m)</th><th>s</th>"
            "<th>its speeds along the true direction (m)</th><th>s</th><th>distance walked so far, RMS error (m)</th>"
            f"</tr>{rows}</table><p class='note'>s = 0: standing still; 1: as scored. A best s under 1: the ATE rewards "
            "walking short on that walk, so a lower ATE there need not mean better speeds (ckanio/eval/ate_scale.py).</p>")


def _frame_html(a: Analysis) -> str:
    """Models in a frame (the canonical one, or the device's heading): its first axis against the walking direction."""
    if not a.frame:
        return ""
    rows = "".join(f"<tr><td>{html.escape(m)}</td><td>{f['mean_offset_deg']:+.1f}</td><td>{f['spread_deg']:.1f}</td>"
                   f"<td>{f['resultant']:.3f}</td><td>{f['n']}</td></tr>" for m, f in a.frame.items())
    return ("<h2>The model's frame (learned canonical, or the phone's heading under frame device) against the walking "
            "direction</h2><table><tr><th>model</th><th>mean offset "
            "(deg)</th><th>spread about it (deg)</th><th>resultant R</th><th>walking windows</th></tr>"
            f"{rows}</table><p>0 deg spread: the frame turns with the walk; about 81: unrelated.</p>")


def _health_html(a: Analysis) -> str:
    """The training-health verdicts of every model (ckanio/explain/health.py)."""
    items = "".join(f"<li><b>{html.escape(m)}</b>: {html.escape(v)}</li>" for m in a.models
                    for v in a.health.get(m, ["no record"]))
    return f"<h2>Training health</h2><ul class='health'>{items}</ul>"


def write_report(a: Analysis, out: Path) -> dict[str, Path]:
    out = Path(out)
    paths = {"html": out / "report.html", "md": out / "summary.md"}
    atomic_write_bytes(paths["html"], report_html(a).encode())
    atomic_write_bytes(paths["md"], summary_markdown(a).encode())
    return paths
