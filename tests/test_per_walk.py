"""Each walk over its seeds (ckanio/study/per_walk.py) on planted data whose per-walk truths are known: the
intervals cover each walk's own ratio, "win on every walk" is rarely claimed where one walk is a true tie, the
interval equals its independent formula, and the coverage check fails an interval that is too narrow."""

from __future__ import annotations

import numpy as np
import pytest

from ckanio.study.per_walk import per_walk
from ckanio.study.planted import per_walk_coverage, planted_walks
from ckanio.study.stats import t_quantile
from ckanio.utils.errors import UsageError

TRUTHS = [1.0, 0.8, 0.6, 1.2]
"""Four walks as in the OxIOD study, the method ahead on two, level on one, behind on one."""


@pytest.mark.parametrize("seeds,fixed_b", [(3, False), (3, True), (9, False), (9, True)])
def test_each_walks_interval_covers_that_walks_truth(seeds, fixed_b):
    r = per_walk_coverage(400, seeds, TRUTHS, fixed_b, seed=seeds + 10 * fixed_b)
    assert 0.93 <= r["coverage"] <= 0.975, r
    assert r["win_on_every_walk"] == 0.0      # walk 4 is truly behind: never claimed


@pytest.mark.parametrize("seeds,fixed_b", [(3, True), (9, True), (9, False)])
def test_win_on_every_walk_is_rarely_claimed_when_one_walk_is_a_true_tie(seeds, fixed_b):
    """The intersection-union test: three walks far ahead, one exactly level; the claim is false and made in at
    most 5 % of studies (the one level walk's one-sided miss, 2.5 % nominal). And it is not a claim that cannot be
    made: with every walk truly 0.8 at 9 seeds it is made in most studies."""
    false = per_walk_coverage(800, seeds, [1.0, 0.5, 0.5, 0.5], fixed_b, seed=seeds)
    assert false["win_on_every_walk"] <= 0.05, false
    if seeds == 9:
        assert per_walk_coverage(300, seeds, [0.8] * 4, fixed_b, seed=1)["win_on_every_walk"] > 0.5


def test_a_fixed_baselines_interval_is_the_seeds_t_interval_of_a():
    """Independent formula: b one row without seed, walk w: log(mean a_w / b_w) +- t(S-1) sd(a_w / mean a_w) / sqrt(S)
    (the delta method for the log of a mean)."""
    a, b = planted_walks(np.random.default_rng(2), 9, [0.9, 1.1, 0.7], fixed_b=True)
    pw = per_walk(a, b, ["u1", "u2", "u3"], fixed_b=True)
    for j, c in enumerate(pw.comparisons):
        x = a[:, j]
        assert c.ratio == pytest.approx(x.mean() / b[0, j], rel=1e-12)
        half = t_quantile(0.975, 8) * (x / x.mean()).std(ddof=1) / np.sqrt(9)
        assert np.log(c.ci_high / c.ratio) == pytest.approx(half, rel=1e-9)
        assert np.log(c.ratio / c.ci_low) == pytest.approx(half, rel=1e-9)
        assert c.df == pytest.approx(8)
    assert set(pw.to_dict()["walks"]) == {"u1", "u2", "u3"}


def test_verdicts_and_refusals():
    rng = np.random.default_rng(0)
    a = rng.lognormal(size=(3, 4))
    assert per_walk(a * 0.5, a).every_walk == "win on every walk"
    assert per_walk(a * 2.0, a).every_walk == "loss on every walk"
    assert per_walk(np.hstack([a[:, :2] * 0.5, a[:, 2:] * 2.0]), a).every_walk == "not on every walk"
    assert per_walk(a[:2] * 0.5, a[:2]).every_walk == "undecided"              # 2 seeds: no verdict
    assert per_walk(a * 0.5, a[:1] * 0 + 2.0, fixed_b=True).comparisons[0].n_seeds_b == 3
    with pytest.raises(UsageError, match="varies across its rows"):
        per_walk(a, a, fixed_b=True)
    with pytest.raises(UsageError, match="walk names"):
        per_walk(a, a, ["one", "two"])


def test_the_coverage_check_can_fail():
    """The same planted walks with the normal quantile in place of t(S-1) at 3 seeds (2 df): the interval is too
    narrow and the coverage test above would fail it."""
    rng = np.random.default_rng(5)
    hold = total = 0
    for _ in range(400):
        a, b = planted_walks(rng, 3, TRUTHS, fixed_b=True)
        for j, c in enumerate(per_walk(a, b, fixed_b=True).comparisons):
            half = np.log(c.ci_high / c.ratio) * 1.96 / t_quantile(0.975, c.df)
            hold += c.ratio * np.exp(-half) <= TRUTHS[j] <= c.ratio * np.exp(half)
            total += 1
    assert hold / total < 0.85


