"""The study to convergence (issue 29): benchmark v3 (generator v2; synth-mixed and synth-unseen, 50 test walks each)
with CKANIO, CKANIO w/o EKSA, RoNIN ResNet, TLIO, IMUNet and PDR's closed form, every method fed alike (input
standardised from the training split) and tuned alike (``--tune-lr``: per column and method on seed 0, ranked by
ckanio/study/tuning.py: tuning runs are true prefixes of the cell, LRs within --tune-tie of the best tie and go to
the smaller one, a diverged LR loses; every seed uses seed 0's LRs through ``--tune-from``); every cell trains until
the learning-curve rule (ckanio/engine/learning_curve.py: the best validation loss improved by < 5 % over the run's
last quarter) says it has levelled off, from 8 epochs on, with a cap of 10 epochs of 3,000 windows (235 steps of
128), validated on 1,000 fixed windows: sized to the 2-core budget of at most 3 h from the training speed measured
first (about 75 windows/s per worker with 2 workers). The LR halves after 2 epochs without a better validation loss
(RoNIN's plateau schedule). Then every synth-mixed model is scored on the four real OxIOD handheld walks (first in the tables).

    python benchmarks/study_converged.py [--out sessions/_study_converged] [--seeds 0 1 2] [--jobs 2]
    python benchmarks/study_converged.py --analyse-only

Resumable: the same command continues every matrix and skips the real-walk scores already written. Writes
benchmarks/study_converged.json (settings, tuned LRs, every comparison, per cell its curve, where it stopped and
whether the rule says it levelled off, wall time, the machine) and benchmarks/study_converged.md (the README's
tables: real walks first). Intervals: ckanio/study/stats.py's t interval of the crossed design (walks x seeds); a
difference inside its interval is a tie.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import sys as _sys
import time
from pathlib import Path
from pathlib import Path as _Path

_sys.path.insert(0, str(_Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

METHODS = ["ckanio", "ckanio-noeksa", "ronin-resnet", "tlio", "imunet", "pdr"]
GRID = ["3e-4", "1e-3", "3e-3"]
CAP_EPOCHS, WINDOWS, MIN_EPOCHS = 10, 3000, 8
BUDGET = ["--preset", "standard", "--epochs", str(CAP_EPOCHS), "--windows-per-epoch", str(WINDOWS), "--batch-size", "128",
          "--val-windows", "1000",
          "--lr-schedule", "plateau", "--lr-patience", "2", "--patience", "4", "--stop-levelled", "0.05",
          "--stop-min-epochs", str(MIN_EPOCHS), "--tune-epochs", "3", "--original-protocols"]
"""``--original-protocols``: TLIO trains with its own Gaussian NLL (the registry's original protocol, from the first
epoch: no MSE warm-up, ``nll_warmup_epochs`` 0); under MSE it is RoNIN ResNet's network with RoNIN ResNet's loss, the
same configuration (identical numbers). No other method of the study has an original protocol of its own."""
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"


def reproduce(out: Path, seed: int, jobs: int, tune_from: Path | None, methods: list[str] = METHODS,
              extra: tuple[str, ...] = ()) -> None:
    """One seed's matrix of the study (``methods``; ``extra``: flags after the budget, e.g. --no-augment-yaw)."""
    cmd = [sys.executable, "-m", "workbench", "reproduce", str(out / f"seed{seed}"), "--benchmark", "v3",
           "--methods", *methods, "--no-gravity-column", "--seed", str(seed), "--jobs", str(jobs), *BUDGET,
           "--input-treatment", "standardised", "--tune-lr", *GRID, *extra]
    if tune_from is not None:
        cmd += ["--tune-from", str(tune_from)]
    print("+", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def score_real(out: Path, seeds: list[int], methods: list[str] = METHODS) -> None:
    """Every synth-mixed cell on the real walks (`workbench infer`: a run-like folder with metrics.csv), into
    out/real/seed{s}/{method}."""
    if not REAL.is_dir():
        print(f"no real walks at {REAL}: the real-walk column is skipped", flush=True)
        return
    for s in seeds:
        for m in methods:
            run, dest = out / f"seed{s}" / "synth-mixed" / m, out / "real" / f"seed{s}" / m
            if (dest / "metrics.csv").is_file() or not (run / "metrics.json").is_file():
                continue
            cmd = [sys.executable, "-m", "workbench", "infer", str(run), "--data", f"oxiod:{REAL}", "--out", str(dest)]
            print("+", " ".join(cmd[1:]), flush=True)
            subprocess.run(cmd, cwd=ROOT, check=True)


def learning_curves(out: Path, seeds: list[int]) -> dict:
    """Per column and method, every seed's validation curve, the epoch it stopped at, and the rule's verdict."""
    import csv

    from ckanio.engine.learning_curve import has_levelled, levelled_off, quarter_gain
    res: dict = {}
    for s in seeds:
        for metrics in sorted((out / f"seed{s}").glob("*/*/metrics.json")):
            cell = metrics.parent
            rows = list(csv.DictReader((cell / "history.csv").open()))
            val = [float(r["val_loss"]) for r in rows]
            entry = res.setdefault(cell.parent.name, {}).setdefault(cell.name, {"seeds": {}})
            entry["seeds"][str(s)] = {
                "val_loss": val, "lr": [float(r["lr"]) for r in rows], "epochs": len(val),
                "train_seconds": sum(float(r["seconds"]) for r in rows), "best_val": min(val),
                "last_quarter_gain": quarter_gain(val, len(val)) if val else None,
                "levelled": has_levelled(val),
                "levelled_off_epoch": levelled_off(val), "ate_m": json.loads(metrics.read_text())["mean"]["ate_m"]}
    for column in res.values():
        for entry in column.values():
            v = entry["seeds"].values()
            entry["levelled"] = sum(1 for x in v if x["levelled"])
            entry["n_seeds"] = len(entry["seeds"])
            entry["mean_best_val"] = sum(x["best_val"] for x in v) / len(entry["seeds"])
    return res


def analyse(out: Path, seeds: list[int], wall_s: float | None) -> dict:
    from ckanio.study.comparison import compare
    matrices = [out / f"seed{s}" for s in seeds if (out / f"seed{s}" / "matrix.json").is_file()]
    real_runs = sorted((out / "real").glob("seed*/*/metrics.csv")) if (out / "real").is_dir() else []
    res: dict = {"out": str(out), "seeds": seeds, "methods": METHODS, "grid": GRID, "budget": BUDGET,
                 "date": time.strftime("%Y-%m-%d"), "comparisons": {}, "real": {}}
    m0 = json.loads((matrices[0] / "matrix.json").read_text()) if matrices else {}
    res["tuned_lr"], res["tuning"] = m0.get("tuned_lr"), m0.get("tuning")
    for base in ("ronin-resnet", "ckanio"):
        if real_runs:
            res["real"][base] = compare([p.parent for p in real_runs], baseline=base,
                                        metrics=("ate_yaw_aligned_m", "ate_m"))
        if matrices:
            res["comparisons"][base] = compare(matrices, baseline=base)
    res["real_walks"] = real_walk_table(real_runs)
    try:
        res["curves"] = learning_curves(out, seeds)
    except Exception as e:  # noqa: BLE001 - the curves are a report, not the study
        res["curves"] = {"error": str(e)}
    timing = []
    for p in matrices:
        t = p / "timing.json"
        timing += json.loads(t.read_text())["invocations"] if t.is_file() else []
    res["matrix_wall_seconds"] = sum(t["wall_seconds"] for t in timing)
    if wall_s is not None:
        res["study_wall_seconds"] = wall_s
    (HERE / "study_converged.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    (HERE / "study_converged.md").write_text(markdown(res))
    print(markdown(res))
    return res


def real_walk_table(real_runs: list[Path]) -> dict:
    """Per method and real walk, the mean over seeds of the path ratio and the yaw-aligned ATE (m), and the seeds."""
    import csv
    acc: dict = {}
    for f in real_runs:  # out/real/seed{s}/{method}/metrics.csv
        method = f.parent.name
        for row in csv.DictReader(f.open()):
            e = acc.setdefault(method, {}).setdefault(row["sequence"], {"path_ratio": [], "ate_yaw_aligned_m": []})
            for k in e:
                e[k].append(float(row[k]))
    return {m: {w: {k: sum(v) / len(v) for k, v in e.items()} | {"seeds": len(e["path_ratio"])} for w, e in walks.items()}
            for m, walks in acc.items()}


def _row(r: dict) -> str:
    return (f"| {r['method']} | {r['column']} | {r['metric']} | {r['ratio']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}] "
            f"| {r['verdict']} | {r['n_walks']} x {r['n_seeds']} |")


def markdown(res: dict) -> str:
    lines = []
    head = "| method | column | metric | ratio [95 % CI] | verdict | walks x seeds |\n| --- | --- | --- | --- | --- | --- |"
    for title, block in (("Real OxIOD walks (models trained on synth-mixed)", res["real"]),
                         ("Benchmark v3 (synthetic)", res["comparisons"])):
        for base, rows in block.items():
            lines += [f"**{title}, against {base}** (ratio of mean error; < 1: lower error than {base})", "", head]
            lines += [_row(r) for r in rows if r["method"] != base]
            lines.append("")
    walks = sorted({w for by in res.get("real_walks", {}).values() for w in by})
    if walks:
        lines += ["**Real OxIOD walks, per walk** (path ratio / yaw-aligned ATE in m, mean over seeds)", "",
                  "| method | " + " | ".join(walks) + " |", "| --- |" + " --- |" * len(walks)]
        for m in METHODS:
            by = res["real_walks"].get(m, {})
            lines.append(f"| {m} | " + " | ".join(f"{by[w]['path_ratio']:.2f} / {by[w]['ate_yaw_aligned_m']:.1f}"
                                                   if w in by else "-" for w in walks) + " |")
        lines.append("")
    curves = res.get("curves") or {}
    if curves and "error" not in curves:
        lines += ["**Learning curves** (each cell stopped when the rule said it levelled off, or at the cap of "
                  f"{CAP_EPOCHS} epochs of {WINDOWS:,} windows)", "",
                  "| column | method | best val loss, seeds | / RoNIN ResNet's | epochs trained | levelled off | "
                  "train s per seed |", "| --- | --- | --- | ---: | --- | --- | ---: |"]
        for col, by in curves.items():
            ref = by.get("ronin-resnet", {}).get("mean_best_val")
            for m, e in by.items():
                sd = [e["seeds"][k] for k in sorted(e["seeds"])]
                ratio = f"{e['mean_best_val'] / ref:.2f}x" if ref else "-"
                best = " / ".join(f"{x['best_val']:.3f}" for x in sd)
                lines.append(f"| {col} | {m} | {best} | {ratio} | "
                             f"{' / '.join(str(x['epochs']) for x in sd)} | {e['levelled']} of {e['n_seeds']} | "
                             f"{sum(x['train_seconds'] for x in sd) / len(sd):.0f} |")
        lines.append("")
    if res.get("tuned_lr"):
        lines.append("Tuned learning rates (seed 0, ranked by ckanio/study/tuning.py over " + ", ".join(res["grid"]) + "): " + "; ".join(
            f"{col}: " + ", ".join(f"{m} {lr:g}" for m, lr in by.items()) for col, by in res["tuned_lr"].items()))
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "sessions" / "_study_converged")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--analyse-only", action="store_true")
    args = p.parse_args()
    t0 = time.monotonic()
    if not args.analyse_only:
        for s in args.seeds:
            reproduce(args.out, s, args.jobs, None if s == args.seeds[0] else args.out / f"seed{args.seeds[0]}")
        score_real(args.out, args.seeds)
    analyse(args.out, args.seeds, None if args.analyse_only else time.monotonic() - t0)


if __name__ == "__main__":
    main()
