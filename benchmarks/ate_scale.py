"""What the real walks' yaw-aligned ATE rewards: each method's path scaled, its speeds along the true direction, and
the distance walked so far (ckanio/eval/ate_scale.py).

    python benchmarks/ate_scale.py --method NAME FOLDER [FOLDER ...] [--method ...] [--out benchmarks/ate_scale.json]

A FOLDER is a `workbench infer RUN --data oxiod:...` folder (a fused one's velocities are along the phone's heading);
a method's folders are its seeds. Per folder and walk: the yaw-aligned ATE of its path scaled by s about its start
("own"; s = 0 is standing still, s = 1 the path as scored; s up to 2), of its speeds along the true walking direction scaled alike
("true_direction": the heading's part taken out), of the true velocities scaled alike ("truth": what a pure distance
error costs), the s of each one's minimum, and the RMS error of the distance walked so far. Then, seeds paired
(ckanio/study/stats.py; a one-folder method repeated over the other's seeds), every method against every other on
the ATE at s = 1 along the true direction and on the distance error. Reads only; about 20 s a folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402

COMPARED = ("true_direction_ate_m", "distance_rms_m", "ate_yaw_aligned_m")


def folder_rows(folder: Path) -> dict:
    """Per walk of one inference folder: ckanio.eval.ate_scale.walk_curves (the three ATE curves over SCALES, their
    minima, the distance error)."""
    from ckanio.eval.ate_scale import walk_curves
    from ckanio.storage.run_folder import read_config, read_predictions
    window = int(read_config(folder)["windows"]["window"])
    return {name: walk_curves(r, window) for name, r in read_predictions(folder).items()}


def walk_means(seeds: dict) -> dict:
    """Per walk over a method's seeds: the means of the compared figures, the range of each curve's best scale, and
    the truth's ATE scaled by 0.9 (a pure 10 % distance error; the same for every method)."""
    walks = sorted(set.intersection(*(set(x) for x in seeds.values())))
    out = {}
    for w in walks:
        rows = [seeds[s][w] for s in sorted(seeds)]
        at = rows[0]["scales"].index(0.9)
        out[w] = {k: float(np.mean([r[k] for r in rows])) for k in COMPARED}
        for key in ("own", "true_direction"):
            best = [r[key]["best_scale"] for r in rows]
            out[w][f"{key}_best_scale_min"], out[w][f"{key}_best_scale_max"] = min(best), max(best)
            out[w][f"{key}_best_ate_m"] = float(np.mean([r[key]["best_ate_m"] for r in rows]))
        out[w]["truth_ate_at_0.9_m"] = rows[0]["truth"]["ate_m"][at]
    return out


def grid(rows: dict, key: str, walks: list[str], seeds: list[str]) -> np.ndarray:
    """(seeds, walks) of ``key`` from a method's {seed: {walk: row}}; a one-folder method's row repeated."""
    return np.array([[rows[s if len(rows) > 1 else next(iter(rows))][w][key] for w in walks] for s in seeds])


def comparisons(methods: dict) -> list[dict]:
    """Every method of several seeds against every other of the same seeds or of one (repeated over them), walks x
    seeds (ckanio/study/stats.py)."""
    from ckanio.study.stats import paired_ratio
    out = []
    for a, ra in methods.items():
        if len(ra) < 2:
            continue
        seeds = sorted(ra)
        for b, rb in methods.items():
            if b == a or (len(rb) > 1 and sorted(rb) != seeds):
                continue
            walks = sorted(set.intersection(*(set(x) for x in [*ra.values(), *rb.values()])))
            for key in COMPARED:
                c = paired_ratio(grid(ra, key, walks, seeds), grid(rb, key, walks, seeds))
                out.append({"method": a, "baseline": b, "metric": key, "ratio": c.ratio, "ci_low": c.ci_low,
                            "ci_high": c.ci_high, "verdict": c.verdict, "n_walks": c.n_walks, "n_seeds": c.n_seeds_a})
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--method", nargs="+", action="append", required=True, metavar=("NAME", "FOLDER"),
                   help="a method's name, then its inference folders (one per seed)")
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "ate_scale.json")
    a = p.parse_args(argv)
    bad = [f for m in a.method for f in m[1:] if not (Path(f) / "predictions.h5").is_file()] + \
          [m[0] for m in a.method if len(m) < 2]
    if bad:
        print(f"not an inference folder with predictions.h5 (or a method without folders): {', '.join(bad)}; "
              "nothing was written", file=sys.stderr)
        return 2
    methods = {}
    for name, *folders in a.method:
        methods[name] = {str(k): folder_rows(Path(f)) for k, f in enumerate(folders)}
        for k, f in enumerate(folders):
            rows = methods[name][str(k)]
            print(f"{name} [{k}] {f}: " + "; ".join(
                f"{w} ATE {r['ate_yaw_aligned_m']:.2f} (best at s={r['own']['best_scale']:g}), along the true "
                f"direction {r['true_direction_ate_m']:.2f} (best at s={r['true_direction']['best_scale']:g}), "
                f"distance RMS {r['distance_rms_m']:.1f} m" for w, r in rows.items()), flush=True)
    from ckanio.eval.ate_scale import SCALES
    result = {"scales": list(SCALES), "methods": {n: {"folders": f, "walks": walk_means(methods[n]), "seeds": methods[n]}
                                                   for n, *f in a.method},
              "comparisons": comparisons(methods)}
    for c in result["comparisons"]:
        print(f"{c['method']} / {c['baseline']} on {c['metric']}: {c['ratio']:.2f} [{c['ci_low']:.2f}, "
              f"{c['ci_high']:.2f}] {c['verdict']}")
    a.out.write_text(json.dumps(stamp(result), indent=1) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
