"""Trained runs read at rotations about gravity, on the real walks: each seed alone and the same seed read at K turns
(ckanio/models/ensemble.py ``rotations``; docs/read-at-every-heading.md), against PDR along the twist and standing
still.

    python benchmarks/rotations.py --runs RUN_0 RUN_1 RUN_2 --rotations 4 8 --pdr PDR_FOLDER \
        --data oxiod:../shared/data/oxiod_handheld --work sessions/_rotations --out benchmarks/rotations.json

Per run and K: ``workbench ensemble RUN --rotations K --out WORK/rot<K>-<run's name>`` (scored on the run's synthetic
test split as it is built), and each run and each of those inferred on the real walks with one hold per walk
(FOLDER-oxiod-fusedwalk; kept and reused when there). Per walk and folder: the distance (path ratio), the yaw-aligned
ATE, the ATE of its speeds along the true walking direction and its direction bias |c| (m/s; both
ckanio/eval/ate_scale.py: the part of the speed error that follows where in the world the walker heads), and c fitted
on each half of the walk apart (a bias of the model's, not chance, is the same in both). Then, walks x
seeds paired (ckanio/study/stats.py): each K against the runs alone on the ATE, on the speeds' ATE and on the
synthetic test walks' ATE, and against PDR along the twist and standing still; those two also each walk over its
seeds (``per_walk``: ckanio/study/per_walk.py, the walk held fixed, PDR and standing still without seed).

With ``--mirrors`` each K is also read at its turns and their mirrors (``workbench ensemble RUN --rotations K
--mirrors``, WORK/rot<K>m-<run's name>), compared with the same K's turns alone.

The K a user should take is chosen on the synthetic test walks only, the rule fixed before the real walks were read:
the smallest K whose mean synthetic test ATE is within 1 % of the lowest K's (``chosen_rotations``), then compared
with each other K on the real walks and the synthetic ones, and against PDR over each block of 3 seeds in order
(``three_seed_blocks``: the issue's bar is stated over 3 seeds); and how many walks like these a pooled win
against PDR would take at the ratio seen (``pooled_win_needs``). Prints
progress; about 2 minutes per run and K on 2 cores (K forward passes a window).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from machine import stamp  # noqa: E402
from seed_ensemble import compare, grid, inferred, scored, synthetic_ate  # noqa: E402

WITHIN = 0.01
"""The rule's tolerance: a K within 1 % of the best mean synthetic test ATE is as good."""


def rotated(run: Path, k: int, work: Path, mirrors: bool = False) -> Path:
    """WORK/rot<K>[m]-<run's name>: ``run`` read at ``k`` rotations (and their mirrors), built when absent (checked to
    be it when there)."""
    from ckanio.engine.ensemble import build_ensemble
    out = work / f"rot{k}{'m' if mirrors else ''}-{run.name}"
    if (out / "metrics.csv").is_file():
        config = json.loads((out / "config.json").read_text())
        held = [m["run"] for m in config["ensemble"]["members"]]
        args = config["model"]["args"]
        if held != [str(run.resolve())] or args.get("rotations") != k or args.get("mirrors", False) != mirrors:
            raise SystemExit(f"{out} holds another model ({held}); remove it or choose another --work")
        return out
    print(f"  $ workbench ensemble {run} --rotations {k}{' --mirrors' if mirrors else ''} --out {out}", flush=True)
    build_ensemble([run], out, quiet=True, rotations=k, mirrors=mirrors)
    return out


def speed_rows(folder: Path, preds: dict | None = None) -> dict[str, dict]:
    """Per walk of an inference folder (its predictions, read here unless given): the ATE of its speeds along the true
    direction and its direction bias |c|."""
    from ckanio.eval.ate_scale import direction_bias, walk_curves
    from ckanio.storage.run_folder import read_config, read_predictions
    window = int(read_config(folder)["windows"]["window"])
    out = {}
    for name, r in (preds if preds is not None else read_predictions(folder)).items():
        c = direction_bias(r["v_pred"], r["v_gt"])
        half = len(r["v_pred"]) // 2
        halves = [direction_bias(r["v_pred"][sl], r["v_gt"][sl]) for sl in (slice(0, half), slice(half, None))]
        out[name] = {"true_direction_ate_m": walk_curves(r, window, scales=(1.0,), truth=False)["true_direction_ate_m"],
                     "direction_bias_m_s": float(np.hypot(*c)), "direction_bias_xy_m_s": [float(x) for x in c],
                     "direction_bias_halves_xy_m_s": [[float(x) for x in h] for h in halves]}
    return out


