"""The drift analysis of one or more runs scored on the same test walks (``workbench analyze``):
per window, the error parts (ckanio/explain/drift.py) beside the motion context (ckanio/explain/motion_context.py);
per walk, the heading/scale split and false motion while standing; per model, the worst segments.

    runs_of(paths)   run folders, or a matrix column folder (DIR/<column>/ holding one run per method)
    analyze(runs) -> Analysis(windows: DataFrame, walks: DataFrame, worst: DataFrame, models, notes)
    summary_markdown(analysis) -> str

All models must have been scored on the same test walks (same data spec and walk names): anything
else is refused with one line. Reading only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ckanio.data.windows import WindowConfig
from ckanio.eval.ate_scale import scale_summary
from ckanio.explain.drift import STATIONARY_M_S, decompose, worst_segments
from ckanio.explain.motion_context import walk_info, window_context
from ckanio.storage.run_folder import (
    CONFIG,
    METRICS_CSV,
    PREDICTIONS,
    evaluation_dir,
    read_config,
    read_json,
    read_metrics,
    read_predictions,
    run_data,
    scored_data_identity,
)
from ckanio.utils.errors import DataError, RunError, UsageError

SPEED_BINS = [0.1, 0.5, 0.8, 1.1, 1.4, 1.7, 2.0, 3.0]
TURN_BINS = [0, 5, 15, 30, 60, 120, 1000]
WORST_K, WORST_LENGTH_S = 10, 10.0


@dataclass
class Analysis:
    models: list[str]                       # labels, in the order given (the colour order)
    windows: pd.DataFrame                   # one row per (model, walk, window)
    walks: pd.DataFrame                     # one row per (model, walk)
    worst: pd.DataFrame                     # WORST_K rows per model
    notes: list[str] = field(default_factory=list)
    health: dict[str, list[str]] = field(default_factory=dict)  # model label -> training-health verdicts
    frame: dict[str, dict] = field(default_factory=dict)  # model label -> canonical frame vs walking direction


def _is_run(p: Path) -> bool:
    return (p / CONFIG).is_file() and (p / PREDICTIONS).is_file()


def runs_of(paths: list[Path]) -> list[Path]:
    """Expand a matrix column folder into its runs; every path must be a finished run otherwise."""
    out = []
    for p in map(Path, paths):
        if not p.exists():
            raise RunError(p, "does not exist")
        if _is_run(p):
            out.append(p)
            continue
        inner = sorted(q for q in p.iterdir() if q.is_dir() and _is_run(q)) if p.is_dir() else []
        if not inner:
            raise RunError(p, "is neither a finished run folder (config.json + predictions.h5) nor a matrix column "
                              "folder holding runs")
        out += inner
    if not out:
        raise UsageError("no runs given")
    return out


def _label(run: Path, config: dict, seen: set[str]) -> str:
    name = config["model"]["name"]
    label = name if name not in seen else f"{name} ({run.name})"
    seen.add(label)
    return label


def analyze(runs: list[Path], stationary_m_s: float = STATIONARY_M_S, evaluation: str | None = None) -> Analysis:
    """The drift analysis of runs scored on the same walks: each run's own evaluation (the one training wrote) or,
    with ``evaluation``, every run's RUN/evaluations/<evaluation>/ (``workbench eval``)."""
    runs = [Path(r) for r in runs]
    loaded, seen, first, backends = [], set(), None, {}
    for run in runs:
        config = read_config(run)
        source = evaluation_dir(run, evaluation)
        preds = read_predictions(source)
        if not (source / METRICS_CSV).is_file():
            raise RunError(run, "has no metrics.csv (not evaluated)")
        if evaluation:
            backends[run] = str(read_json(source / "metrics.json").get("backend", "torch"))
        key = (scored_data_identity(run, config, source), sorted(preds))  # the dataset identity `compare` uses
        if first is None:
            first = (run, key)
        elif key != first[1]:
            raise UsageError(f"{run} was scored on other test walks than {first[0]} (data or split differ); "
                             "analyze compares models on the same walks only")
        loaded.append((run, config, preds, {r["sequence"]: r for r in read_metrics(source)}))
    from ckanio.explain.health import read_health, verdicts
    from ckanio.study.comparison import check_backends
    check_backends(backends)  # int8 beside exact backends: one line
    windows, walks, worst, notes, health, frame_vs_walk = [], [], [], [], {}, {}
    if evaluation:
        notes.append(f"scores from each run's evaluations/{evaluation}/ (`workbench eval`; backend "
                     f"{', '.join(sorted(set(backends.values())))}), not the evaluation training wrote")
    info_cache: dict[str, dict | None] = {}
    models = []
    missing_data = []
    for run, config, preds, metrics in loaded:
        try:
            spec = run_data(run, config)
        except DataError as e:
            spec = None
            missing_data.append(str(e))
        label = _label(run, config, seen)
        models.append(label)
        health[label] = verdicts(read_health(run))
        if all("frame_heading" in p for p in preds.values()):  # a model in the canonical frame
            from ckanio.explain.frame_heading import heading_offsets, offset_summary
            frame_vs_walk[label] = offset_summary(np.concatenate([heading_offsets(p["v_gt"], p["frame_heading"], stationary_m_s)
                                                          for p in preds.values()]))
        model_windows = []
        window = int(config.get("windows", {}).get("window", WindowConfig().window))
        for walk, p in preds.items():
            if walk not in info_cache:
                info_cache[walk] = walk_info(spec, walk) if spec else None
            d = decompose(p["t_window"], p["v_gt"], p["v_pred"], stationary_m_s)
            ctx = window_context(p["t_window"], p["v_gt"], info_cache[walk])
            err = np.linalg.norm(d.error, axis=1)
            frame = pd.DataFrame({"model": label, "walk": walk, "t": d.t, "error_m_s": err,
                                  "speed_error_m_s": d.speed_error, "heading_error_deg": d.heading_error_deg,
                                  "e_scale_m_s": np.linalg.norm(d.e_scale, axis=1),
                                  "e_heading_m_s": np.linalg.norm(d.e_heading, axis=1),
                                  "p_scale_m": np.linalg.norm(d.p_scale, axis=1),
                                  "p_heading_m": np.linalg.norm(d.p_heading, axis=1), **ctx})
            model_windows.append(frame)
            walks.append({"model": label, "walk": walk, "ate_m": metrics.get(walk, {}).get("ate_m", np.nan),
                          **d.summary(), **scale_summary(p, window)})
            for start, end, mean in worst_segments(d.t, err, WORST_LENGTH_S, WORST_K):
                worst.append({"model": label, "walk": walk, "start_s": start, "end_s": end, "error_m_s": mean})
        windows += model_windows
    worst_df = pd.DataFrame(worst, columns=["model", "walk", "start_s", "end_s", "error_m_s"])
    worst_df = (worst_df.sort_values(["model", "error_m_s"], ascending=[True, False]).groupby("model", sort=False)
                .head(WORST_K).reset_index(drop=True))
    table = pd.concat(windows, ignore_index=True)
    if missing_data:
        notes.append(f"the walks' data was not found ({missing_data[0]}): no placement or segment labels, context "
                     "from the ground truth in predictions.h5 only")
    elif "placement" not in table:
        notes.append("no placement or segment labels: not synthetic walks, or generated before they were stored "
                     "(context from the ground truth only)")
    return Analysis(models, table, pd.DataFrame(walks), worst_df, notes, health, frame_vs_walk)


