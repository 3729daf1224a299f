"""Metrics of a run as pandas tables, for the terminal and for other tools."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ckanio.storage.run_folder import METRICS_JSON, read_json, read_metrics

COLUMNS = ["ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m", "path_length_m", "duration_s"]


def metrics_frame(run: Path) -> pd.DataFrame:
    """One row per test sequence plus a 'mean' row; columns as in metrics.csv."""
    df = pd.DataFrame(read_metrics(Path(run))).set_index("sequence")
    cols = [c for c in COLUMNS if c in df.columns]
    df = df[cols]
    df.loc["mean"] = df.mean(numeric_only=True)
    return df


def baselines_frame(run: Path) -> pd.DataFrame:
    """The model's mean metrics next to the trivial baselines of metrics.json."""
    summary = read_json(Path(run) / "metrics.json")
    rows = {summary.get("model", "model"): summary["mean"], **summary.get("baselines", {})}
    cols = ["ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m"]
    return pd.DataFrame(rows).T[cols]


def format_run(run: Path) -> str:
    """The text the CLI prints after training or evaluation."""
    with pd.option_context("display.float_format", "{:.3f}".format, "display.width", 120):
        per_seq = metrics_frame(run).to_string()
        base = baselines_frame(run).to_string()
    text = (f"Test sequences of {run} (ate_m/rte_m: RoNIN element-wise RMSE; *_euclid_m: Euclidean; pde: m/m)\n"
            f"{per_seq}\n\nAgainst trivial baselines (means over test sequences)\n{base}")
    eksa = read_json(Path(run) / METRICS_JSON).get("eksa")
    if eksa:
        text += (f"\n\nEKSA ({eksa['kernel']}) over {eksa['windows']} test windows: {eksa['label']}; "
                 f"distance to uniform {eksa['tv_mean']:.2e} (0 = uniform)")
    return text
