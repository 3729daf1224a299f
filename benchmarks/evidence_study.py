"""The evidence study: CKANIO, its EKSA kernels, its w/o-EKSA ablation and RoNIN ResNet on benchmark v2
(synth-mixed and synth-unseen), 3 training seeds, the "standard" preset; every method against RoNIN
ResNet and against CKANIO with the paired hierarchical-bootstrap intervals of ckanio/study/stats.py.

    python benchmarks/evidence_study.py                 # run (resumable: the same command continues) + analyse
    python benchmarks/evidence_study.py --analyse-only  # only read the finished matrices again

Each seed is one ``workbench reproduce`` matrix (OUT/seed<k>/, the same split seed 0, so every method of
a column is scored on the same 10 or 12 test walks), run one after the other with 2 worker processes.
Writes evidence_study.json (every comparison, the learning-curve rule per cell, attention entropy, wall
time), evidence_study.md (the README's tables), evidence_curves.png (committed) and evidence_curves.html
(self-contained plotly, git-ignored).
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from learning_curves import RULE, levelled_off, quarter_gain  # noqa: E402  (the same rule, stated once)

METHODS = ["ronin-resnet", "ckanio", "ckanio-essa", "ckanio-taylor", "ckanio-noeksa"]
COLUMNS = ["synth-mixed", "synth-unseen"]
TARGET_HALF_WIDTH = 0.10


def run(out: Path, seeds: list[int], methods: list[str], jobs: int) -> None:
    for s in seeds:
        cmd = [sys.executable, "-m", "workbench", "reproduce", str(out / f"seed{s}"), "--benchmark", "v2", "--preset",
               "standard", "--seed", str(s), "--methods", *methods, "--no-gravity-column", "--jobs", str(jobs)]
        print("+", " ".join(cmd[1:]), flush=True)
        subprocess.run(cmd, cwd=ROOT, check=True)


def _cells(out: Path, seeds: list[int]):
    for s in seeds:
        for metrics in sorted((out / f"seed{s}").glob("*/*/metrics.json")):
            yield s, metrics.parent.parent.name, metrics.parent.name, metrics.parent


def curves(out: Path, seeds: list[int]) -> dict:
    """Per (column, method): every seed's validation curve, whether it levelled off by the rule, seconds."""
    res: dict = {}
    for s, column, method, cell in _cells(out, seeds):
        rows = list(csv.DictReader((cell / "history.csv").open()))
        val = [float(r["val_loss"]) for r in rows]
        m = json.loads((cell / "metrics.json").read_text())
        entry = res.setdefault(column, {}).setdefault(method, {"seeds": {}})
        entry["seeds"][s] = {"val_loss": val, "lr": [float(r["lr"]) for r in rows],
                             "train_seconds": sum(float(r["seconds"]) for r in rows),
                             "last_quarter_gain": quarter_gain(val, len(val)),
                             "levelled_off_epoch": levelled_off(val), "ate_m": m["mean"]["ate_m"],
                             "eksa": m.get("eksa")}
    for column in res.values():
        for entry in column.values():
            seeds_ = entry["seeds"].values()
            entry["levelled_off"] = sum(1 for v in seeds_ if v["last_quarter_gain"] < RULE)
            entry["n_seeds"] = len(entry["seeds"])
            ent = [v["eksa"]["entropy_mean"] for v in seeds_ if v.get("eksa")]
            entry["attention_entropy"] = statistics.mean(ent) if ent else None
    return res


def analyse(out: Path, seeds: list[int]) -> dict:
    from ckanio.study.comparison import collect, compare

    paths = [out / f"seed{s}" for s in seeds if (out / f"seed{s}" / "matrix.json").is_file()]
    res = {"out": str(out), "seeds": seeds, "preset": "standard", "rule": f"< {RULE:.0%} over the last quarter",
           "comparisons": {b: compare(paths, baseline=b) for b in ("ronin-resnet", "ckanio")
                           if b in {m for m, _ in collect(paths)}},
           "curves": curves(out, seeds)}
    timing = []
    for p in paths:
        t = json.loads((p / "timing.json").read_text())["invocations"] if (p / "timing.json").is_file() else []
        timing += t
    res["wall_seconds"] = sum(t["wall_seconds"] for t in timing)
    res["cell_train_seconds"] = sum(v["train_seconds"] for c in res["curves"].values() for m in c.values()
                                    for v in m["seeds"].values())
    key = next((r for r in res["comparisons"]["ronin-resnet"]
                if r["method"] == "ckanio" and r["column"] == "synth-mixed" and r["metric"] == "ate_m"), None)
    if key:
        hw = key["half_width"]
        factor = (hw / TARGET_HALF_WIDTH) ** 2
        res["ckanio_vs_resnet_mixed_ate"] = {"half_width": hw, "target": TARGET_HALF_WIDTH, "met": hw <= TARGET_HALF_WIDTH,
                                             "n_walks": key["n_walks"], "n_seeds": key["n_seeds"],
                                             "walks_needed_estimate": int(round(key["n_walks"] * factor)),
                                             "seeds_needed_estimate": int(round(key["n_seeds"] * factor))}
    (HERE / "evidence_study.json").write_text(json.dumps(res, indent=2) + "\n")
    (HERE / "evidence_study.md").write_text(markdown(res))
    figure(res)
    return res


