"""Coverage of the comparison intervals (ckanio/study/stats.py) on planted crossed studies: walks x seeds,
method x walk effect sd 0.3 and method x seed effect sd 0.1 in log error (ckanio/study/planted.py).

    python benchmarks/interval_coverage.py [--studies 1000] [--boot 1000] [--out benchmarks/interval_coverage.json]

Prints, per interval method, seeds, walks and true ratio: coverage of the truth, how often 1 is excluded, and
the median half-width. Also the old (pre-2026-12-16) bootstrap, which drew walks afresh per seed slot, and each
walk over its seeds (``per_walk``: ckanio/study/per_walk.py) on planted walks of known per-walk truths.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from ckanio.study.planted import coverage, per_walk_coverage, planted_crossed  # noqa: E402


def old_bootstrap_coverage(n_studies: int, seeds: int, walks: int, ratio: float, n_boot: int) -> float:
    """The bootstrap before the fix: W walks drawn per seed slot (walk variation divided by S)."""
    rng, hold = np.random.default_rng(0), 0
    for i in range(n_studies):
        a, b = planted_crossed(rng, seeds, walks, ratio)
        r = np.random.default_rng(i)
        s = r.integers(0, seeds, size=(n_boot, seeds))
        w = r.integers(0, walks, size=(n_boot, seeds, walks))
        boot = a[s[:, :, None], w].mean(axis=(1, 2)) / b[s[:, :, None], w].mean(axis=(1, 2))
        lo, hi = np.quantile(boot, [0.025, 0.975])
        hold += lo <= ratio <= hi
    return hold / n_studies


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--studies", type=int, default=1000)
    p.add_argument("--boot", type=int, default=1000)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args()
    t0 = time.time()
    rows = []
    print(f"{'method':<10} {'seeds':>5} {'walks':>5} {'ratio':>5} {'coverage':>8} {'excl. 1':>8} {'half-w':>7}")
    for method in ("t", "bootstrap"):
        for seeds in (2, 3, 5):
            for walks in (10, 50):
                for ratio in (1.0, 0.8):
                    r = coverage(args.studies if method == "t" else args.studies // 2, seeds, walks, ratio, method,
                                 n_boot=args.boot)
                    rows.append(r)
                    print(f"{method:<10} {seeds:>5} {walks:>5} {ratio:>5.1f} {r['coverage']:>8.3f} "
                          f"{r['excludes_1']:>8.3f} {r['median_half_width']:>7.3f}", flush=True)
    old = {f"{s}x{w}": old_bootstrap_coverage(args.studies // 2, s, w, 1.0, args.boot) for s, w in ((3, 10), (5, 20))}
    print("old bootstrap (walks per seed slot), ratio 1.0: " + ", ".join(f"{k}: {v:.3f}" for k, v in old.items()))
    each = per_walk_rows(args.studies)
    print(f"{time.time() - t0:.0f} s, {time.strftime('%Y-%m-%d')}")
    if args.out:
        args.out.write_text(json.dumps({"date": time.strftime("%Y-%m-%d"), "rows": rows, "old_bootstrap": old,
                                        "per_walk": each}, indent=2))


def per_walk_rows(studies: int) -> list[dict]:
    """Each walk over its seeds (ckanio/study/per_walk.py) on planted walks of known truths (four, as OxIOD's):
    the coverage of each walk's interval, and how often "win on every walk" is claimed, where one walk is a true
    tie (a false claim: at most 5 %) and where every walk is truly 0.8 (power)."""
    print("each walk over its seeds: seeds, baseline, coverage, false 'win on every walk', power at 0.8")
    rows = []
    for fixed_b in (True, False):
        for seeds in (3, 5, 9):
            cov = per_walk_coverage(studies, seeds, [1.0, 0.8, 0.6, 1.2], fixed_b, seed=seeds)
            false = per_walk_coverage(studies, seeds, [1.0, 0.5, 0.5, 0.5], fixed_b, seed=seeds + 1)
            power = per_walk_coverage(studies, seeds, [0.8] * 4, fixed_b, seed=seeds + 2)
            rows.append({"seeds": seeds, "fixed_baseline": fixed_b, "studies": studies, "coverage": cov["coverage"],
                         "false_win_on_every_walk": false["win_on_every_walk"],
                         "power_win_on_every_walk_at_0_8": power["win_on_every_walk"]})
            print(f"{seeds:>5} {'fixed' if fixed_b else 'seeded':>8} {cov['coverage']:>8.3f} "
                  f"{false['win_on_every_walk']:>8.3f} {power['win_on_every_walk']:>8.3f}", flush=True)
    return rows


if __name__ == "__main__":
    main()