def binned(table: pd.DataFrame, column: str, bins: list[float]) -> pd.DataFrame:
    """Mean velocity error and window count per model and bin of ``column``."""
    t = table.dropna(subset=[column])
    cut = pd.cut(t[column], bins, right=False)
    g = t.groupby(["model", cut], observed=False, sort=True)["error_m_s"]  # bins in their numeric order
    out = g.agg(["mean", "count"]).reset_index()
    out["bin"] = out[column].astype(str)
    return out


def summary_markdown(a: Analysis) -> str:
    w = a.walks
    lines = ["# Why it drifts", "", f"Models: {', '.join(a.models)}; test walks: {w['walk'].nunique()}.", "",
             "| model | mean ATE (m) | heading share | scale share | heading RMS (deg) | speed error (m/s) | "
             "false motion standing (m/s) | false metres |", "|---|---|---|---|---|---|---|---|"]
    for m in a.models:
        r = w[w["model"] == m]
        lines.append(f"| {m} | {r['ate_m'].mean():.2f} | {r['share_heading'].mean():.0%} | {r['share_scale'].mean():.0%} "
                     f"| {r['heading_error_rms_deg'].mean():.1f} | {r['speed_error_mean_m_s'].mean():+.3f} | "
                     f"{r['false_motion_m_s'].mean():.3f} | {r['false_motion_m'].sum():.1f} |")
    lines += ["", "Shares: ATE of the heading part alone / (that + ATE of the scale part alone), per walk, then "
                  "averaged (ckanio/explain/drift.py). ATE here: RoNIN element-wise (metrics.csv); the parts' ATEs: Euclidean RMS.",
              "", "## Velocity error by speed (m/s; mean error, windows)", ""]
    for column, bins, title in (("speed_m_s", SPEED_BINS, "speed"), ("turn_rate_deg_s", TURN_BINS, "turn rate (deg/s)")):
        b = binned(a.windows, column, bins)
        if title != "speed":
            lines += ["", f"## Velocity error by {title}", ""]
        pivot = b.pivot(index="bin", columns="model", values="mean").reindex(columns=a.models)
        counts = b.groupby("bin", sort=False)["count"].max()
        lines.append("| bin | " + " | ".join(a.models) + " | windows |")
        lines.append("|---" * (len(a.models) + 2) + "|")
        for idx in b["bin"].drop_duplicates():
            lines.append(f"| {idx} | " + " | ".join(f"{pivot.loc[idx, m]:.3f}" for m in a.models) +
                         f" | {counts[idx]} |")
    for column in ("placement", "segment"):
        if column in a.windows:
            g = a.windows.groupby([column, "model"])["error_m_s"].mean().unstack().reindex(columns=a.models)
            lines += ["", f"## Velocity error by {column}", "", "| " + column + " | " + " | ".join(a.models) + " |",
                      "|---" * (len(a.models) + 1) + "|"]
            for k, row in g.iterrows():
                lines.append(f"| {k} | " + " | ".join(f"{row[m]:.3f}" for m in a.models) + " |")
    lines += ["", f"## The {WORST_K} worst {WORST_LENGTH_S:.0f}-s segments per model (mean velocity error)", "",
              "| model | walk | from (s) | to (s) | error (m/s) |", "|---|---|---|---|---|"]
    for r in a.worst.itertuples():
        lines.append(f"| {r.model} | {r.walk} | {r.start_s:.1f} | {r.end_s:.1f} | {r.error_m_s:.3f} |")
    if "best_scale" in w:
        lines += ["", "## What the ATE rewards (ckanio/eval/ate_scale.py)", "",
                  "| model | walk | ATE after the best yaw (m) | at the best scale s (m) | s | its speeds along the true "
                  "direction (m) | s | distance walked so far, RMS error (m) |", "|---|---|---|---|---|---|---|---|"]
        for r in w.dropna(subset=["best_scale"]).itertuples():
            lines.append(f"| {r.model} | {r.walk} | {r.ate_yaw_m:.2f} | {r.ate_yaw_at_best_scale_m:.2f} | "
                         f"{r.best_scale:g} | {r.true_direction_ate_m:.2f} | {r.true_direction_best_scale:g} | "
                         f"{r.distance_rms_m:.1f} |")
        lines += ["", "The path scaled by s about its start (0: standing still; 1: as scored): a best s under 1 says the "
                      "ATE rewards walking short on that walk, so a lower ATE there need not mean better speeds. "
                      "Along the true direction: the model's speeds walked along the true walking direction (its "
                      "heading taken out)."]
    lines += ["", "## Training health (RUN/health.h5; ckanio/explain/health.py)", ""]
    for m in a.models:
        lines += [f"- **{m}**: {v}" for v in a.health.get(m, ["no record"])]
    if a.frame:
        lines += ["", "## The canonical frame against the walking direction (or the phone's heading under frame device; "
                  "ckanio/explain/frame_heading.py)", "",
                  "| model | mean offset (deg) | spread about it (deg) | resultant R | walking windows |",
                  "|---|---|---|---|---|"]
        lines += [f"| {m} | {f['mean_offset_deg']:+.1f} | {f['spread_deg']:.1f} | {f['resultant']:.3f} | {f['n']} |"
                  for m, f in a.frame.items()]
        lines += ["", "Offset: the frame's first axis minus the true walking direction, circular mean; spread: the "
                      "angular deviation about it (0: the frame turns with the walk; about 81: unrelated)."]
    lines += [""] + [f"Note: {n}" for n in a.notes]
    return "\n".join(lines) + "\n"
