"""A seed ensemble of the demo's method on the real walks, against one model, PDR along the twist and standing still
(ckanio/models/ensemble.py; docs/an-ensemble-of-seeds.md).

    python benchmarks/seed_ensemble.py --members RUN_0 ... RUN_8 --size 3 --pdr PDR_FOLDER \
        --data oxiod:../shared/data/oxiod_handheld --work sessions/_sim_to_real_demo --out benchmarks/seed_ensemble.json

The members (trained runs of one method, e.g. benchmarks/sim_to_real.py's seeds) are cut in order into groups of
``--size``; each group is one ensemble (``workbench ensemble``, into WORK/ensemble<size>-<first member>) and one
replicate of the ensemble method, so 9 members of size 3 give 3 independent replicates. Each ensemble and each member
is inferred on the real walks with one hold per walk (``workbench infer --heading-fusion walk``, into
FOLDER-oxiod-fusedwalk; kept and reused when there). Per walk: distance (path ratio) and yaw-aligned ATE of every
replicate and member, PDR's (``--pdr``: its inference folder along the twist) and standing still's. Also the other
form of the mean (the members' mean speed along the phone's heading, from their own folders: the mean of the speeds,
not of the velocity vectors). Then, walks x replicates (ckanio/study/stats.py: seeds paired where the counts agree,
else walks paired and seeds apart): the ensemble against PDR, standing still, one model and the speeds' mean; the
speeds' mean against one model (the ensemble's gain without its shorter vectors); and on the members' synthetic test
walks (each walk's ATE) the ensemble against one model. The size curve: each walk's ATE of every ensemble size from
1 to all the members, averaged over their subsets (recomputed from the members' folders, checked against the
ensembles built); ``--against NAME FOLDER...`` adds another method's inference
folders (its seeds), compared with the ensemble on the same walks, seeds apart. A replicate is 'below' a method of
other seed counts where it is below that method's mean over its seeds on the walk. Prints progress; a few minutes
per ensemble.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402

FUSED = "-oxiod-fusedwalk"
KEYS = ("path_ratio", "ate_yaw_aligned_m")


def scored(folder: Path) -> tuple[dict[str, dict], dict[str, dict]]:
    """An inference folder read once: ({walk: {path_ratio, ate_yaw_aligned_m, standing_still_ate_m}} from its
    metrics.csv, standing still from its predictions (the start held); its predictions.h5)."""
    from ckanio.eval.metrics import standing_still_metrics
    from ckanio.storage.run_folder import read_metrics, read_predictions
    preds = read_predictions(folder)
    out = {}
    for row in read_metrics(folder):
        p = preds[row["sequence"]]
        still = standing_still_metrics(p["p_gt"], p["t"])["ate_yaw_aligned_m"]
        out[row["sequence"]] = {**{k: float(row[k]) for k in KEYS}, "standing_still_ate_m": float(still)}
    return out, preds


def inferred(run: Path, data: str) -> Path:
    """RUN-oxiod-fusedwalk: the run on ``data`` with one hold per walk (inferred when absent)."""
    from ckanio.deploy.infer import infer_dataset
    out = run.with_name(run.name + FUSED)
    if not (out / "metrics.csv").is_file():
        print(f"  $ workbench infer {run} --data {data} --heading-fusion walk --out {out}", flush=True)
        infer_dataset(run, data, out, quiet=True, heading_fusion_s="walk")
    return out


def ensemble_of(members: list[Path], work: Path) -> Path:
    """WORK/ensemble<M>-<first member's name>, built when absent (and checked to hold these members when there)."""
    from ckanio.engine.ensemble import build_ensemble
    out = work / f"ensemble{len(members)}-{members[0].name}"
    if (out / "metrics.csv").is_file():
        held = [m["run"] for m in json.loads((out / "config.json").read_text())["ensemble"]["members"]]
        if held != [str(m.resolve()) for m in members]:
            raise SystemExit(f"{out} holds another ensemble ({held}); remove it or choose another --work")
        return out
    print(f"  $ workbench ensemble {' '.join(map(str, members))} --out {out}", flush=True)
    build_ensemble(members, out, quiet=True)
    return out


