"""Learning curves of CKANIO and RoNIN ResNet on benchmark v2's synth-mixed column, to choose the
"standard" training preset by measurement.

Both train with the same budget (``--epochs`` x ``--windows`` windows, batch 128, Adam lr 1e-3,
validation on 2,000 fixed windows, no early stopping). The rule: a run of e epochs has levelled
off when its best validation loss improved by less than 5 % over the run's last quarter,
best(val[1 .. ceil(3e/4)]) -> best(val[1 .. e]) (the best so far, as training keeps it, so a noisy
epoch does not count as progress), and every longer run measured does too (a pause is not a
plateau). The standard preset takes the later of the two models' levelled-off e; a model that
does not level off within ``--epochs`` says so. Writes learning_curves.json, learning_curves.png (where Chromium is
installed; committed) and learning_curves.html (self-contained plotly, 5 MB: git-ignored, redrawn
by ``--analyse``).

    python benchmarks/learning_curves.py [--epochs 10] [--windows 10000]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys as _sys
import tempfile
import time
from pathlib import Path
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
from ckanio.engine.learning_curve import RULE, levelled_off, quarter_gain  # noqa: E402,F401  (the rule, stated once)


def main(epochs: int, windows: int, data_root: Path) -> dict:
    import torch

    from ckanio import (
        ExperimentConfig,
        TrainConfig,
        WindowConfig,
        run_experiment,
        write_dataset,
    )
    from ckanio.study.matrix import SYNTHETIC_BENCHMARK_V2

    torch.set_num_threads(2)
    mixed = SYNTHETIC_BENCHMARK_V2[0]
    t0 = time.perf_counter()
    root = write_dataset(data_root / mixed.name, mixed.n_sequences, mixed.seed, mixed.synth_config())
    res: dict = {"column": mixed.name, "walks": mixed.n_sequences, "epochs": epochs, "windows_per_epoch": windows,
                 "batch_size": 128, "lr": 1e-3, "val_windows": 2000, "rule": f"< {RULE:.0%} over the last quarter",
                 "generate_seconds": time.perf_counter() - t0, "models": {}}
    with tempfile.TemporaryDirectory(prefix="ckanio-curves-") as tmp:
        for model in ("ckanio", "ronin-resnet"):
            cfg = ExperimentConfig(data=f"ronin:{root}", model=model, windows=WindowConfig(),
                                   train=TrainConfig(epochs=epochs, windows_per_epoch=windows, batch_size=128, lr=1e-3,
                                                     val_windows=2000, patience=epochs + 1, compile="off"))
            t = time.perf_counter()
            summary = run_experiment(cfg, Path(tmp) / model, quiet=True)
            rows = list(csv.DictReader((Path(tmp) / model / "history.csv").open()))
            val = [float(r["val_loss"]) for r in rows]
            res["models"][model] = {"val_loss": val, "train_loss": [float(r["train_loss"]) for r in rows],
                                    "levelled_off_epoch": levelled_off(val), "seconds": time.perf_counter() - t,
                                    "ate_m": summary["mean"]["ate_m"]}
            print(f"{model:13s} val loss {' '.join(f'{v:.4f}' for v in val)}; levelled off at epoch "
                  f"{res['models'][model]['levelled_off_epoch']} ({res['models'][model]['seconds']:.0f} s)", flush=True)
    ends = [m["levelled_off_epoch"] for m in res["models"].values()]
    res["standard_epochs"] = None if None in ends else max(ends)
    (HERE / "learning_curves.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    figure(res)
    return res


def figure(res: dict) -> None:
    import plotly.graph_objects as go

    fig = go.Figure()
    for name, m in res["models"].items():
        x = list(range(1, len(m["val_loss"]) + 1))
        fig.add_trace(go.Scatter(x=x, y=m["val_loss"], mode="lines+markers", name=f"{name} validation"))
        fig.add_trace(go.Scatter(x=x, y=m["train_loss"], mode="lines", line=dict(dash="dot"), name=f"{name} training"))
        if m["levelled_off_epoch"]:
            fig.add_vline(x=m["levelled_off_epoch"], line_dash="dash", annotation_text=f"{name} levels off")
    fig.update_layout(title=f"{res['column']} (benchmark v2): {res['windows_per_epoch']:,} windows per epoch, "
                            f"batch {res['batch_size']}, lr {res['lr']:g}",
                      xaxis_title="epoch", yaxis_title="MSE of the window velocity (m/s)²", yaxis_type="log",
                      template="plotly_white", width=1000, height=560)
    html = HERE / "learning_curves.html"
    fig.write_html(html, include_plotlyjs=True)  # self-contained: no network needed to open it
    try:
        from workbench.browser import screenshot
        screenshot(html.as_uri(), HERE / "learning_curves.png", wait_s=3, width=1020, height=600)
    except Exception as e:  # no Chromium here: the HTML is the figure
        print(f"(no PNG: {e})")


def analyse(path: Path = HERE / "learning_curves.json") -> dict:
    """Apply the rule again to a measured learning_curves.json and redraw the figure."""
    res = json.loads(path.read_text())
    for m in res["models"].values():
        m["levelled_off_epoch"] = levelled_off(m["val_loss"])
        m["last_quarter_gain"] = quarter_gain(m["val_loss"], len(m["val_loss"]))
    ends = [m["levelled_off_epoch"] for m in res["models"].values()]
    res["standard_epochs"] = None if None in ends else max(ends)
    path.write_text(json.dumps(res, indent=2) + "\n")
    figure(res)
    return res


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--analyse", action="store_true", help="only apply the rule to learning_curves.json again")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--windows", type=int, default=10_000)
    p.add_argument("--data", type=Path, default=Path("sessions/_data/benchmark-v2"), help="where the walks are generated")
    a = p.parse_args()
    if a.analyse:
        r = analyse()
        print({k: (v["levelled_off_epoch"], round(v["last_quarter_gain"], 3)) for k, v in r["models"].items()},
              "standard epochs:", r["standard_epochs"])
    else:
        main(a.epochs, a.windows, a.data)
