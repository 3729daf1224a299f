"""The learned canonical frame, round two (issue 31): the synth-unseen column and the plain models without yaw
augmentation, beside benchmarks/frame_study.py's synth-mixed round.

Three sets of cells, each the study to convergence's cell (benchmarks/study_converged.py: benchmark v3, generator v2,
the same budget and stop rule, standardised input) for CKANIO and RoNIN ResNet, 3 seeds, both columns:

- **plain** (sessions/_study_converged): the study's own cells, rebuilt. A fresh checkout has no sessions/, so they
  are trained again at the learning rates the study tuned by its rule on seed 0 (benchmarks/study_converged.json,
  ``tuned_lr``), given to ``workbench reproduce --tune-from`` as a matrix folder that holds only those LRs
  (sessions/_study_converged/_tuned). The same configuration as the study's cells, so their scores are the study's
  to training nondeterminism (the JSON records both).
- **+ frame** (sessions/_study_frame): frame_study.py's cells, the plain cell wrapped in EqNIO's frame.
- **no yaw augmentation** (sessions/_study_noaug): the plain cell with ``--no-augment-yaw`` and the same LR.
- **+ frame, own LR** (sessions/_study_frame_tuned): the plain cell wrapped in the frame through ``workbench reproduce
  --model-args`` (the same configuration as "+ frame"), with its LR chosen by the study's rule for the framed model
  itself: seed 0 tunes over the study's grid on validation (3-epoch prefixes, ties to the smaller LR), every other
  seed takes seed 0's choice (``--tune-from``), as the study did for every method. "+ frame" borrows the plain
  model's LR, a shortcut; this set is the rule.

In the frame a yaw-augmented batch has the loss and the gradients of the batch itself (tests/test_canonical_frame.py),
so the framed model needs no augmentation run of its own: "+ frame" against "no yaw augmentation" is the frame
against a model that must learn heading from data alone, and "no yaw augmentation" against "plain" is what the
augmentation itself buys. The synth-mixed models of each set are scored on the four real OxIOD walks first.

    python benchmarks/frame_study_round2.py [--seeds 0 1 2] [--jobs 2] [--sets plain frame noaug]
        [--frame-columns synth-unseen]   (synth-mixed's frame cells are frame_study.py's first round)
    python benchmarks/frame_study_round2.py --sets frametuned   (both columns, the real walks)
    python benchmarks/frame_study_round2.py --analyse-only

Resumable. Writes benchmarks/frame_study_round2.json (every comparison: t interval of the crossed design, walks x
seeds; the real walks per walk; cell times; the machine) and benchmarks/frame_study_round2.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import frame_study  # noqa: E402  (the frame cells)
import study_converged  # noqa: E402  (the study whose cells are the baseline)

HERE = Path(__file__).resolve().parent
MODELS = frame_study.MODELS
COLUMNS = ["synth-mixed", "synth-unseen"]
STUDY, FRAME = frame_study.STUDY, frame_study.OUT
NOAUG = STUDY.parent / "_study_noaug"
FRAME_TUNED = STUDY.parent / "_study_frame_tuned"
TUNED = STUDY / "_tuned"
SETS = {"plain": STUDY, "frame": FRAME, "noaug": NOAUG, "frametuned": FRAME_TUNED}
LABELS = {"plain": "{m}", "frame": "{m} + frame", "noaug": "{m} w/o yaw aug", "frametuned": "{m} + frame (own LR)"}
FRAME_FLAGS = ("--model-args", *(str(x) for kv in frame_study.FRAME_ARGS.items() for x in kv))


def write_tuned() -> Path:
    """The matrix folder ``--tune-from`` reads: the study's tuned LRs for these models, nothing else."""
    study = json.loads((HERE / "study_converged.json").read_text())
    tuned = {c: {m: study["tuned_lr"][c][m] for m in MODELS} for c in COLUMNS}
    tuning = {c: {m: study["tuning"][c][m] for m in MODELS} for c in COLUMNS}
    TUNED.mkdir(parents=True, exist_ok=True)
    (TUNED / "matrix.json").write_text(json.dumps({"tune_lr": [float(x) for x in study_converged.GRID],
                                                   "tuned_lr": tuned, "tuning": tuning,
                                                   "source": "benchmarks/study_converged.json"}, indent=1))
    return TUNED


def build(sets: list[str], seeds: list[int], jobs: int, frame_columns: list[str]) -> None:
    tuned = write_tuned()
    for s in seeds:
        if "plain" in sets:
            study_converged.reproduce(STUDY, s, jobs, tuned, MODELS)
        if "noaug" in sets:
            study_converged.reproduce(NOAUG, s, jobs, tuned, MODELS, ("--no-augment-yaw",))
        if "frame" in sets:
            frame_study.run_all(frame_study.cells([s], frame_columns), jobs)
        if "frametuned" in sets:  # seed 0 tunes the framed models by the rule; the other seeds take its LRs
            own = FRAME_TUNED / "seed0"
            if s != 0 and not (own / "matrix.json").is_file():
                raise SystemExit(f"{own} has no tuned LRs yet: run seed 0 of --sets frametuned first")
            study_converged.reproduce(FRAME_TUNED, s, jobs, None if s == 0 else own, MODELS, FRAME_FLAGS)
        for name in sets:  # after each seed, so that a run cut short has its real-walk scores
            study_converged.score_real(SETS[name], [s], MODELS)