def speed_mean(preds: list[dict], window: int) -> dict[str, dict]:
    """The other form: per walk the members' mean speed along the phone's heading (each member's fused folder keeps its
    own velocities and hold; one hold per walk makes the ATE blind to the hold, so the first member's is used)."""
    out = {}
    for w, r in preds[0].items():
        psi = np.arctan2(r["v_pred"][:, 1], r["v_pred"][:, 0])  # the phone's heading turned by the hold
        speed = np.mean([np.hypot(p[w]["v_model"][:, 0], p[w]["v_model"][:, 1]) for p in preds], 0)
        out[w] = integrated(r, np.stack([speed * np.cos(psi), speed * np.sin(psi)], 1), window)
    return out


def mean_of(preds: list[dict], idx: tuple[int, ...], window: int) -> dict[str, float]:
    """{walk: yaw-aligned ATE} of the members ``idx``'s mean velocity walked with one hold per walk, from their fused
    folders' own velocities (``v_model``; the phone's heading from the first's): what their ensemble scores, without
    building it (main checks it against the built ones)."""
    from ckanio.eval.heading_fusion import fuse_heading, fused_phone_heading
    out = {}
    for w, r in preds[idx[0]].items():
        psi = fused_phone_heading(r["v_pred"], r["heading_hold"])
        v, _ = fuse_heading(np.mean([preds[i][w]["v_model"] for i in idx], 0), psi, r["t_window"], "walk")
        out[w] = integrated(r, v, window)["ate_yaw_aligned_m"]
    return out


def integrated(r: dict, v: np.ndarray, window: int) -> dict[str, float]:
    """{path_ratio, ate_yaw_aligned_m} of window velocities ``v`` (K, 2) integrated by the evaluation's own
    ckanio/eval/integrate.py on walk ``r`` of predictions.h5 (its every frame's time and window starts)."""
    from ckanio.eval.integrate import integrate_velocity
    from ckanio.eval.metrics import trajectory_metrics
    _, pos = integrate_velocity(r["t_features"], r["window_start"], window, v, r["p_gt"][0])
    m = trajectory_metrics(pos, r["p_gt"], 200.0)
    return {k: float(m[k]) for k in KEYS}


def size_curve(preds: list[dict], walks: list[str], window: int, most: int = 30) -> dict:
    """Per ensemble size k = 1..M: each walk's ATE averaged over the k-member subsets of the M members (their
    predictions ``preds``; every subset, or ``most`` drawn with seed 0 where there are more)."""
    import itertools
    rng, out = np.random.default_rng(0), {}
    for k in range(1, len(preds) + 1):
        subsets = list(itertools.combinations(range(len(preds)), k))
        if len(subsets) > most:
            subsets = [subsets[i] for i in sorted(rng.choice(len(subsets), most, replace=False))]
        rows = [mean_of(preds, c, window) for c in subsets]
        per_walk = {w: float(np.mean([r[w] for r in rows])) for w in walks}
        out[str(k)] = {"subsets": len(subsets), "walks": per_walk, "mean_ate_m": float(np.mean(list(per_walk.values())))}
    return out


def synthetic_ate(run: Path) -> list[float]:
    """The ATE (m, Table 1's convention) of a run on each of its synthetic test walks, in its metrics.csv's order."""
    from ckanio.storage.run_folder import read_metrics
    return [float(r["ate_m"]) for r in read_metrics(run)]


def grid(rows: list[dict], walks: list[str], key: str) -> np.ndarray:
    return np.array([[r[w][key] for w in walks] for r in rows])


