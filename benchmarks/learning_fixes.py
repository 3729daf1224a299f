"""CKANIO that learns: every working form alone, then their combination, beside the faithful form and RoNIN ResNet,
at the study's cell budget, on both benchmark-v3 columns (train/validation walks only; the test walks are never
read).

    python benchmarks/learning_fixes.py [--out sessions/_learning_fixes] [--seeds 0 1 2] [--jobs 2]
    python benchmarks/learning_fixes.py --analyse-only

The budget is the study cell's (4 x 6,000 windows at batch 128, cosine decay to lr/100, 2,000 validation windows),
validated every 3,000 windows: 8 epochs x 3,000 windows, 24 steps each, 192 steps in all (the cell: 4 x 47 = 188).
Every variant trains at lr 1e-3 (RoNIN ResNet's tuned LR on both v3 columns; the issue's table). Three phases, sized
for 2 cores (about 5 min a run while anything else runs):
1. every single working form, the faithful form and RoNIN ResNet at the first seed, both columns;
2. their combination at the first seed: every single form whose val@192 (mean of the columns) is below the faithful
   form's;
3. the other seeds for the faithful form, zero-gamma and RoNIN ResNet, and for the combination (with RoNIN ResNet
   trained under its training settings, the protocol being every method's) only where its val@192 at the first
   seed is below zero-gamma's.
Per column: "val@192" is the validation loss after the last step, "steps to ResNet" the first validation step whose
loss is below RoNIN ResNet's val@192 (its mean over the seeds). The default is the CKANIO variant of phase 3 with the
lowest mean val@192 over every seed and both columns. Resumable: runs with a validation.json are read, not trained
again. Writes benchmarks/learning_fixes.json and benchmarks/learning_fixes.md.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))
from machine import stamp  # noqa: E402

BUDGET = {"epochs": 8, "windows_per_epoch": 3000, "batch_size": 128, "lr": 1e-3, "val_windows": 2000,
          "patience": 8, "lr_schedule": "cosine"}
STEPS_PER_EPOCH = 24
SINGLES = {
    "faithful": ("ckanio", {"residual_init": "standard"}, {}),
    "zero-gamma": ("ckanio", {"residual_init": "zero"}, {}),
    "base-branch": ("ckanio", {"residual_init": "standard", "base_branch": True}, {}),
    "warmup": ("ckanio", {"residual_init": "standard"}, {"warmup_steps": 19}),
    "grad-clip": ("ckanio", {"residual_init": "standard"}, {"grad_clip": 1.0}),
    "pooled-xy": ("ckanio", {"residual_init": "standard"}, {"xy_stats": "pooled"}),
}
RESNET = {"ronin-resnet": ("ronin-resnet", {}, {})}


def columns(out: Path) -> dict[str, Path]:
    """The two v3 columns, generated as `workbench reproduce --benchmark v3` writes them."""
    from ckanio.data.synthetic.generate import write_dataset
    from ckanio.study.matrix import SYNTHETIC_BENCHMARK_V3
    cols = {}
    for d in SYNTHETIC_BENCHMARK_V3:
        path = out / "_data" / d.name
        if not (path / "synthetic.json").is_file():
            print(f"generating {d.name} ({d.n_sequences} + {d.unseen['n_sequences']} walks)", flush=True)
            write_dataset(path, d.n_sequences, d.seed, d.synth_config(), None, d.unseen_part())
        cols[d.name] = path
    return cols


def one(task: tuple) -> dict:
    """Train one (variant, column, seed) to validation only; returns its curve."""
    name, model, margs, targs, col, data, seed, run = task
    import torch
    torch.set_num_threads(int(os.environ.get("LF_THREADS", "1")))
    from ckanio import ExperimentConfig, TrainConfig, run_experiment
    run = Path(run)
    if not (run / "validation.json").is_file():
        cfg = ExperimentConfig(data=f"ronin:{data}", model=model, model_args=dict(margs),
                               train=TrainConfig(**{**BUDGET, **targs, "seed": seed}))
        run_experiment(cfg, run, resume=(run / "config.json").is_file(), quiet=True, validate_only=True)
    with open(run / "history.csv") as f:
        rows = list(csv.DictReader(f))
    val = [float(r["val_loss"]) for r in rows]
    secs = sum(float(r["seconds"]) for r in rows)
    return {"variant": name, "column": col, "seed": seed, "val": val, "train_seconds": secs}


def run_all(tasks: list[tuple], jobs: int) -> list[dict]:
    from concurrent.futures import as_completed
    done = []
    with ProcessPoolExecutor(jobs) as pool:
        futures = [pool.submit(one, t) for t in tasks]
        for i, f in enumerate(as_completed(futures)):
            r = f.result()
            done.append(r)
            print(f"[{i + 1}/{len(tasks)}] {r['variant']} {r['column']} seed {r['seed']}: val@192 {r['val'][-1]:.4f} "
                  f"({r['train_seconds']:.0f} s)", flush=True)
    return done


def tasks_for(variants: dict, cols: dict, seeds: list[int], out: Path) -> list[tuple]:
    return [(n, m, a, t, c, str(p), s, str(out / c / n / f"seed{s}"))
            for s in seeds for c, p in cols.items() for n, (m, a, t) in variants.items()]


def mean(xs):
    return sum(xs) / len(xs)


def summarise(results: list[dict], seeds: list[int]) -> dict:
    by = {}
    for r in results:
        by.setdefault(r["variant"], {}).setdefault(r["column"], []).append(r)
    table = {}
    for col in sorted({r["column"] for r in results}):
        ref = mean([r["val"][-1] for r in by["ronin-resnet"][col]])
        for v, cols in by.items():
            rs = sorted(cols[col], key=lambda r: r["seed"])
            steps = []
            for r in rs:
                hit = [STEPS_PER_EPOCH * (i + 1) for i, x in enumerate(r["val"]) if x < ref]
                steps.append(hit[0] if hit else None)
            table.setdefault(v, {})[col] = {
                "val_at_192": [r["val"][-1] for r in rs], "best_val": [min(r["val"]) for r in rs],
                "steps_to_resnet": steps, "curves": [r["val"] for r in rs], "resnet_val_at_192": ref,
                "ratio_to_resnet_best": mean([min(r["val"]) for r in rs]) / mean(
                    [min(x["val"]) for x in by["ronin-resnet"][col]]),
                "train_seconds": [r["train_seconds"] for r in rs]}
    return table


def markdown(res: dict) -> str:
    cols = list(next(iter(res["table"].values())))
    lines = [f"Validation loss (MSE, m^2/s^2) at the study cell's budget (192 steps of batch 128, lr 1e-3, cosine), seeds "
             f"{', '.join(map(str, res['seeds']))}; fp32 matmul peak {res['machine']['matmul_peak_gflops']:.0f} GFLOP/s "
             f"on {res['machine']['date']}.", "",
             "| variant | " + " | ".join(f"{c}: val@192 per seed | {c}: steps to ResNet's val@192" for c in cols)
             + " | best val / ResNet's (mean of columns) |",
             "| --- | " + " | ".join("--- | ---" for _ in cols) + " | ---: |"]
    for v, per in res["table"].items():
        cells = []
        for c in cols:
            d = per[c]
            cells.append(" / ".join(f"{x:.3f}" for x in d["val_at_192"]))
            cells.append(" / ".join("—" if s is None else str(s) for s in d["steps_to_resnet"]))
        ratio = mean([per[c]["ratio_to_resnet_best"] for c in cols])
        lines.append(f"| {v} | " + " | ".join(cells) + f" | {ratio:.2f}x |")
    lines += ["", f"Combination: {res['combination']}. Default chosen (lowest mean val@192): **{res['chosen']}**."]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "sessions" / "_learning_fixes"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--analyse-only", action="store_true")
    args = ap.parse_args()
    out = Path(args.out)
    res = stamp({"date": time.strftime("%Y-%m-%d"), "budget": BUDGET, "seeds": args.seeds, "variants": {}})
    t0 = time.monotonic()
    cols = columns(out)
    jobs = 1 if args.analyse_only else args.jobs
    first, rest = args.seeds[:1], args.seeds[1:]
    variants = {**RESNET, **SINGLES}
    results = run_all(tasks_for(variants, cols, first, out), jobs)
    per = {v: mean([r["val"][-1] for r in results if r["variant"] == v]) for v in variants}
    combo = [v for v in SINGLES if v != "faithful" and per[v] < per["faithful"]]
    res["combination"] = " + ".join(combo) if combo else "none (no single form beat the faithful one)"
    finalists = ["ronin-resnet", "faithful", "zero-gamma"]
    if len(combo) > 1:
        margs, targs = {"residual_init": "standard"}, {}
        for v in combo:
            margs.update(SINGLES[v][1])
            targs.update(SINGLES[v][2])
        variants["combination"] = ("ckanio", margs, targs)
        finalists.append("combination")
        phase2 = {"combination": variants["combination"]}
        if targs:  # training settings are the protocol: RoNIN ResNet trains under them too (fed and trained alike)
            variants["ronin-resnet-combo-training"] = ("ronin-resnet", {}, targs)
            finalists.append("ronin-resnet-combo-training")
            phase2.update({k: variants[k] for k in ("ronin-resnet-combo-training",)})
        results += run_all(tasks_for(phase2, cols, first, out), jobs)
        first_mean = {v: mean([r["val"][-1] for r in results if r["variant"] == v]) for v in ("combination", "zero-gamma")}
        if first_mean["combination"] >= first_mean["zero-gamma"]:  # not better than one form alone: no more seeds
            finalists = [v for v in finalists if v not in phase2]
            res["combination"] += (f" (val@192 {first_mean['combination']:.3f} at the first seed, against zero-gamma's "
                                   f"{first_mean['zero-gamma']:.3f}: not run on more seeds)")
    results += run_all(tasks_for({v: variants[v] for v in finalists}, cols, rest, out), jobs)
    per = {v: mean([r["val"][-1] for r in results if r["variant"] == v]) for v in finalists}
    res["chosen"] = min([v for v in finalists if not v.startswith("ronin-resnet")], key=per.get)
    res["finalists"] = finalists
    res["variants"] = {v: {"model": m, "model_args": a, "train": t} for v, (m, a, t) in variants.items()}
    res["mean_val_at_192"] = per
    res["table"] = summarise(results, args.seeds)
    res["seed_spread"] = {v: {c: (max(d["best_val"]) - min(d["best_val"])) / 2 / mean(d["best_val"])
                              for c, d in per_col.items() if len(d["best_val"]) > 1}
                          for v, per_col in res["table"].items() if v in finalists}
    res["wall_seconds"] = time.monotonic() - t0
    (HERE / "learning_fixes.json").write_text(json.dumps(res, indent=1))
    md = markdown(res)
    (HERE / "learning_fixes.md").write_text(md + "\n")
    print(md)


if __name__ == "__main__":
    main()