def _display(m: str) -> str:
    from ckanio.models.registry import display_name
    return display_name(m)


def markdown(res: dict) -> str:
    lines = []
    for base in res["comparisons"]:
        lines += [f"**Against {_display(base)}** (ratio of mean error, method / {_display(base)}; 95 % paired "
                  "hierarchical bootstrap CI; < 1: lower error; verdict only where the CI excludes 1)", "",
                  "| method | column | ATE ratio [95 % CI] | | RTE ratio [95 % CI] | | walks x seeds |",
                  "|---|---|---|---|---|---|---|"]
        rows: dict = {}
        for r in res["comparisons"][base]:
            rows.setdefault((r["method"], r["column"]), {})[r["metric"]] = r
        for (method, column), d in sorted(rows.items(), key=lambda kv: (METHODS.index(kv[0][0]) if kv[0][0] in METHODS
                                                                          else 99, kv[0][1])):
            if method == base:
                continue
            a, t = d["ate_m"], d["rte_m"]
            lines.append(f"| {_display(method)} | {column} | {a['ratio']:.3f} [{a['ci_low']:.3f}, {a['ci_high']:.3f}] | "
                         f"{a['verdict']} | {t['ratio']:.3f} [{t['ci_low']:.3f}, {t['ci_high']:.3f}] | {t['verdict']} | "
                         f"{a['n_walks']} x {a['n_seeds']} |")
        lines.append("")
    lines += ["**Means, learning curves, attention** (per column: mean ATE over seeds and walks; seeds whose best "
              f"validation loss improved by {res['rule']}; trained models' EKSA row entropy, 1 = uniform)", "",
              "| method | column | mean ATE (m) | levelled off | attention entropy | train s / cell |", "|---|---|---|---|---|---|"]
    for column, methods in res["curves"].items():
        for method in sorted(methods, key=lambda m: METHODS.index(m) if m in METHODS else 99):
            e = methods[method]
            ate = statistics.mean(v["ate_m"] for v in e["seeds"].values())
            sec = statistics.mean(v["train_seconds"] for v in e["seeds"].values())
            ent = "-" if e["attention_entropy"] is None else f"{e['attention_entropy']:.4f}"
            lines.append(f"| {_display(method)} | {column} | {ate:.2f} | {e['levelled_off']}/{e['n_seeds']} | {ent} | "
                         f"{sec:.0f} |")
    return "\n".join(lines) + "\n"


def figure(res: dict) -> None:
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    from workbench.figures.colors import hex_color, model_color

    cols = list(res["curves"])
    fig = make_subplots(rows=1, cols=len(cols), subplot_titles=cols, shared_yaxes=True)
    for i, column in enumerate(cols, 1):
        for method, e in res["curves"][column].items():
            for k, (s, v) in enumerate(sorted(e["seeds"].items())):
                fig.add_trace(go.Scatter(x=list(range(1, len(v["val_loss"]) + 1)), y=v["val_loss"], mode="lines",
                                         line=dict(color=hex_color(model_color(METHODS.index(method) if method in METHODS else 8)), width=1.5), legendgroup=method,
                                         name=_display(method), showlegend=(i == 1 and k == 0),
                                         hovertemplate=f"{method} seed {s}<br>epoch %{{x}}: %{{y:.4f}}<extra></extra>"),
                              row=1, col=i)
    fig.update_yaxes(type="log", title_text="validation MSE (m/s)²", row=1, col=1)
    fig.update_xaxes(title_text="epoch")
    fig.update_layout(title="Evidence study: validation loss per epoch (standard preset: 12 x 7,500 windows, cosine "
                            "lr 1e-3 -> 1e-5; one line per seed)", template="plotly_white", width=1200, height=520)
    html = HERE / "evidence_curves.html"
    fig.write_html(html, include_plotlyjs=True)
    try:
        from workbench.browser import screenshot
        screenshot(html.as_uri(), HERE / "evidence_curves.png", wait_s=3, width=1220, height=560)
    except Exception as e:  # no Chromium here: the HTML is the figure
        print(f"(no PNG: {e})")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=ROOT / "sessions" / "evidence-v2")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--methods", nargs="+", default=METHODS)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--analyse-only", action="store_true")
    a = p.parse_args()
    if not a.analyse_only:
        run(a.out, a.seeds, a.methods, a.jobs)
    r = analyse(a.out, a.seeds)
    print((HERE / "evidence_study.md").read_text())
    print(f"wall {r['wall_seconds'] / 60:.1f} min; summed cell training {r['cell_train_seconds'] / 60:.1f} min")
