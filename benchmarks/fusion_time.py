"""The heading fusion's time constant T, chosen on synthetic walks the runs never saw, then read on the real walks.

Heading fusion (ckanio/eval/heading_fusion.py) walks a model's speeds along the phone's own heading, turned by a hold
its directions give over about T seconds; T = 15 s was set by design (round six). Once a model's speeds are close
(round eight: the polar head on amplitude-normalised windows), what is left of the real walks' ATE is mostly the
hold's wander, and T sets it. This script picks T by a rule that does not look at the real walks:

    for each T of --times (s; "inf": the hold is the mean over the whole walk so far; "walk": one hold per walk,
                           the mean over all of it, offline; "live": inf's hold turning the positions as well;
                           "grip": one hold per grip, offline; "live-grip": live's hold started again at each
                           grip change, causal)
        each run: ``workbench infer RUN --data synthetic:FRESH --heading-fusion T``   FRESH: --walks hand-held walks
                                                                                   of 120 s of the runs' generator
                                                                                   version, seed 1 (unseen; --mixed:
                                                                                   in the world's own placements,
                                                                                   which change grip)
    T* = argmin over T of the runs' mean yaw-aligned ATE on FRESH
    the real walks: ``workbench infer RUN --data oxiod:REAL --heading-fusion T`` for every T, reported beside it

    python benchmarks/fusion_time.py --runs RUN ... [--times 5 15 50 150 inf] [--walks 12] [--mixed]
        [--out benchmarks/fusion_time.json]                  # about 1.5 min a run on 2 cores

Writes per T the synthetic and real yaw-aligned ATE and path ratio (per run; the real walks also per walk, the fresh
walks' ATE too), the runs' mean yaw-aligned ATE per T, T*, every other T against T* paired over the fresh walks x
runs, the same among the causal settings alone (not walk, grip: what a phone that streams can use), and the machine.
Needs ../shared/data/oxiod_handheld for the real rows (without it, only the synthetic ones).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402
from sim_to_real_report import fusion_label  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT.parent / "shared" / "data" / "oxiod_handheld"
KEYS = ("ate_yaw_aligned_m", "path_ratio")


def workbench(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "workbench", *args, "--quiet"], check=True, cwd=ROOT,
                   stdout=subprocess.DEVNULL)


def means(metrics: Path) -> dict:
    """{key: mean over the folder's sequences} of an eval/infer folder's metrics.json."""
    m = json.loads(metrics.read_text())["mean"]
    return {k: float(m[k]) for k in KEYS}


def choose(rows: dict[str, dict[str, dict]]) -> str:
    """The T (a key of ``rows``: {T: {run: {key: x}}}) of the lowest run-mean synthetic yaw-aligned ATE."""
    return min(rows, key=lambda T: np.mean([r["ate_yaw_aligned_m"] for r in rows[T].values()]))


def against_best(ate: dict[str, np.ndarray], best: str, key: str = "setting") -> list[dict]:
    """Every other setting's ATE (a key of ``ate``: {setting: (seeds or runs, walks) yaw-aligned ATE}) against
    ``best``'s, paired over the same walks and seeds (ckanio/study/stats.py's crossed interval; a tie holds 1)."""
    from ckanio.study.stats import paired_ratio
    out = []
    for w, a in ate.items():
        if w != best:
            c = paired_ratio(a, ate[best])
            out.append({key: w, "baseline": best, "ratio": c.ratio, "ci_low": c.ci_low, "ci_high": c.ci_high,
                        "verdict": c.verdict, "n_walks": c.n_walks, "n_seeds": c.n_seeds_a})
    return out


def causal_settings(times: list[str]) -> list[str]:
    """The settings of ``times`` (--times' words) that a stream can run: all but the offline holds (walk, grip)."""
    from ckanio.eval.heading_fusion import OFFLINE, parse_hold
    return [t for t in times if parse_hold(t) not in OFFLINE]


def generator_version(run: Path) -> int:
    """The generator version of the synthetic walks a run trained on (their manifest, synthetic.json)."""
    from ckanio.data.synthetic.generate import MANIFEST
    spec = json.loads((run / "config.json").read_text())["data"]["spec"]
    root = Path(spec.split(":", 1)[-1])
    return int(json.loads((root / MANIFEST).read_text())["generator_version"])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", type=Path, nargs="+", required=True)
    p.add_argument("--times", nargs="+", default=["5", "15", "50", "150", "inf"])
    p.add_argument("--walks", type=int, default=12)
    p.add_argument("--mixed", action="store_true",
                   help="fresh walks in the world's own placements (the phone put elsewhere every 15-45 s), "
                        "not hand-held")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "fusion_time.json")
    a = p.parse_args()
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.eval.heading_fusion import WORDS, hold_name, parse_hold
    from ckanio.storage.run_folder import read_metrics
    try:
        times = [parse_hold(t) for t in a.times]
        if not all(t in WORDS or t > 0 for t in times):
            raise ValueError(f"every time constant must be positive (or one of {', '.join(WORDS)})")
        versions = {generator_version(r) for r in a.runs}
    except (ValueError, OSError, KeyError) as e:
        print(f"fusion_time: {e}", file=sys.stderr)
        return 2
    if len(versions) != 1:
        print(f"--runs: trained on generator versions {sorted(versions)}; one version per call", file=sys.stderr)
        return 2
    version, t0 = versions.pop(), time.monotonic()
    synthetic: dict[str, dict] = {}
    real: dict[str, dict] = {}
    fresh_walks: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="ckanio-fusion-time-") as tmp:
        fresh = write_dataset(Path(tmp) / "fresh", a.walks, 1, SynthConfig.of(
            version, duration_s=120.0, **({} if a.mixed else {"placements": ("handheld",)})))
        for t_s, T in zip(a.times, times):
            synthetic[t_s], real[t_s], fresh_walks[t_s] = {}, {}, {}
            for run in a.runs:
                ev = Path(tmp) / f"{run.name}-fresh-{t_s}"
                workbench("infer", str(run), "--data", f"synthetic:{fresh}", "--heading-fusion", hold_name(T),
                          "--out", str(ev))
                synthetic[t_s][run.name] = means(ev / "metrics.json")
                fresh_walks[t_s][run.name] = {r["sequence"]: float(r["ate_yaw_aligned_m"]) for r in read_metrics(ev)}
                if REAL.is_dir():
                    inf = Path(tmp) / f"{run.name}-real-{t_s}"
                    workbench("infer", str(run), "--data", f"oxiod:{REAL}", "--heading-fusion", hold_name(T),
                              "--out", str(inf))
                    real[t_s][run.name] = {"mean": means(inf / "metrics.json"), "walks": {
                        r["sequence"]: {k: r[k] for k in KEYS} for r in read_metrics(inf)}}
            print((fusion_label(T) if T in WORDS else f"T {t_s} s")
                  + f": synthetic ATE {np.mean([r['ate_yaw_aligned_m'] for r in synthetic[t_s].values()]):.2f} m"
                  + (f", real ATE {np.mean([r['mean']['ate_yaw_aligned_m'] for r in real[t_s].values()]):.2f} m"
                     if real[t_s] else ""), flush=True)
    best = choose(synthetic)
    causal = causal_settings(a.times)
    best_causal = choose({t: synthetic[t] for t in causal}) if causal else None
    walks = sorted(next(iter(next(iter(fresh_walks.values())).values())))
    ate = {t: np.array([[rows[run][w] for w in walks] for run in sorted(rows)]) for t, rows in fresh_walks.items()}
    run_means = {"synthetic": {t: float(np.mean([r["ate_yaw_aligned_m"] for r in rows.values()]))
                               for t, rows in synthetic.items()},
                 "real": {t: float(np.mean([r["mean"]["ate_yaw_aligned_m"] for r in rows.values()]))
                          for t, rows in real.items() if rows}}
    out = {"date": time.strftime("%Y-%m-%d"), "version": version, "fresh_walks": a.walks, "times_s": a.times,
           "fresh_placements": "the world's own (mixed)" if a.mixed else "handheld",
           "synthetic": synthetic, "real": real, "run_mean_ate_yaw_aligned_m": run_means, "chosen_s": best,
           "against_chosen": against_best(ate, best), "fresh_walks_ate_yaw_aligned_m": fresh_walks,
           "causal_chosen_s": best_causal,
           "against_causal_chosen": against_best({t: ate[t] for t in causal}, best_causal) if causal else [],
           "seconds": round(time.monotonic() - t0, 1),
           "rule": "the lowest run-mean yaw-aligned ATE on the fresh synthetic walks"}
    print("chosen on the synthetic walks: " + (fusion_label(best) if best in WORDS else f"T = {best} s"
                                               + ("" if math.isfinite(float(best)) else " (the whole walk so far)")))
    for label, rows in (("chosen", out["against_chosen"]), ("the causal holds' choice", out["against_causal_chosen"])):
        for c in rows:
            print(f"  {c['setting']} against {label} {c['baseline']}: {c['ratio']:.2f} [{c['ci_low']:.2f}, "
                  f"{c['ci_high']:.2f}] {c['verdict']}")
    a.out.write_text(json.dumps(stamp(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