def test_workbench_compare_per_walk_against_a_closed_form(tmp_path, capsys):
    """`workbench compare --per-walk --fixed-baseline`: three seeds of a method against one PDR run (a closed form):
    without --fixed-baseline the verdict is undecided (one baseline seed); with it the pooled verdict and each walk's,
    the latter equal to per_walk on the same numbers. A baseline of several seeds is refused."""
    import json

    from tests.test_stats import fake_run
    from workbench.cli import main
    rng = np.random.default_rng(11)
    walks = [f"w{i}" for i in range(4)]
    pdr = {w: float(rng.lognormal()) + 1 for w in walks}
    factor = {"w0": 0.5, "w1": 0.6, "w2": 0.7, "w3": 1.6}
    runs = [fake_run(tmp_path / "pdr", "pdr", 0, pdr)]
    for seed in range(3):
        runs.append(fake_run(tmp_path / f"ck{seed}", "ckanio", seed,
                             {w: factor[w] * pdr[w] * float(np.exp(rng.normal(0, 0.03))) for w in walks}))
    args = ["compare", *map(str, runs), "--baseline", "pdr", "--metric", "ate_m", "--json"]
    assert main(args) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert r["verdict"] == "undecided" and "per_walk" not in r
    assert main([*args, "--per-walk", "--fixed-baseline"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert r["verdict"] == "tie" and r["fixed_baseline"] and r["per_walk"]["every_walk"] == "not on every walk"
    got = r["per_walk"]["walks"]
    assert [got[w]["verdict"] for w in walks] == ["win", "win", "win", "loss"]
    import csv
    a = np.array([[float(row["ate_m"]) for row in csv.DictReader(open(tmp_path / f"ck{s}" / "metrics.csv"))]
                  for s in range(3)])
    ref = per_walk(a, np.array([[pdr[w] for w in walks]]), walks, fixed_b=True)
    for w, c in zip(walks, ref.comparisons):
        assert (got[w]["ratio"], got[w]["ci_low"], got[w]["ci_high"]) == pytest.approx((c.ratio, c.ci_low, c.ci_high))
    assert main([*args[:-1], "--per-walk", "--fixed-baseline"]) == 0
    text = capsys.readouterr().out
    assert "w3" in text and "loss" in text and "each walk over its seeds (these walks; the line above is walks like these): not on every walk" in text
    twin = fake_run(tmp_path / "pdr1", "pdr", 1, pdr)
    assert main(["compare", *map(str, runs), str(twin), "--baseline", "pdr", "--fixed-baseline"]) == 2
    assert "has 2 seeds" in capsys.readouterr().err


def test_walks_needed_from_a_studys_own_variance_parts_gives_back_its_walks():
    """Independent check of variance_parts + walks_needed: the half-width paired_ratio printed for a study of W walks
    is reached, by the same variance and df, at W walks (not fewer); a narrower one needs more."""
    from ckanio.study.planted import planted_crossed
    from ckanio.study.stats import paired_ratio, variance_parts, walks_needed
    a, b = planted_crossed(np.random.default_rng(3), 9, 6, 0.8)
    c = paired_ratio(a, b)
    v_walk, v_seed = variance_parts(a, b)
    rel = c.ci_high / c.ratio - 1
    assert walks_needed(rel * (1 + 1e-9), v_walk, v_seed, 9) == 6
    assert walks_needed(rel * 0.7, v_walk, v_seed, 9) > 6
    with pytest.raises(UsageError, match="paired study"):
        variance_parts(a, b[:3])


def test_workbench_compare_against_standing_still(tmp_path, capsys):
    """`workbench compare --standing-still`: the baseline is each walk's first true position held, read from the first
    run's predictions.h5, a fixed baseline; against an independent formula (a walk along x at speed u for T s: the
    element-wise ATE of the held start is sqrt(mean(x^2) / 2)). Refused beside --baseline."""
    import json

    from ckanio.storage.run_folder import write_predictions
    from tests.test_stats import fake_run
    from workbench.cli import main
    t = np.linspace(0.0, 20.0, 401)
    speeds = {"w0": 0.5, "w1": 1.0, "w2": 1.5}
    still = {w: float(np.sqrt(np.mean((u * t) ** 2) / 2)) for w, u in speeds.items()}
    factor = {"w0": 0.4, "w1": 0.5, "w2": 1.3}
    runs = []
    for seed in range(3):
        noise = np.exp(np.random.default_rng(seed).normal(0, 0.02, 3))
        run = fake_run(tmp_path / f"ck{seed}", "ckanio", seed,
                       {w: factor[w] * still[w] * n for (w, n) in zip(speeds, noise)})
        gt = {w: np.stack([u * t, 0 * t], 1) for w, u in speeds.items()}
        write_predictions(run, [{"name": w, "t": t, "p_gt": gt[w], "p_pred": gt[w], "t_window": t[::20],
                                 "v_gt": np.zeros((21, 2)), "v_pred": np.zeros((21, 2))} for w in speeds])
        runs.append(run)
    assert main(["compare", *map(str, runs), "--standing-still", "--per-walk", "--metric", "ate_m", "--json"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert r["baseline"] == "standing still" and r["fixed_baseline"] and r["n_seeds_baseline"] == 3
    got = r["per_walk"]["walks"]
    assert [got[w]["verdict"] for w in speeds] == ["win", "win", "loss"]
    for w in speeds:
        assert got[w]["ratio"] == pytest.approx(factor[w], rel=0.05)
    assert main(["compare", *map(str, runs), "--standing-still", "--baseline", "ckanio"]) == 2
    assert "--standing-still is the baseline" in capsys.readouterr().err