def compare(name: str, a: np.ndarray, b: np.ndarray, pair_seeds: bool = True, walks: list[str] | None = None) -> dict:
    """a / b over walks x seeds; a deterministic b of one row (PDR, standing still) repeated over a's seeds, as
    benchmarks/sim_to_real_report.py does; ``pair_seeds=False`` for two methods whose seeds have nothing in common.
    With ``walks`` (their names) also each walk over its seeds (ckanio/study/per_walk.py; b of one row fixed)."""
    from ckanio.study.per_walk import per_walk
    from ckanio.study.stats import paired_ratio
    fixed = len(b) == 1 and len(a) > 1
    each = per_walk(a, b, walks, fixed_b=fixed, pair_seeds=pair_seeds).to_dict() if walks is not None else None
    b = np.repeat(b, len(a), 0) if len(b) == 1 else b
    c = paired_ratio(a, b, pair_seeds=pair_seeds)
    return {"comparison": name, "ratio": c.ratio, "ci_low": c.ci_low, "ci_high": c.ci_high, "verdict": c.verdict,
            "n_walks": c.n_walks, "n_seeds": [c.n_seeds_a, c.n_seeds_b], "seeds_paired": bool(c.paired_seeds),
            "below_on_every_walk_and_replicate": bool((a < (b.mean(0) if len(b) != len(a) else b)).all()),
            **({"per_walk": each} if each else {})}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--members", nargs="+", type=Path, required=True, help="trained runs of one method, in order")
    p.add_argument("--size", type=int, default=3, help="members per ensemble")
    p.add_argument("--pdr", type=Path, required=True, help="PDR along the twist: its inference folder on the walks")
    p.add_argument("--data", default="oxiod:../shared/data/oxiod_handheld")
    p.add_argument("--work", type=Path, required=True, help="where the ensembles go")
    p.add_argument("--against", nargs="+", action="append", default=[], metavar=("NAME", "FOLDER"),
                   help="another method: its name, then its inference folders on the walks (one per seed), compared "
                        "with the ensemble on the same walks, seeds apart")
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "seed_ensemble.json")
    a = p.parse_args(argv)
    if a.size < 2 or len(a.members) < 2 * a.size or len(a.members) % a.size:
        print(f"--members must be a multiple (at least 2) of --size {a.size}, got {len(a.members)}; "
              "nothing was written", file=sys.stderr)
        return 2
    folders = [str(a.pdr), *(f for m in a.against for f in m[1:])]
    bad = [str(m) for m in a.members if not (m / "checkpoint.pt").is_file()] + \
          [f for f in folders if not (Path(f) / "metrics.csv").is_file()] + [m[0] for m in a.against if len(m) < 2]
    if bad:
        print(f"not a trained run / an inference folder: {', '.join(bad)}; nothing was written", file=sys.stderr)
        return 2
    groups = [a.members[i:i + a.size] for i in range(0, len(a.members), a.size)]
    singles, single_folders, preds = [], [], []
    for k, m in enumerate(a.members):
        single_folders.append(inferred(m, a.data))
        rows, walk_preds = scored(single_folders[-1])
        singles.append(rows)
        preds.append(walk_preds)
        print(f"one model [{k}] {m.name}: " + ", ".join(f"{w} {r['path_ratio']:.2f} / {r['ate_yaw_aligned_m']:.2f} m"
                                                        for w, r in singles[-1].items()), flush=True)
    from ckanio.storage.run_folder import read_config
    window = int(read_config(single_folders[0])["windows"]["window"])   # one method's: every member's
    ensembles, folders, means, synthetic = [], [], [], []
    for g, members in enumerate(groups):
        run = ensemble_of(members, a.work)
        folders.append(inferred(run, a.data))
        ensembles.append(scored(folders[-1])[0])
        means.append(speed_mean(preds[g * a.size:(g + 1) * a.size], window))
        synthetic.append(synthetic_ate(run))
        print(f"ensemble [{g}] of {', '.join(m.name for m in members)}: " + ", ".join(
            f"{w} {r['path_ratio']:.2f} / {r['ate_yaw_aligned_m']:.2f} m" for w, r in ensembles[-1].items()),
            flush=True)
    pdr = scored(a.pdr)[0]
    walks = sorted(set.intersection(*(set(r) for r in [*ensembles, *singles, pdr])))
    ate = "ate_yaw_aligned_m"
    shorter = {w: [float(np.mean([singles[g * a.size + k][w]["path_ratio"] for k in range(a.size)])
                         - ensembles[g][w]["path_ratio"]) for g in range(len(groups))] for w in walks}
    e, s, m = grid(ensembles, walks, ate), grid(singles, walks, ate), grid(means, walks, ate)
    still = np.array([[pdr[w]["standing_still_ate_m"] for w in walks]])
    single_synth = np.array([synthetic_ate(r) for r in a.members])
    result = {
        "members": [str(x) for x in a.members], "size": a.size, "data": a.data, "pdr": str(a.pdr), "walks": walks,
        "methods": {
            f"ensemble of {a.size}": {"folders": [str(f) for f in folders], "replicates": ensembles,
                                      "synthetic_test_ate_m": synthetic,
                                      "synthetic_test_mean_ate_m": float(np.mean(synthetic))},
            f"ensemble of {a.size}, the speeds' mean": {"replicates": means},
            "one model": {"folders": [str(f) for f in single_folders], "seeds": singles,
                          "synthetic_test_ate_m": single_synth.tolist(),
                          "synthetic_test_mean_ate_m": float(single_synth.mean())},
            "pdr along the twist": {"walks": pdr},
        },
        "walks_summary": {w: {
            "ensemble_ate_m": float(e[:, i].mean()),
            "ensemble_ate_range_m": [float(e[:, i].min()), float(e[:, i].max())],
            "ensemble_path_ratio_range": [min(r[w]["path_ratio"] for r in ensembles),
                                          max(r[w]["path_ratio"] for r in ensembles)],
            "members_minus_ensemble_path_ratio_range": [min(shorter[w]), max(shorter[w])],
            "one_model_ate_m": float(s[:, i].mean()),
            "one_model_ate_range_m": [float(s[:, i].min()), float(s[:, i].max())],
            "speed_mean_ate_m": float(m[:, i].mean()),
            "replicates_above_pdr": int((e[:, i] > pdr[w][ate]).sum()),
            "one_model_seeds_above_pdr": int((s[:, i] > pdr[w][ate]).sum()),
            "pdr_ate_m": pdr[w][ate], "pdr_path_ratio": pdr[w]["path_ratio"],
            "standing_still_ate_m": float(still[0, i]),
        } for i, w in enumerate(walks)},
        "comparisons": [
            compare(f"ensemble of {a.size} / PDR along the twist", e, grid([pdr], walks, ate)),
            compare(f"ensemble of {a.size} / standing still", e, still),
            compare(f"ensemble of {a.size} / one model", e, s),
            compare(f"ensemble of {a.size} / the speeds' mean", e, m),
            compare(f"the speeds' mean of {a.size} / one model", m, s),
            compare(f"ensemble of {a.size} / one model, on their synthetic test walks (ATE)", np.array(synthetic),
                    single_synth),
        ],
    }
    check = max(abs(mean_of(preds, tuple(range(g * a.size, (g + 1) * a.size)), window)[w] - ensembles[g][w][ate])
                for g in range(len(groups)) for w in walks)
    result["size_curve"] = {"sizes": size_curve(preds, walks, window), "pdr_mean_ate_m": float(np.mean(
        [pdr[w][ate] for w in walks])), "recomputed_minus_built_max_m": check}
    print("ATE by ensemble size (mean over walks and subsets): " + ", ".join(
        f"{k}: {v['mean_ate_m']:.2f}" for k, v in result["size_curve"]["sizes"].items())
          + f" (PDR {result['size_curve']['pdr_mean_ate_m']:.2f}; recomputed against built: {check:.1e} m)")
    for name, *others in a.against:
        rows = [scored(Path(f))[0] for f in others]
        result["methods"][name] = {"folders": others, "seeds": rows,
                                   "walks": {w: {k: float(np.mean([r[w][k] for r in rows])) for k in KEYS}
                                             for w in walks}}
        result["comparisons"].append(compare(f"ensemble of {a.size} / {name}", e, grid(rows, walks, ate),
                                             pair_seeds=False))
    for c in result["comparisons"]:
        print(f"{c['comparison']}: {c['ratio']:.2f} [{c['ci_low']:.2f}, {c['ci_high']:.2f}] {c['verdict']}"
              f"{'; below on every walk and replicate' if c['below_on_every_walk_and_replicate'] else ''}")
    a.out.write_text(json.dumps(stamp(result), indent=1) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