def method_rows(folders: list[Path]) -> list[dict]:
    """Per seed: {walk: path ratio, ATE, standing still, the speeds' ATE, direction bias}."""
    rows = []
    for f in folders:
        scores, preds = scored(f)                      # one read of the folder's predictions for both
        speeds = speed_rows(f, preds)
        rows.append({w: {**scores[w], **speeds[w]} for w in scores})
    return rows


def cosine(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))


def bias_agreement(rows: list[dict], walks: list[str]) -> dict:
    """How alike the direction biases are: the median cosine between a walk's two halves (over seeds x walks) and
    between two seeds on one walk (over walks x pairs of seeds; None for one seed)."""
    halves = [cosine(*r[w]["direction_bias_halves_xy_m_s"]) for r in rows for w in walks]
    pairs = [cosine(rows[i][w]["direction_bias_xy_m_s"], rows[j][w]["direction_bias_xy_m_s"])
             for w in walks for i in range(len(rows)) for j in range(i + 1, len(rows))]
    return {"halves_cos_median": float(np.median(halves)),
            "seeds_cos_median": float(np.median(pairs)) if pairs else None}


def chosen(synthetic: dict[int, float]) -> int:
    """The smallest K whose mean synthetic test ATE is within WITHIN of the lowest (module doc)."""
    best = min(synthetic.values())
    return min(k for k, v in synthetic.items() if v <= best * (1 + WITHIN))


def pooled_win_needs(a: np.ndarray, b: np.ndarray) -> dict:
    """Walks like these (at the seeds given) for the pooled interval to exclude 1 at the ratio seen: stats.walks_needed
    from the study's own variance parts (V_walk / W + V_seed / S); None where more walks cannot get there."""
    from ckanio.study.stats import variance_parts, walks_needed
    ratio = float(a.mean() / b.mean())
    v_walk, v_seed = variance_parts(a, b)
    need = walks_needed(1 / ratio - 1, v_walk, v_seed, len(a)) if ratio < 1 else None
    return {"ratio": ratio, "seeds": len(a), "walks_now": a.shape[1], "v_walk": v_walk, "v_seed": v_seed, "walks": need}