def _runs(root: Path, seeds: list[int], sub: str, model: str) -> dict[int, Path]:
    return {s: root / f"seed{s}" / sub / model for s in seeds if (root / f"seed{s}" / sub / model / "metrics.csv").is_file()}


def pair(a: str, b: str, seeds: list[int], sub: str, model: str, real: bool = False) -> list[dict]:
    """Set ``a`` against set ``b`` (the baseline) on the seeds both have: compare()'s rows. ``real``: their
    synth-mixed models on the real walks (root/real/seed{s}/{model}), yaw-aligned ATE first."""
    from ckanio.study.comparison import compare
    roots = {n: SETS[n] / "real" if real else SETS[n] for n in (a, b)}
    ra, rb = _runs(roots[a], seeds, sub, model), _runs(roots[b], seeds, sub, model)
    both = sorted(set(ra) & set(rb))
    if not both:
        return []
    labels = {ra[s].resolve(): LABELS[a].format(m=model) for s in both} | \
             {rb[s].resolve(): LABELS[b].format(m=model) for s in both}
    return compare([p for s in both for p in (ra[s], rb[s])], baseline=LABELS[b].format(m=model), labels=labels,
                   metrics=("ate_yaw_aligned_m", "ate_m") if real else ("ate_m", "rte_m"))


PAIRS = [("frame", "plain"), ("noaug", "plain"), ("frame", "noaug"),
         ("frametuned", "plain"), ("frametuned", "noaug"), ("frametuned", "frame")]


def analyse(seeds: list[int], wall_s: float | None) -> dict:
    study = json.loads((HERE / "study_converged.json").read_text())
    res: dict = {"models": MODELS, "columns": COLUMNS, "seeds": seeds, "frame_args": frame_study.FRAME_ARGS,
                 "budget": study_converged.BUDGET, "tuned_lr": {c: {m: study["tuned_lr"][c][m] for m in MODELS}
                                                               for c in COLUMNS},
                 "date": time.strftime("%Y-%m-%d"), "synthetic": {}, "real": {}, "real_walks": {}, "cells": {}}
    own = FRAME_TUNED / "seed0" / "matrix.json"
    if own.is_file():  # the framed models' own LRs and the validation losses the rule chose them from
        m0 = json.loads(own.read_text())
        res["frame_tuned_lr"], res["frame_tuning"] = m0.get("tuned_lr"), m0.get("tuning")
    for m in MODELS:
        for a, b in PAIRS:
            key = f"{LABELS[a].format(m=m)} vs {LABELS[b].format(m=m)}"
            rows = [r for col in COLUMNS for r in pair(a, b, seeds, col, m)]
            if rows:
                res["synthetic"][key] = rows
            real_rows = pair(a, b, seeds, "", m, real=True)
            if real_rows:
                res["real"][key] = real_rows
        for name, root in SETS.items():
            runs = sorted((root / "real").glob(f"seed*/{m}/metrics.csv")) if (root / "real").is_dir() else []
            if runs:
                res["real_walks"][LABELS[name].format(m=m)] = study_converged.real_walk_table(runs).get(m, {})
    for name, root in SETS.items():
        for s in seeds:
            for col in COLUMNS:
                for m in MODELS:
                    f = root / f"seed{s}" / col / m / "metrics.json"
                    if f.is_file():
                        mj = json.loads(f.read_text())
                        res["cells"][f"{name}/{s}/{col}/{m}"] = {"ate_m": mj["mean"]["ate_m"],
                                                                 "train_seconds": mj.get("train_seconds")}
    res["study_cells_ate_m"] = {f"{col}/{m}/{s}": run["ate_m"] for col, by in study.get("curves", {}).items()
                                if isinstance(by, dict) for m, entry in by.items() if m in MODELS
                                for s, run in entry["seeds"].items()}
    if wall_s is not None:
        res["wall_seconds"] = wall_s
    return frame_study.write_outputs("frame_study_round2", res, markdown)


def markdown(res: dict) -> str:
    head = "| method | column | metric | ratio [95 % CI] | verdict | walks x seeds |\n| --- | --- | --- | --- | --- | --- |"
    lines = []
    if res.get("frame_tuned_lr"):
        lines += ["Learning rates (the study's rule on seed 0; plain: the study's, + frame (own LR): tuned for the "
                  "framed model): " + "; ".join(f"{col}: " + ", ".join(
                      f"{m} {res['tuned_lr'][col][m]:g} / {lr:g}" for m, lr in by.items())
                      for col, by in res["frame_tuned_lr"].items()), ""]
    for title, block in (("Real OxIOD walks (models trained on synth-mixed)", res["real"]),
                         ("Benchmark v3 (synthetic)", res["synthetic"])):
        for key, rows in block.items():
            lines += [f"**{title}: {key}** (ratio of mean error; < 1: the first is better)", "", head]
            lines += [study_converged._row(r) for r in rows]
            lines.append("")
    return "\n".join(lines + frame_study.walk_table(res["real_walks"])) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--sets", nargs="+", choices=list(SETS), default=list(SETS))
    p.add_argument("--frame-columns", nargs="+", choices=COLUMNS, default=["synth-unseen"],
                   help="columns of the frame cells (synth-mixed's are frame_study.py's first round)")
    p.add_argument("--analyse-only", action="store_true")
    args = p.parse_args()
    t0 = time.monotonic()
    if not args.analyse_only:
        build(args.sets, args.seeds, args.jobs, args.frame_columns)
    analyse(args.seeds, None if args.analyse_only else time.monotonic() - t0)


if __name__ == "__main__":
    main()
