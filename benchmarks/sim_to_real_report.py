"""What benchmarks/sim_to_real.py writes after its runs: the comparisons in its JSON (every seeded method against
standing still, PDR's closed form and each other, seeds paired) and the markdown table it prints."""

from __future__ import annotations

import numpy as np

from ckanio.eval.heading_fusion import GRIP, LIVE, LIVE_GRIP, WALK


def fusion_label(fusion: float | str) -> str:
    """A fused row's method, after the model's: "heading fusion 15 s", "heading fusion, one hold per walk" or
    "heading fusion, live hold" (", one hold per grip", ", live hold per grip")."""
    if fusion in (WALK, GRIP):
        return f"heading fusion, one hold per {fusion}"
    if fusion == LIVE_GRIP:
        return "heading fusion, live hold per grip"
    return "heading fusion, live hold" if fusion == LIVE else f"heading fusion {fusion:g} s"


def comparisons(methods: dict) -> list[dict]:
    """Every method trained over several seeds against standing still, PDR's closed forms (seed-free: their one
    row is repeated, so the seed part of the interval is the method's own) and, seeds paired, every other such
    method: the ratio of mean yaw-aligned ATE over the real walks (walks x seeds; ckanio/study/stats.py's t
    interval, a tie when it holds 1), and the path ratio's seed range per walk."""
    from ckanio.study.stats import paired_ratio
    seeded = {m: r for m, r in methods.items() if len(r.get("seeds", {})) >= 3}
    fixed = {m: r for m, r in methods.items()  # PDR as built and along the device's heading (heading twist)
             if m == "standing still" or (m.startswith(("pdr / ", "pdr + ")) and "seeds" not in r)}

    def grid(r: dict, key: str, walks: list[str], seeds: list[str]) -> np.ndarray:
        """(seeds, walks) of ``key``; a seed-free method's one row repeated."""
        if "seeds" not in r:
            return np.repeat([[r["walks"][w][key] for w in walks]], len(seeds), 0)
        return np.array([[r["seeds"][s][w][key] for w in walks] for s in seeds])
    out = []
    for name, r in seeded.items():
        walks, seeds = sorted(r["walks"]), sorted(r["seeds"])
        a = grid(r, "ate_yaw_aligned_m", walks, seeds)
        others = [(b, grid(m, "ate_yaw_aligned_m", walks, seeds)) for b, m in fixed.items()]
        others += [(b, grid(m, "ate_yaw_aligned_m", walks, seeds))
                   for b, m in seeded.items() if b != name and sorted(m["seeds"]) == seeds]
        for base, b in others:
            c = paired_ratio(a, b)
            out.append({"method": name, "baseline": base, "metric": "ate_yaw_aligned_m", "ratio": c.ratio,
                        "ci_low": c.ci_low, "ci_high": c.ci_high, "verdict": c.verdict, "n_walks": c.n_walks,
                        "n_seeds": c.n_seeds_a})
        paths = grid(r, "path_ratio", walks, seeds)
        out.append({"method": name, "metric": "path_ratio", "walks": walks, "mean": paths.mean(0).tolist(),
                    "min": paths.min(0).tolist(), "max": paths.max(0).tolist(),
                    "walks_in_0.85_1.15": int(((paths.mean(0) >= 0.85) & (paths.mean(0) <= 1.15)).sum())})
    return out


def table(out: dict) -> str:
    walks = sorted(next(iter(out["methods"].values()))["walks"])
    lines = ["| method | " + " | ".join(f"{w} ratio / ATE-yaw m" for w in walks) + " |",
             "|---|" + "---|" * len(walks)]
    for name, r in out["methods"].items():
        cells = [f"{r['walks'][w]['path_ratio']:.2f} / {r['walks'][w]['ate_yaw_aligned_m']:.1f}" if w in r["walks"] else "-"
                 for w in walks]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
