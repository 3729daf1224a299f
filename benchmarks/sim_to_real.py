"""Sim-to-real: models trained on the synthetic worlds (generator v1 and v2), run on the four real OxIOD
handheld walks, and then fine-tuned on real walks (leave one walk out) against the same trained from
scratch on them. Everything goes through the CLI a user has (`workbench data synth`, `train`, `infer`).

Inputs use the orientation a deployed phone has (``oxiod``: CoreMotion's, aligned to Vicon once); the
newest world's models are also run with the rig's drift-free orientation (``oxiod-rig``), an upper bound, and with
``--compass`` every method on CoreMotion's with its yaw drift read from the magnetometer (``oxiod-mag``).
Per real walk: path_ratio (estimate / truth path length), ate_yaw_aligned_m (RoNIN element-wise ATE after
the best rotation about the start), rte_m, and the same for standing still (the zero-velocity baseline).

    python benchmarks/sim_to_real.py [--models ckanio ronin-resnet pdr] [--worlds v1 v2] [--finetune ckanio]
                                     [--losses mse] [--seeds 0] [--work DIR] [--out benchmarks/sim_to_real.json]

    # round two (issue "Real phones, round two"): generator version 4, two losses, 3 seeds
    python benchmarks/sim_to_real.py --worlds v4 --models ckanio pdr ronin-resnet --framed ckanio \
        --losses mse speed-heading --seeds 0 1 2 --finetune --no-rig --out benchmarks/sim_to_real_v4.json

    # every later table (the study's budget, the NLL, the hand-only world, the four losses, the polar head, the
    # heading fusion, generators v5-v8, the compass orientation, the windows): the commands above each table in
    # docs/real-walks.md, docs/walking-short.md and the later rounds' pages (docs/README.md)

    # a method's window as a setting (round ten): each learned method at 1, 2 and 4 s, rows "..., 2-s window";
    # benchmarks/window_choice.py then chooses among them on unseen synthetic walks
    python benchmarks/sim_to_real.py --worlds v6 --models pdr --twist pdr --amplitude-polar ckanio \
        --losses speed-heading --seeds 0 1 2 --finetune --no-rig --heading-fusion walk --windows 200 400 800

With several seeds a method's "walks" hold the seed mean of each figure and "seeds" each seed's. The losses are
compared on the first model (the same model and budget, each loss: "ckanio speed-heading / synthetic v4"), and on it
amplitude-normalised ("ckanio + amplitude nll / ..."); every other model and the frame ("ckanio + frame / ...")
train with MSE.
PDR's K is a closed form (no seed, no loss).

Needs ../shared/data/oxiod_handheld (exits 2 without it). The budget: ``--preset demo --epochs 4`` (4 x 10,000
windows at batch 128, cosine; 30 synthetic walks of 120 s, seed 0), the round-two table's (the v1/v2 table of
2026-12-16 was measured with that day's preset, 6 x 20,000 windows at batch 512); fine-tuning: preset demo with 2 epochs x 8,000 windows on
the two training walks of each fold (the third is validation), lr 3e-4 from a synthetic run, 1e-3 from scratch.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402  (the machine, measured in the same run)
from sim_to_real_methods import (  # noqa: E402,F401  (what a method is: its options, label and run tag)
    WRAPPER_ARGS, WRAPPER_TAGS, inference_tag, loss_args, loss_model, method_losses, walk_amplitude_wrapper, window_arg,
    window_args, window_label, window_tag, wrapper_args, wrapper_tag)
from sim_to_real_report import comparisons, fusion_label, table  # noqa: E402,F401  (the JSON's comparisons, table)

from ckanio.data.walk_amplitude import DEFAULT_HORIZON_S  # noqa: E402
from ckanio.engine.execute import evaluation_name  # noqa: E402
from ckanio.eval.heading_fusion import hold_name, parse_hold  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
REAL_RECORDED = f"oxiod:{REAL.relative_to(ROOT.parent)}"
"""The real walks as a JSON records them (relative to the checkout's parent, so JSONs from two clones compare)."""
WORKBENCH = [sys.executable, "-m", "workbench"]
KEYS = ("path_ratio", "ate_yaw_aligned_m", "ate_m", "rte_m")
DEMO_EPOCHS = 4
"""On top of ``--preset demo``: the epochs the round-two table was measured at (the preset's epochs were 4 then, 6 since
2026-12-17), so that the command still writes that table."""
def matmul_peak_gflops() -> float:
    """The fp32 matmul peak as benchmarks/throughput.py measures it (this script runs from benchmarks/)."""
    import torch
    from throughput import matmul_peak
    return matmul_peak(torch.device("cpu")) / 1e9


def train(run: Path, *args: str) -> None:
    """``workbench train`` into ``run``, or resumed there when an earlier try was stopped (no metrics yet)."""
    if (run / "metrics.json").exists():
        return
    sh("train", *args, "--out", str(run), *(["--resume"] if (run / "config.json").exists() else []))


def sh(*args: str) -> None:
    print("  $ workbench " + " ".join(args), flush=True)
    subprocess.run([*WORKBENCH, *args, "--quiet"], check=True, cwd=ROOT)


def infer_real(work: Path, run: Path, tag: str, kind: str = "oxiod", fusion: float | str | None = None) -> Path:
    """``run`` inferred on the real walks read as ``kind`` (with --heading-fusion ``fusion``), once: TAG-KIND[-fusedT]."""
    out = work / inference_tag(tag, kind, fusion)
    if not (out / "metrics.json").exists():
        sh("infer", str(run), "--data", f"{kind}:{REAL}", *(["--heading-fusion", hold_name(fusion)] if fusion else []),
           "--out", str(out))
    return out


def per_walk(run: Path) -> dict:
    import pandas as pd
    df = pd.read_csv(run / "metrics.csv")
    return {str(r["sequence"]): {k: float(r[k]) for k in KEYS} for _, r in df.iterrows()}


def standing_still(run: Path) -> dict:
    """Zero velocity on the same walks: the ATE any estimate must beat."""
    from ckanio.eval.metrics import trajectory_metrics
    from ckanio.storage.run_folder import read_predictions
    out = {}
    for name, r in read_predictions(run).items():
        gt, t = r["p_gt"], r["t"]
        m = trajectory_metrics(np.repeat(gt[:1], len(gt), 0), gt, 1.0 / float(np.median(np.diff(t))))
        out[name] = {k: m[k] for k in KEYS}
    return out


def world_config(world: str):
    """"v1", "v2", ...: generator version N's world of walks of 120 s; "vN-handheld": the same with the phone in the
    hand only (the real walks' placement; a screen of what the placement mix costs)."""
    from ckanio.data.synthetic.generate import SynthConfig
    version, _, only = world.partition("-")
    if only not in ("", "handheld") or not (version[:1] == "v" and version[1:].isdigit()):
        raise ValueError(f"world {world!r}: vN (a generator version), optionally -handheld")
    extra = {"placements": ("handheld",)} if only else {}
    return SynthConfig.of(int(version[1:]), duration_s=120.0, **extra)


def seed_mean(per_seed: dict[str, dict]) -> dict:
    """{seed: {walk: {figure: x}}} -> {walk: {figure: mean over seeds}}."""
    first = next(iter(per_seed.values()))
    return {w: {k: float(np.mean([s[w][k] for s in per_seed.values()])) for k in first[w]} for w in first}


def tune_lr(work: Path, tag: str, args: list[str], grid: tuple[float, ...], epochs: int) -> tuple[float, dict]:
    """The study's rule (ckanio/study/tuning.py) at this budget: per LR of ``grid`` a 3-epoch true prefix of the seed-0
    run (its cosine spans ``epochs``), scored by its best validation loss; ties within TUNE_TIE go to the smaller LR."""
    import math

    from ckanio.storage.run_folder import read_history
    from ckanio.study.tuning import TUNE_TIE, rank
    losses = {}
    for lr in grid:
        run = work / f"{tag}-tune-lr_{lr:g}"
        train(run, *args, "--epochs", str(min(3, epochs)), "--schedule-epochs", str(epochs), "--lr", f"{lr:g}")
        finite = [r["val_loss"] for r in read_history(run) if math.isfinite(r["val_loss"])]
        losses[lr] = min(finite) if finite else float("nan")  # every epoch diverged: the rule's loser
    return rank(losses, TUNE_TIE, tag), {f"{lr:g}": v for lr, v in losses.items()}


def walks_suffix(walks_n: int) -> str:
    """The folder-name suffix of a world of ``walks_n`` walks (none for the round-two tables' 30)."""
    return "" if walks_n == 30 else f"-{walks_n}walks"


def synthetic_runs(work: Path, models: list[str], worlds: list[str], losses: tuple[str, ...] = ("mse",),
                   seeds: tuple[int, ...] = (0,), rig: bool = True, framed: tuple[str, ...] = (),
                   walks_n: int = 30, epochs: int | None = None, grid: tuple[float, ...] = (),
                   val_windows: int | None = None, amplitude: tuple[str, ...] = (), polar: tuple[str, ...] = (),
                   framed_polar: tuple[str, ...] = (), wrapped: dict[str, tuple[str, ...]] | None = None,
                   fusion: float | str | None = None, compass: bool = False,
                   windows: tuple[int | None, ...] = (None,)) -> dict:
    """``walks_n`` synthetic walks of 120 s per world; ``epochs`` (None: DEMO_EPOCHS) of the demo preset; ``grid``:
    each learned method's LR chosen by ``tune_lr`` on seed 0 and used by every seed (empty: the preset's 1e-3);
    ``wrapped``: more wrapped variants, {WRAPPER_ARGS key: models}; ``fusion``: every learned method also scored with
    its speeds along the phone's heading (``workbench infer --heading-fusion``), a row "... + heading fusion 15 s"
    (sim_to_real_report.fusion_label: ", one hold per walk", ", live hold", ", one hold per grip");
    ``compass``: every method (PDR too) also scored on ``oxiod-mag``, rows "... (compass orientation)";
    ``windows``: every learned method trained at each window (samples; None: the preset's), rows
    "..., 2-s window / ..." (sim_to_real_methods.py)."""
    from ckanio.data.synthetic.generate import write_dataset
    results, epochs = {}, epochs or DEMO_EPOCHS
    for world in worlds:
        data = work / f"synthetic-{world}{walks_suffix(walks_n)}"
        write_dataset(data, walks_n, 0, world_config(world))
        variants = [(m, None) for m in models]
        # the wrapped runs (frame, amplitude-normalised, polar head, polar head in the frame) after the first model's
        variants[1:1] = [(m, w) for w, ms in (("frame", framed), ("amplitude", amplitude), ("polar", polar),
                                             ("frame+polar", framed_polar), *(wrapped or {}).items()) for m in ms]
        for model, wrapper, loss, window in [(m, w, x, n) for m, w in variants
                                             for x in method_losses(m, w, models[0], losses)
                                             for n in ((None,) if m == "pdr" else windows)]:
            name = (model + (f" + {wrapper}" if wrapper else "") + ("" if loss == "mse" else f" {loss}")
                    + window_label(window))
            walks, rig_walks, fused_walks, synth, fused_synth, t0 = {}, {}, {}, {}, {}, time.monotonic()
            compass_walks, compass_fused = {}, {}
            base = (f"{model}{wrapper_tag(wrapper)}-{world}" + ("" if loss == "mse" else f"-{loss}")
                    + walks_suffix(walks_n) + window_tag(window))
            args = ["--data", f"synthetic:{data}", "--model", loss_model(model, loss), "--preset", "demo",
                    *loss_args(loss), *wrapper_args(wrapper), *window_args(window),
                    *(["--val-windows", str(val_windows)] if val_windows else [])]
            # pdr: K in closed form, one short pass
            budget = ["--epochs", "1", "--windows-per-epoch", "2000"] if model == "pdr" else ["--epochs", str(epochs)]
            lr = tuning = None
            if grid and model != "pdr":
                lr, tuning = tune_lr(work, base, args + ["--seed", "0"], grid, epochs)
                budget += ["--lr", f"{lr:g}"]
                print(f"{name} / {world}: lr {lr:g} by the rule ({tuning})", flush=True)
            for seed in ((0,) if model == "pdr" else seeds):
                tag = base + ("" if seed == 0 else f"-s{seed}")
                run = work / tag
                train(run, *args, *budget, "--seed", str(seed))
                real = infer_real(work, run, tag)
                walks[str(seed)] = per_walk(real)
                if fusion and model != "pdr":
                    fused_walks[str(seed)] = per_walk(infer_real(work, run, tag, fusion=fusion))
                    ev = run / "evaluations" / evaluation_name("torch", None, fusion)   # its synthetic test walks
                    if not (ev / "metrics.json").exists():
                        sh("eval", str(run), "--backend", "torch", "--heading-fusion", hold_name(fusion))
                    fused_synth[str(seed)] = json.loads((ev / "metrics.json").read_text())["mean"]
                synth[str(seed)] = json.loads((run / "metrics.json").read_text())["mean"]
                results.setdefault("standing still", {"walks": standing_still(real)})
                if rig and world == worlds[-1] and model != "pdr":  # the Vicon rig's drift-free orientation: an upper bound
                    rig_walks[str(seed)] = per_walk(infer_real(work, run, tag, "oxiod-rig"))
                if compass:  # CoreMotion's with its yaw drift read from the magnetometer (oxiod-mag)
                    compass_walks[str(seed)] = per_walk(infer_real(work, run, tag, "oxiod-mag"))
                    if fusion and model != "pdr":
                        compass_fused[str(seed)] = per_walk(infer_real(work, run, tag, "oxiod-mag", fusion))
                print(f"{name} / {world} s{seed}: " + ", ".join(f"{w} {r['path_ratio']:.2f}"
                                                                for w, r in walks[str(seed)].items()), flush=True)
            row = {"walks": seed_mean(walks), "seconds": time.monotonic() - t0,
                   "synthetic_test": {k: float(np.mean([m[k] for m in synth.values()])) for k in next(iter(synth.values()))}}
            if len(walks) > 1:
                row["seeds"] = walks
            if lr is not None:
                row["lr"], row["tuning"] = lr, tuning
            results[f"{name} / synthetic {world}"] = row
            if rig_walks:
                results[f"{name} / synthetic {world} (rig orientation)"] = {"walks": seed_mean(rig_walks)}
            fused_name = f"{name} + {fusion_label(fusion)}" if fusion else ""   # rows only where fused
            if fused_walks:
                results[f"{fused_name} / synthetic {world}"] = {
                    "walks": seed_mean(fused_walks), "heading_fusion_s": fusion, "synthetic_test": {
                        k: float(np.mean([m[k] for m in fused_synth.values()])) for k in next(iter(fused_synth.values()))},
                    **({"seeds": fused_walks} if len(fused_walks) > 1 else {})}
            for label, rows in ((f"{name} / synthetic {world}", compass_walks),
                                (f"{fused_name} / synthetic {world}", compass_fused)):
                if rows:
                    results[f"{label} (compass orientation)"] = {
                        "walks": seed_mean(rows), **({"seeds": rows} if len(rows) > 1 else {})}
    return results


def real_folds(work: Path) -> list[tuple[str, Path]]:
    """One canonical-layout copy of the four walks per fold, with split.json naming the held-out walk."""
    from ckanio.data.dataset import load_dataset
    from ckanio.data.formats.canonical import write_canonical
    walks = load_dataset(f"oxiod:{REAL}")
    folds = []
    for w in walks:
        root = work / "real-folds" / w.name
        if not (root / "split.json").exists():
            for s in walks:
                write_canonical(s, root / s.name)
            (root / "split.json").write_text(json.dumps({"test": [w.name]}))
        folds.append((w.name, root))
    return folds


def finetune_runs(work: Path, models: list[str], world: str, seeds: tuple[int, ...] = (0,), walks_n: int = 30) -> dict:
    """Leave one walk out, per fold and seed: fine-tuned from the world's seed-0 MSE run against trained from scratch
    (the training seed is the fold run's own; the synthetic start is the same for every seed)."""
    results = {}
    budget = ["--preset", "demo", "--epochs", "2", "--windows-per-epoch", "8000"]
    for model in models:
        for how in ("fine-tuned", "from scratch"):
            per_seed: dict[str, dict] = {}
            for seed in seeds:
                rows = {}
                for walk, root in real_folds(work):
                    run = work / (f"{model}-{how.replace(' ', '-')}-{walk}" + ("" if seed == 0 else f"-s{seed}"))
                    extra = ["--init-from", str(work / f"{model}-{world}{walks_suffix(walks_n)}"), "--lr", "3e-4"] if how == "fine-tuned" else []
                    train(run, "--data", f"ckanio:{root}", "--model", model, *budget, *extra, "--seed", str(seed))
                    rows.update(per_walk(run))
                per_seed[str(seed)] = rows
            row = {"walks": seed_mean(per_seed)}
            if len(per_seed) > 1:
                row["seeds"] = per_seed
            results[f"{model} / {how}" + (f" from synthetic {world}" if how == "fine-tuned" else " on 2 real walks")] = row
    return results


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="+", default=["ckanio", "ronin-resnet"])
    p.add_argument("--worlds", nargs="+", default=["v1", "v2"])
    p.add_argument("--finetune", nargs="*", default=["ckanio"])
    p.add_argument("--losses", nargs="+", default=["mse"])
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--no-rig", action="store_true", help="skip the runs on the Vicon rig's orientation")
    p.add_argument("--framed", nargs="*", default=[], help="models also run in the learned canonical frame")
    p.add_argument("--amplitude", nargs="*", default=[],
                   help="models also run with the step amplitude taken out (with every --losses)")
    p.add_argument("--polar", nargs="*", default=[], help="models also run with head polar (with every --losses but the NLL)")
    p.add_argument("--framed-polar", nargs="*", default=[], help="models also run with head polar in the canonical frame")
    p.add_argument("--device", nargs="*", default=[], help="models also run in the device's heading frame")
    p.add_argument("--device-polar", nargs="*", default=[], help="models also run with head polar in the device's frame")
    p.add_argument("--amplitude-polar", nargs="*", default=[],
                   help="models also run with head polar on amplitude-normalised windows")
    p.add_argument("--walk-amplitude-polar", nargs="*", default=[],
                   help="models also run with head polar, the walker's own amplitude over 30 s taken out")
    p.add_argument("--walk-amplitude-horizon", type=float, default=DEFAULT_HORIZON_S,
                   help="the horizon of --walk-amplitude-polar, s (30: rows \"walk amplitude+polar\"; else \"walk "
                        "amplitude N s+polar\")")
    p.add_argument("--walk-bounce-polar", nargs="*", default=[],
                   help="models also run with head polar, each window scaled to its bounce against the walker's "
                        "(30 s)")
    p.add_argument("--device-amplitude-polar", nargs="*", default=[],
                   help="models also run with head polar on amplitude-normalised windows in the device's heading frame")
    p.add_argument("--twist", nargs="*", default=[], help="pdr also run along the device's heading (heading twist)")
    p.add_argument("--heading-fusion", type=parse_hold, default=None,
                   help="also score every learned method with its speeds along the phone's heading (the hold's time "
                        "constant, s, or walk, live, grip: ckanio/eval/heading_fusion.py)")
    p.add_argument("--compass", action="store_true",
                   help="also score every method on oxiod-mag: CoreMotion's with its yaw drift read from the magnetometer")
    p.add_argument("--windows", type=window_arg, nargs="+", default=[None],
                   help="every learned method trained at each window, samples at 200 Hz (default: the preset's 200, "
                        "1 s): a setting of the method, its rows \"..., 2-s window\"")
    p.add_argument("--walks", type=int, default=30, help="synthetic walks of 120 s per world")
    p.add_argument("--epochs", type=int, default=None, help="epochs of 10,000 windows (default: 4, the round-two table's)")
    p.add_argument("--tune-lr", type=float, nargs="*", default=[],
                   help="LR grid: each learned method's LR by the study's rule on seed 0 (default: the preset's 1e-3)")
    p.add_argument("--val-windows", type=int, default=None, help="validate on this many evenly spaced windows")
    p.add_argument("--work", type=Path, default=ROOT / "sessions" / "_sim_to_real")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "sim_to_real.json")
    p.add_argument("--with", dest="earlier", type=Path, nargs="*", default=[],
                   help="earlier JSONs of this script at the same budget: their methods join the comparisons "
                        "(not retrained)")
    a = p.parse_args()
    if not REAL.is_dir():
        print(f"{REAL}: not found (the four OxIOD walks); nothing was run", file=sys.stderr)
        return 2
    budget = {"synthetic_walks": a.walks, "epochs": a.epochs or DEMO_EPOCHS, "windows_per_epoch": 10_000,
              "lr_grid": a.tune_lr or None, "val_windows": a.val_windows}
    try:  # checked before anything trains
        for world in a.worlds:
            world_config(world)
        earlier = [read_earlier(f, budget) for f in a.earlier]
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    peak = matmul_peak_gflops()
    t0 = time.monotonic()
    results = synthetic_runs(a.work, a.models, a.worlds, tuple(a.losses), tuple(a.seeds), not a.no_rig,
                             tuple(a.framed), a.walks, a.epochs, tuple(a.tune_lr), a.val_windows, tuple(a.amplitude),
                             tuple(a.polar), tuple(a.framed_polar),
                             {"device": tuple(a.device), "device+polar": tuple(a.device_polar),
                              "heading twist": tuple(a.twist), "amplitude+polar": tuple(a.amplitude_polar),
                              walk_amplitude_wrapper(a.walk_amplitude_horizon): tuple(a.walk_amplitude_polar),
                              "walk bounce+polar": tuple(a.walk_bounce_polar),
                              "device amplitude+polar": tuple(a.device_amplitude_polar)},
                             a.heading_fusion, a.compass, tuple(a.windows))
    if a.finetune:
        results.update(finetune_runs(a.work, a.finetune, a.worlds[-1], tuple(a.seeds), a.walks))
    for methods in earlier:
        results = merge_earlier(results, methods)
    out = {"date": time.strftime("%Y-%m-%d"), "matmul_peak_gflops": round(peak, 1),
           "matmul_peak_gflops_after": round(matmul_peak_gflops(), 1), "seconds": round(time.monotonic() - t0),
           "real_walks": REAL_RECORDED,
           "budget": budget, "methods": results, "with": [str(f) for f in a.earlier],
           "comparisons": comparisons(results)}
    a.out.write_text(json.dumps(stamp(out), indent=1))
    print(table(out))
    return 0


def read_earlier(path: Path, budget: dict) -> dict:
    """The methods of an earlier JSON of this script, each marked with the file it came from; ValueError naming the
    file when it cannot be read or was measured at another budget or on other real walks (its runs would not pair)."""
    try:
        d = json.loads(path.read_text())
        methods, theirs, walks = d["methods"], d["budget"], d["real_walks"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a sim_to_real JSON ({e})") from None
    if theirs != budget or walks != REAL_RECORDED:
        raise ValueError(f"{path}: measured at budget {theirs} on {walks}, not this run's {budget} on {REAL_RECORDED}")
    return {m: {**r, "from": path.name} for m, r in methods.items()}


def merge_earlier(results: dict, methods: dict) -> dict:
    """``results`` with an earlier run's methods added after them; a method this run measured keeps this run's row
    (standing still and PDR's closed form are the same in both)."""
    return {**results, **{m: r for m, r in methods.items() if m not in results}}


if __name__ == "__main__":
    sys.exit(main())