def summary(rows: list[dict], walks: list[str]) -> dict:
    keys = ("path_ratio", "ate_yaw_aligned_m", "true_direction_ate_m", "direction_bias_m_s")
    return {w: {**{k: float(np.mean([r[w][k] for r in rows])) for k in keys},
                "ate_range_m": [min(r[w]["ate_yaw_aligned_m"] for r in rows),
                                max(r[w]["ate_yaw_aligned_m"] for r in rows)],
                "path_ratio_range": [min(r[w]["path_ratio"] for r in rows), max(r[w]["path_ratio"] for r in rows)]}
            for w in walks}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--runs", nargs="+", type=Path, required=True, help="trained runs of one method (its seeds)")
    p.add_argument("--rotations", nargs="+", type=int, default=[8], help="the K to read each run at (2 or more)")
    p.add_argument("--mirrors", action="store_true",
                   help="also read each K's turns and their mirrors (against the turns alone, same K)")
    p.add_argument("--pdr", type=Path, required=True, help="PDR along the twist: its inference folder on the walks")
    p.add_argument("--data", default="oxiod:../shared/data/oxiod_handheld")
    p.add_argument("--work", type=Path, required=True, help="where the rotated runs go")
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "rotations.json")
    a = p.parse_args(argv)
    bad = [str(r) for r in a.runs if not (r / "checkpoint.pt").is_file()]
    bad += [str(a.pdr)] if not (a.pdr / "metrics.csv").is_file() else []
    if bad or min(a.rotations) < 2:
        why = (f"not a trained run / an inference folder: {', '.join(bad)}" if bad else
               f"--rotations must each be 2 or more, got {a.rotations}")
        print(f"{why}; nothing was written", file=sys.stderr)
        return 2
    a.work.mkdir(parents=True, exist_ok=True)
    alone = method_rows([inferred(r, a.data) for r in a.runs])
    pdr, pdr_preds = scored(a.pdr)
    walks = sorted(set.intersection(*(set(r) for r in [*alone, pdr])))
    ate, speed = "ate_yaw_aligned_m", "true_direction_ate_m"
    still = np.array([[pdr[w]["standing_still_ate_m"] for w in walks]])
    synth_alone = np.array([synthetic_ate(r) for r in a.runs])
    result = {"runs": [str(r) for r in a.runs], "data": a.data, "pdr": str(a.pdr), "walks": walks, "within": WITHIN,
              "methods": {"alone": {"seeds": alone, "walks": summary(alone, walks),
                                    "direction_bias_agreement": bias_agreement(alone, walks),
                                    "synthetic_test_mean_ate_m": float(synth_alone.mean())},
                          "pdr along the twist": {"walks": pdr, "speeds": speed_rows(a.pdr, pdr_preds)}},
              "comparisons": [compare("alone / PDR along the twist", grid(alone, walks, ate), grid([pdr], walks, ate),
                                      walks=walks),
                              compare("alone / standing still", grid(alone, walks, ate), still, walks=walks)]}
    synthetic, read = {}, {}
    for k, mirrors in [(k, m) for k in sorted(set(a.rotations)) for m in ((False, True) if a.mirrors else (False,))]:
        built = [rotated(r, k, a.work, mirrors) for r in a.runs]
        rows = method_rows([inferred(b, a.data) for b in built])
        synth = np.array([synthetic_ate(b) for b in built])
        name = f"{k} rotations" + (" and their mirrors" if mirrors else "")
        if not mirrors:
            synthetic[k] = float(synth.mean())
        read[name] = rows, synth
        result["methods"][name] = {"folders": [str(b) for b in built], "seeds": rows, "walks": summary(rows, walks),
                                   "direction_bias_agreement": bias_agreement(rows, walks),
                                   "synthetic_test_mean_ate_m": float(synth.mean())}
        base, base_synth = read[f"{k} rotations"] if mirrors else (alone, synth_alone)
        against = f"{k} rotations" if mirrors else "alone"
        result["comparisons"] += [
            compare(f"{name} / {against}", grid(rows, walks, ate), grid(base, walks, ate)),
            compare(f"{name} / {against}, the speeds along the true direction", grid(rows, walks, speed),
                    grid(base, walks, speed)),
            compare(f"{name} / {against}, on their synthetic test walks (ATE)", synth, base_synth),
            compare(f"{name} / PDR along the twist", grid(rows, walks, ate), grid([pdr], walks, ate), walks=walks),
            compare(f"{name} / standing still", grid(rows, walks, ate), still, walks=walks)]
        print(f"{name}: " + ", ".join(f"{w} {v['path_ratio']:.2f} / {v[ate]:.2f} m (bias {v['direction_bias_m_s']:.3f})"
                                      for w, v in result["methods"][name]["walks"].items()), flush=True)
    result["chosen_rotations"] = k = chosen(synthetic)
    pick = f"{k} rotations"
    for other in sorted(synthetic):     # the chosen K against each other K, paired by seed (ties the rule expects)
        if other != k:
            theirs = read[f"{other} rotations"]
            result["comparisons"] += [
                compare(f"{pick} / {other} rotations", grid(read[pick][0], walks, ate), grid(theirs[0], walks, ate)),
                compare(f"{pick} / {other} rotations, on their synthetic test walks (ATE)", read[pick][1], theirs[1])]
    # the "measured over 3 seeds": the chosen K against PDR, each walk over each block of 3 seeds in order
    result["three_seed_blocks"] = [
        {"seeds": list(range(i, i + 3)), **compare(f"{pick}, seeds {i}-{i + 2} / PDR along the twist",
                                                  grid(read[pick][0][i:i + 3], walks, ate), grid([pdr], walks, ate),
                                                  walks=walks)}
        for i in range(0, len(a.runs) - 2, 3)]
    mine, theirs = grid(read[pick][0], walks, ate), np.repeat(grid([pdr], walks, ate), len(a.runs), 0)
    result["pooled_win_needs"] = pooled_win_needs(mine, theirs)
    for c in result["comparisons"] + result["three_seed_blocks"]:
        print(f"{c['comparison']}: {c['ratio']:.2f} [{c['ci_low']:.2f}, {c['ci_high']:.2f}] {c['verdict']}"
              f"{'; below on every walk and seed' if c['below_on_every_walk_and_replicate'] else ''}"
              + (f"; each walk over its seeds: {c['per_walk']['every_walk']} ("
                 + ", ".join(f"{v['ratio']:.2f} [{v['ci_low']:.2f}, {v['ci_high']:.2f}]"
                             for v in c["per_walk"]["walks"].values()) + ")" if "per_walk" in c else ""))
    print(f"chosen on the synthetic test walks: {result['chosen_rotations']} rotations")
    n = result["pooled_win_needs"]
    print(f"{pick} / PDR along the twist over walks like these: a win at the ratio seen ({n['ratio']:.2f}) needs "
          f"{n['walks']} walks at {n['seeds']} seeds (V_walk {n['v_walk']:.3f}, V_seed {n['v_seed']:.4f})")
    a.out.write_text(json.dumps(stamp(result), indent=1) + "\n")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
