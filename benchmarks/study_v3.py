"""The study rerun on the calibrated world: benchmark v3 (generator v2; synth-mixed and synth-unseen, 50 test walks
each), every method fed alike (input standardised from the training split, ``--input-treatment standardised``) and
tuned alike (``--tune-lr``: per column and method the LR with the lowest validation loss, chosen on seed 0 and used
by every seed through ``--tune-from``), then every synth-mixed model scored on the four real OxIOD handheld walks.

    python benchmarks/study_v3.py [--out sessions/_study_v3] [--seeds 0 1 2] [--jobs 2]
    python benchmarks/study_v3.py --analyse-only

Resumable: the same command continues every matrix and skips the real-walk scores already written. Writes
benchmarks/study_v3.json (settings, tuned LRs, every comparison, per-cell learning-curve rule, wall time) and
benchmarks/study_v3.md (the README's tables: real walks first). Intervals: ckanio/study/stats.py's t interval of
the crossed design; a verdict needs 3 seeds; a difference inside its interval is a tie.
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

METHODS = ["ckanio", "ckanio-noeksa", "ronin-resnet", "pdr"]
GRID = ["3e-4", "1e-3", "3e-3"]
BUDGET = ["--preset", "standard", "--epochs", "4", "--windows-per-epoch", "6000", "--tune-epochs", "1"]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"


def reproduce(out: Path, seed: int, jobs: int, tune_from: Path | None) -> None:
    cmd = [sys.executable, "-m", "workbench", "reproduce", str(out / f"seed{seed}"), "--benchmark", "v3",
           "--methods", *METHODS, "--no-gravity-column", "--seed", str(seed), "--jobs", str(jobs), *BUDGET,
           "--input-treatment", "standardised", "--tune-lr", *GRID]
    if tune_from is not None:
        cmd += ["--tune-from", str(tune_from)]
    print("+", " ".join(cmd[1:]), flush=True)
    subprocess.run(cmd, cwd=ROOT, check=True)


def score_real(out: Path, seeds: list[int]) -> None:
    """Every synth-mixed cell on the real walks (`workbench infer`: a run-like folder with metrics.csv)."""
    if not REAL.is_dir():
        print(f"no real walks at {REAL}: the real-walk column is skipped", flush=True)
        return
    for s in seeds:
        for m in METHODS:
            run, dest = out / f"seed{s}" / "synth-mixed" / m, out / "real" / f"seed{s}" / m
            if (dest / "metrics.csv").is_file() or not (run / "metrics.json").is_file():
                continue
            cmd = [sys.executable, "-m", "workbench", "infer", str(run), "--data", f"oxiod:{REAL}", "--out", str(dest)]
            print("+", " ".join(cmd[1:]), flush=True)
            subprocess.run(cmd, cwd=ROOT, check=True)


def learning_curves(out: Path, seeds: list[int]) -> dict:
    from evidence_study import curves
    return curves(out, seeds)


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
            res["real"][base] = compare([p.parent for p in real_runs], baseline=base)
        if matrices:
            res["comparisons"][base] = compare(matrices, baseline=base)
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
    (HERE / "study_v3.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    (HERE / "study_v3.md").write_text(markdown(res))
    print(markdown(res))
    return res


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
    if res.get("tuned_lr"):
        lines.append("Tuned learning rates (lowest validation loss over " + ", ".join(res["grid"]) + "): " + "; ".join(
            f"{col}: " + ", ".join(f"{m} {lr:g}" for m, lr in by.items()) for col, by in res["tuned_lr"].items()))
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=ROOT / "sessions" / "_study_v3")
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
