"""The learned canonical frame, measured (issue 31): CKANIO and RoNIN ResNet in EqNIO's frame beside the same models
without it, on the study to convergence's cells (benchmarks/study_converged.py: benchmark v3, generator v2).

Each frame cell is the study's cell itself (its config.json: data, split, windows, the budget and stop rule, its
seed and its tuned LR) with the model wrapped: ``--model-args frame canonical frame_hidden 16 frame_pool 4``. So the
two configurations differ in the frame and nothing else. The frame network is EqNIO's at a quarter of its width
and on the window averaged over 4 samples (ckanio/models/canonical.py, FRAME_POOL: still exactly equivariant),
which is what fits 2 cores. The LR is the plain model's, tuned by the study's rule (not tuned again for the frame: a
stated shortcut, not the rule). The synth-mixed models are then run on the four real OxIOD walks, first in the tables.

Yaw augmentation: every cell trains with it (the study's default). In the frame, a yaw-augmented batch has the loss
and the gradients of the batch itself (tests/test_canonical_frame.py), so "frame without augmentation" is the same
training up to float rounding and is not run again. The plain models without augmentation are left.

    python benchmarks/frame_study.py [--columns synth-mixed synth-unseen] [--seeds 0 1 2] [--jobs 2]
    python benchmarks/frame_study.py --analyse-only

Resumable (a finished cell is skipped). Writes benchmarks/frame_study.json (every comparison: t interval of the
crossed design, walks x seeds; the real walks per walk; the machine) and benchmarks/frame_study.md.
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
from study_converged import real_walk_table, score_real  # noqa: E402  (the study whose cells are the baseline)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

MODELS = ["ckanio", "ronin-resnet"]
FRAME_ARGS = {"frame": "canonical", "frame_hidden": 16, "frame_pool": 4}
STUDY = ROOT / "sessions" / "_study_converged"
OUT = ROOT / "sessions" / "_study_frame"


def run_cell(seed: int, column: str, model: str) -> None:
    """One frame cell, in this process: the study's cell config with the model in the canonical frame."""
    import torch

    from ckanio.config.experiment import ExperimentConfig
    from ckanio.engine.execute import run_experiment
    from ckanio.storage.run_folder import read_config
    torch.set_num_threads(1)
    src = STUDY / f"seed{seed}" / column / model
    exp = ExperimentConfig.from_dict(read_config(src), str(src / "config.json"))
    exp = ExperimentConfig(data=exp.data, model=exp.model, model_args={**exp.model_args, **FRAME_ARGS},
                           windows=exp.windows, train=exp.train, split_seed=exp.split_seed)
    dest = OUT / f"seed{seed}" / column / model
    run_experiment(exp, dest, resume=(dest / "config.json").is_file(), quiet=True)


def cells(seeds: list[int], columns: list[str]) -> list[tuple[int, str, str]]:
    return [(s, c, m) for s in seeds for c in columns for m in MODELS
            if (STUDY / f"seed{s}" / c / m / "metrics.json").is_file()]


def run_all(todo: list[tuple[int, str, str]], jobs: int) -> None:
    pending = [t for t in todo if not (OUT / f"seed{t[0]}" / t[1] / t[2] / "metrics.json").is_file()]
    running: list[tuple[subprocess.Popen, tuple]] = []
    t0 = time.monotonic()
    while pending or running:
        while pending and len(running) < jobs:
            t = pending.pop(0)
            log = OUT / "_logs" / f"seed{t[0]}-{t[1]}-{t[2]}.log"
            log.parent.mkdir(parents=True, exist_ok=True)
            p = subprocess.Popen([sys.executable, __file__, "--cell", str(t[0]), t[1], t[2]], cwd=ROOT,
                                 stdout=log.open("a"), stderr=subprocess.STDOUT)
            running.append((p, t))
            print(f"started {t} ({len(pending)} queued)", flush=True)
        time.sleep(5)
        for p, t in list(running):
            if p.poll() is not None:
                running.remove((p, t))
                if p.returncode:
                    raise SystemExit(f"cell {t} failed (exit {p.returncode}); see {OUT / '_logs'}")
                print(f"finished {t} after {time.monotonic() - t0:.0f} s", flush=True)


