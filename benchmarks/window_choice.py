"""A method's window, chosen on synthetic walks its runs never saw (its real-walk rows are sim_to_real.py's).

The amplitude-normalised model (ckanio/models/amplitude.py) has no step amplitude to read its speed from: what is left
is the gait's timing and shape, and a 1-s window holds one or two steps of it (round ten, docs/one-hold-per-walk.md).
benchmarks/sim_to_real.py ``--windows`` trains the same method at several windows (runs TAG, TAG-w400, TAG-w800 and
their seeds, TAG-s1 ...); this script picks the window by a rule that does not look at the real walks, as
fusion_time.py picks the heading fusion's hold:

    for each window W of --windows, each seed S of --seeds:
        ``workbench infer RUN(W, S) --data synthetic:FRESH --heading-fusion HOLD``   FRESH: --walks hand-held walks of
                                                                                 120 s of the runs' generator
                                                                                 version, seed 1 (unseen)
    W* = argmin over W of the mean yaw-aligned ATE over FRESH x seeds
    and, paired over the fresh walks x seeds (ckanio/study/stats.py), every window against W*

    python benchmarks/window_choice.py --tag ckanio-amp-polar-v6-speed-heading --windows 200 400 800 \
        --seeds 0 1 2 3 4 [--hold walk] [--walks 12] [--work sessions/_sim_to_real] \
        [--out benchmarks/window_choice.json]
        # about 15 s a run on 2 cores

Writes per window each seed's per-walk figures on FRESH (yaw-aligned ATE, path ratio, and speed_cues.py's speed
tracking: the correlation and slope of 10-s block speeds, estimated against true), their means, W*, the comparisons
against W*, and the machine. The real walks' rows are sim_to_real.py's (same runs).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fusion_time import against_best, generator_version, workbench  # noqa: E402  (paired; the version; the CLI)
from machine import stamp  # noqa: E402
from sim_to_real_methods import window_arg, window_tag  # noqa: E402  (the run folders' names)
from speed_cues import speed_tracking  # noqa: E402  (10-s blocks: does the estimate follow the walker?)

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("ate_yaw_aligned_m", "path_ratio")


def run_name(tag: str, window: int | None, seed: int) -> str:
    """sim_to_real.py's run folder of ``tag`` at ``window`` (None: the preset's) and ``seed``."""
    return tag + window_tag(window) + ("" if seed == 0 else f"-s{seed}")


def choose(ate: dict[str, np.ndarray]) -> str:
    """The window (a key of ``ate``: {window: (seeds, walks) yaw-aligned ATE}) of the lowest mean."""
    return min(ate, key=lambda w: float(np.mean(ate[w])))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tag", required=True, help="the method's seed-0 run folder at the preset's window (under --work)")
    p.add_argument("--windows", nargs="+", default=["200", "400", "800"], help="windows in samples at 200 Hz")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--hold", default="walk", help="the heading fusion every run is scored with (workbench infer)")
    p.add_argument("--walks", type=int, default=12)
    p.add_argument("--work", type=Path, default=ROOT / "sessions" / "_sim_to_real")
    p.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "window_choice.json")
    a = p.parse_args()
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    from ckanio.eval.heading_fusion import WORDS, hold_name, parse_hold
    from ckanio.storage.run_folder import read_metrics, read_predictions
    try:
        try:
            hold = hold_name(parse_hold(a.hold))
        except ValueError:
            raise ValueError(f"--hold {a.hold!r}: a time constant in seconds or one of {', '.join(WORDS)}") from None
        windows = {w: window_arg(w) for w in a.windows}
        runs = {w: [a.work / run_name(a.tag, n, s) for s in a.seeds] for w, n in windows.items()}
        missing = [str(r) for rs in runs.values() for r in rs if not (r / "metrics.json").exists()]
        if missing:
            raise ValueError(f"not trained (benchmarks/sim_to_real.py --windows trains them): {', '.join(missing)}")
        versions = {generator_version(r) for rs in runs.values() for r in rs}
        if len(versions) != 1:
            raise ValueError(f"the runs were trained on generator versions {sorted(versions)}; one version per call")
    except (ValueError, OSError, KeyError, argparse.ArgumentTypeError) as e:
        print(f"window_choice: {e}", file=sys.stderr)
        return 2
    version, t0 = versions.pop(), time.monotonic()
    rows: dict[str, dict[str, dict]] = {}
    ate: dict[str, np.ndarray] = {}
    with tempfile.TemporaryDirectory(prefix="ckanio-window-choice-") as tmp:
        fresh = write_dataset(Path(tmp) / "fresh", a.walks, 1,
                              SynthConfig.of(version, duration_s=120.0, placements=("handheld",)))
        for w, rs in runs.items():
            rows[w] = {}
            for seed, run in zip(a.seeds, rs):
                ev = Path(tmp) / f"{run.name}-fresh"
                workbench("infer", str(run), "--data", f"synthetic:{fresh}", "--heading-fusion", hold, "--out", str(ev))
                tracking = speed_tracking(read_predictions(ev))
                rows[w][str(seed)] = {r["sequence"]: {**{k: float(r[k]) for k in KEYS},
                                                      **{f"speed_tracking_{k}": tracking[r["sequence"]][k]
                                                         for k in ("corr", "slope")}} for r in read_metrics(ev)}
            walks = sorted(rows[w][str(a.seeds[0])])
            ate[w] = np.array([[rows[w][str(s)][x]["ate_yaw_aligned_m"] for x in walks] for s in a.seeds])
            print(f"window {w}: synthetic ATE {ate[w].mean():.2f} m over {len(walks)} fresh walks x "
                  f"{len(a.seeds)} seeds", flush=True)
    best = choose(ate)
    out = {"date": time.strftime("%Y-%m-%d"), "tag": a.tag, "version": version, "hold": hold, "seeds": a.seeds,
           "fresh_walks": a.walks, "fresh_placements": "handheld", "windows": a.windows, "fresh": rows,
           "mean_ate_yaw_aligned_m": {w: float(x.mean()) for w, x in ate.items()},
           "mean_path_ratio": {w: float(np.mean([[r["path_ratio"] for r in s.values()] for s in rows[w].values()]))
                               for w in rows},
           "mean_speed_tracking": {w: {k: float(np.mean([[r[f"speed_tracking_{k}"] for r in s.values()]
                                                          for s in rows[w].values()])) for k in ("corr", "slope")}
                                   for w in rows},
           "chosen": best, "against_chosen": against_best(ate, best, "window"), "seconds": round(time.monotonic() - t0, 1),
           "rule": "the lowest mean yaw-aligned ATE over the fresh synthetic walks x seeds"}
    print(f"chosen on the synthetic walks: window {best}")
    for c in out["against_chosen"]:
        print(f"  window {c['window']} / {best}: {c['ratio']:.2f} [{c['ci_low']:.2f}, {c['ci_high']:.2f}] "
              f"{c['verdict']}")
    a.out.write_text(json.dumps(stamp(out), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