def _pairs(plain_root: Path, frame_root: Path, seeds: list[int], sub: str, model: str) -> tuple[list[Path], dict]:
    plain = [plain_root / f"seed{s}" / sub / model for s in seeds]
    frame = [frame_root / f"seed{s}" / sub / model for s in seeds]
    keep = [(p, f) for p, f in zip(plain, frame) if (p / "metrics.csv").is_file() and (f / "metrics.csv").is_file()]
    labels = {p.resolve(): model for p, _ in keep} | {f.resolve(): f"{model} + frame" for _, f in keep}
    return [x for pair in keep for x in pair], labels


def analyse(seeds: list[int], columns: list[str], wall_s: float | None) -> dict:
    from ckanio.study.comparison import compare
    res: dict = {"models": MODELS, "frame_args": FRAME_ARGS, "seeds": seeds, "columns": columns,
                 "date": time.strftime("%Y-%m-%d"), "synthetic": {}, "real": {}, "real_walks": {}}
    for m in MODELS:
        for col in columns:
            paths, labels = _pairs(STUDY, OUT, seeds, col, m)
            if paths:
                res["synthetic"].setdefault(m, []).extend(compare(paths, baseline=m, labels=labels))
        paths, labels = _pairs(STUDY / "real", OUT / "real", seeds, "", m)
        if paths:
            res["real"][m] = compare(paths, baseline=m, labels=labels, metrics=("ate_yaw_aligned_m", "ate_m"))
            for label, framed in ((m, False), (f"{m} + frame", True)):  # real_walk_table keys by folder name: m
                mine = [q / "metrics.csv" for q in paths if (OUT in q.parents) == framed]
                res["real_walks"][label] = real_walk_table(mine).get(m, {})
    res["train_seconds"] = {f"{s}/{c}/{m}": json.loads((OUT / f"seed{s}" / c / m / "metrics.json").read_text()).get("train_seconds")
                            for s, c, m in cells(seeds, columns) if (OUT / f"seed{s}" / c / m / "metrics.json").is_file()}
    if wall_s is not None:
        res["wall_seconds"] = wall_s
    return write_outputs("frame_study", res, markdown)


def write_outputs(name: str, res: dict, markdown) -> dict:
    """benchmarks/NAME.json (with the machine) and NAME.md (``markdown(res)``), the table printed."""
    (HERE / f"{name}.json").write_text(json.dumps(stamp(res), indent=2) + "\n")
    (HERE / f"{name}.md").write_text(markdown(res))
    print(markdown(res))
    return res


def markdown(res: dict) -> str:
    head = "| method | column | metric | ratio [95 % CI] | verdict | walks x seeds |\n| --- | --- | --- | --- | --- | --- |"
    lines = []
    for title, block in (("Real OxIOD walks (models trained on synth-mixed)", res["real"]),
                         ("Benchmark v3 (synthetic)", res["synthetic"])):
        for m, rows in block.items():
            lines += [f"**{title}: {m} in the canonical frame against {m}** (ratio of mean error; < 1: the frame helps)",
                      "", head]
            lines += [f"| {r['method']} | {r['column']} | {r['metric']} | {r['ratio']:.3f} [{r['ci_low']:.3f}, "
                      f"{r['ci_high']:.3f}] | {r['verdict']} | {r['n_walks']} x {r['n_seeds']} |" for r in rows]
            lines.append("")
    return "\n".join(lines + walk_table(res["real_walks"])) + "\n"


def walk_table(real_walks: dict) -> list[str]:
    """Markdown lines: per method (keys) and real walk, path ratio / yaw-aligned ATE, mean over seeds."""
    walks = sorted({w for by in real_walks.values() for w in by})
    if not walks:
        return []
    lines = ["**Real OxIOD walks, per walk** (path ratio / yaw-aligned ATE in m, mean over seeds)", "",
             "| method | " + " | ".join(walks) + " |", "| --- |" + " --- |" * len(walks)]
    for m, by in real_walks.items():
        lines.append(f"| {m} | " + " | ".join(f"{by[w]['path_ratio']:.2f} / {by[w]['ate_yaw_aligned_m']:.1f}"
                                              if w in by else "-" for w in walks) + " |")
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--columns", nargs="+", default=["synth-mixed"])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--analyse-only", action="store_true")
    p.add_argument("--cell", nargs=3, metavar=("SEED", "COLUMN", "MODEL"), help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.cell:
        run_cell(int(args.cell[0]), args.cell[1], args.cell[2])
        return
    t0 = time.monotonic()
    if not args.analyse_only:
        run_all(cells(args.seeds, args.columns), args.jobs)
        score_real(OUT, args.seeds, MODELS)
    analyse(args.seeds, args.columns, None if args.analyse_only else time.monotonic() - t0)


if __name__ == "__main__":
    main()
