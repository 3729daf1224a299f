"""Paired statistics on planted data (the true ratio is known), and `workbench compare` on small
hand-made run and matrix folders: A vs A is exactly 1, different test walks are refused."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ckanio.study.planted import coverage, planted_crossed
from ckanio.study.stats import paired_ratio
from ckanio.utils.errors import UsageError
from workbench.cli import main


@pytest.mark.parametrize("seeds,walks", [(3, 10), (3, 50), (5, 10), (5, 50)])
def test_interval_covers_the_planted_ratio_of_crossed_studies(seeds, walks):
    """Walks crossed with seeds, method x walk sd 0.3, method x seed sd 0.1 (the issue's design): the 95 %
    interval holds the true ratio in >= 93 % of 600 studies; one true ratio suffices for coverage (the
    interval is scale-equivariant: a / b and 0.8 a / b give the same coverage of their own truth)."""
    for ratio in (1.0, 0.8):
        r = coverage(600, seeds, walks, ratio, seed=seeds * 100 + walks)
        assert r["coverage"] >= 0.93, r
        if ratio == 1.0:
            assert r["excludes_1"] <= 0.07, r
    if (seeds, walks) == (5, 50):  # a real 20 % improvement is found in most studies at 5 x 50
        assert coverage(600, 5, 50, 0.8, seed=7)["excludes_1"] > 0.5


def test_the_old_per_seed_walk_bootstrap_under_covers_and_the_design_matters():
    """The check can fail: an interval that ignores the crossing (walks per seed slot) covers ~75 %;
    the corrected crossed bootstrap is kept as an option and is measured, not trusted."""
    rng = np.random.default_rng(0)
    hold = 0
    for i in range(300):
        a, b = planted_crossed(rng, 3, 10)
        r = np.random.default_rng(i)
        s = r.integers(0, 3, size=(500, 3))
        w = r.integers(0, 10, size=(500, 3, 10))
        boot = a[s[:, :, None], w].mean(axis=(1, 2)) / b[s[:, :, None], w].mean(axis=(1, 2))
        lo, hi = np.quantile(boot, [0.025, 0.975])
        hold += lo <= 1.0 <= hi
    assert hold / 300 < 0.85
    assert 0.80 < coverage(200, 5, 50, 1.0, method="bootstrap", n_boot=400)["coverage"] <= 1.0


def test_t_quantile_against_printed_tables():
    from ckanio.study.stats import t_cdf, t_quantile
    for df, q in [(1, 12.7062), (2, 4.3027), (3, 3.1824), (9, 2.2622), (30, 2.0423), (1e9, 1.9600)]:
        assert t_quantile(0.975, df) == pytest.approx(q, abs=2e-4)
    assert t_cdf(0.0, 4.5) == pytest.approx(0.5) and t_cdf(-2.0, 7) == pytest.approx(1 - t_cdf(2.0, 7))


def test_the_interval_widens_with_the_crossed_variance():
    """Independent formula: with no seed effect and no residual, the walk part alone gives
    log r +- t(W-1) sd(z_w)/sqrt(W), z_w = a_w/mean(a) - b_w/mean(b)."""
    from ckanio.study.stats import t_quantile
    rng = np.random.default_rng(4)
    a1, b1 = rng.lognormal(size=12), rng.lognormal(size=12)
    a, b = np.tile(a1, (3, 1)), np.tile(b1, (3, 1))   # three identical seeds
    c = paired_ratio(a, b)
    z = a1 / a1.mean() - b1 / b1.mean()
    half = t_quantile(0.975, 11) * z.std(ddof=1) / np.sqrt(12)
    assert np.log(c.ci_high / c.ratio) == pytest.approx(half, rel=1e-9)
    assert c.df == pytest.approx(11)


def test_identical_methods_give_exactly_one_and_verdicts():
    a = np.random.default_rng(0).lognormal(size=(3, 10))
    c = paired_ratio(a, a)
    assert (c.ratio, c.ci_low, c.ci_high, c.verdict) == (1.0, 1.0, 1.0, "tie")
    assert paired_ratio(a * 0.5, a).verdict == "win" and paired_ratio(a * 2, a).verdict == "loss"
    assert paired_ratio(a[:2] * 0.5, a[:2]).verdict == "undecided"  # 2 seeds: no verdict (coverage 91 %)
    assert paired_ratio(a[:1], a[:1]).verdict == "tie"               # a run against itself
    with pytest.raises(UsageError, match="different numbers of test walks"):
        paired_ratio(a, a[:, :9])
    with pytest.raises(UsageError, match="NaN"):
        paired_ratio(a * np.nan, a)


def fake_run(path: Path, model: str, seed: int, values: dict[str, float], data="ronin:/d/walks",
             train: dict | None = None) -> Path:
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps({"model": {"name": model, "args": {}}, "seed": seed,
                                                  "train": {"seed": seed, **(train or {})},
                                                  "data": {"spec": data, "split_seed": 0}}))
    with open(path / "metrics.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["sequence", "ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m"])
        for name, v in values.items():
            w.writerow([name, v, v * 1.1, 0.05, v * 1.4, v * 1.5])
    return path


@pytest.fixture
def runs(tmp_path) -> list[Path]:
    rng = np.random.default_rng(3)
    walks = [f"w{i:02d}" for i in range(12)]
    out = []
    for seed in range(3):
        base = {w: float(rng.lognormal()) + 1 for w in walks}
        out.append(fake_run(tmp_path / f"resnet-{seed}", "ronin-resnet", seed, base))
        out.append(fake_run(tmp_path / f"ckanio-{seed}", "ckanio", seed, {w: 0.7 * v for w, v in base.items()}))
    return out


def test_compare_runs_json_and_text(runs, capsys):
    assert main(["compare", *map(str, runs), "--baseline", "ronin-resnet", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    r = next(x for x in res if x["metric"] == "ate_m")
    assert {"method", "baseline", "column", "metric", "ratio", "ci_low", "ci_high", "n_walks", "n_seeds"} <= set(r)
    assert r["method"] == "ckanio" and r["baseline"] == "ronin-resnet" and r["column"] == "walks"
    assert r["ratio"] == pytest.approx(0.7) and r["n_walks"] == 12 and r["n_seeds"] == 3 and r["verdict"] == "win"
    assert main(["compare", *map(str, runs), "--baseline", "ronin-resnet"]) == 0
    assert "win" in capsys.readouterr().out


def test_compare_a_with_a_is_one(runs, capsys):
    resnet = [r for r in runs if "resnet" in r.name]
    assert main(["compare", *map(str, resnet), "--json", "--metric", "ate_m"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert (r["ratio"], r["ci_low"], r["ci_high"]) == (1.0, 1.0, 1.0)


def test_a_run_against_itself_is_exactly_one(runs, capsys):
    a = runs[0]
    assert main(["compare", str(a), str(a), "--json", "--metric", "ate_m"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert (r["ratio"], r["ci_low"], r["ci_high"], r["verdict"]) == (1.0, 1.0, 1.0, "tie")


def test_two_configurations_of_one_model_are_two_methods(tmp_path, capsys):
    """Runs of ckanio at two learning rates are two methods named by the setting that differs, not seeds of one;
    --label names them; a second run of one configuration and seed is refused."""
    rng = np.random.default_rng(8)
    walks = [f"w{i}" for i in range(10)]
    runs = []
    for seed in range(3):
        base = {w: float(rng.lognormal()) + 1 for w in walks}
        runs.append(fake_run(tmp_path / f"slow{seed}", "ckanio", seed, base, train={"lr": 3e-4, "epochs": 10}))
        runs.append(fake_run(tmp_path / f"fast{seed}", "ckanio", seed, {w: 0.5 * v for w, v in base.items()},
                             train={"lr": 1e-3, "epochs": 10, "device": "cuda"}))  # the device is not the method
    assert main(["compare", *map(str, runs), "--json", "--metric", "ate_m", "--baseline", "ckanio (lr=0.0003)"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert r["method"] == "ckanio (lr=0.001)" and r["baseline"] == "ckanio (lr=0.0003)"
    assert r["ratio"] == pytest.approx(0.5) and r["n_seeds"] == 3 and r["verdict"] == "win"
    labels = [f"--label={p}={'fast' if 'fast' in p.name else 'slow'}" for p in runs]
    assert main(["compare", *map(str, runs), *labels, "--json", "--metric", "ate_m", "--baseline", "slow"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert (r["method"], r["baseline"]) == ("fast", "slow")
    assert main(["compare", *map(str, runs), "--baseline", "ckanio"]) == 2  # a model name of two configurations
    assert "names 2 configurations" in capsys.readouterr().err
    twin = fake_run(tmp_path / "twin", "ckanio", 0, {w: 1.0 for w in walks}, train={"lr": 3e-4, "epochs": 10})
    assert main(["compare", *map(str, runs), str(twin)]) == 2
    assert "a second run of ckanio (lr=0.0003) with seed 0" in capsys.readouterr().err


def test_compare_refuses_what_cannot_be_compared(runs, tmp_path, capsys):
    other = fake_run(tmp_path / "ckanio-other", "ckanio", 7, {f"x{i}": 1.0 for i in range(12)})
    cases = [([*runs, other], "scored on other test walks"),
             ([*runs, "--metric", "speed"], "unknown metric 'speed'"),
             ([tmp_path], "neither a run folder"),
             ([*runs, "--baseline", "imunet"], "--baseline 'imunet' is not among")]
    for argv, text in cases:
        assert main(["compare", *map(str, argv)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text in err[0], err


def test_compare_matrix_folders_of_several_seeds(tmp_path, capsys):
    from ckanio.study.matrix import Column, MatrixConfig, cell_dir
    rng = np.random.default_rng(5)
    walks = [f"w{i}" for i in range(10)]
    dirs = []
    for seed in range(2):
        d = tmp_path / f"m{seed}"
        cols = [Column("A", "ronin:/a"), Column("B", "ronin:/b")]
        cfg = MatrixConfig(cols, methods=["ronin-resnet", "ckanio"])
        d.mkdir()
        (d / "matrix.json").write_text(json.dumps(cfg.to_dict()))
        for col in cols:
            base = {w: float(rng.lognormal()) + 1 for w in walks}
            fake_run(cell_dir(d, col, "ronin-resnet"), "ronin-resnet", seed, base, col.data)
            fake_run(cell_dir(d, col, "ckanio"), "ckanio", seed, {w: 1.0 * v for w, v in base.items()}, col.data)
        dirs.append(d)
    assert main(["compare", *map(str, dirs), "--baseline", "ronin-resnet", "--json", "--metric", "ate_m"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert sorted(r["column"] for r in res) == ["A", "B"]
    assert all(r["ratio"] == pytest.approx(1.0) and r["n_seeds"] == 2 and r["n_walks"] == 10 for r in res)


def test_separately_generated_copies_of_one_synthetic_dataset_are_the_same_walks(tmp_path, capsys):
    """Each seed's matrix generates its own DIR/_data copy: the same manifest is the same data;
    another generator seed is not."""
    from ckanio.data.synthetic.generate import SynthConfig, write_dataset
    walks = ["synth_000", "synth_001", "synth_002"]
    copies = [write_dataset(tmp_path / f"m{k}" / "_data" / "walks", 3, 1, SynthConfig(duration_s=8.0)) for k in (0, 1)]
    other = write_dataset(tmp_path / "other" / "walks", 3, 2, SynthConfig(duration_s=8.0))
    assert sorted(p.name for p in copies[0].iterdir() if p.is_dir()) == walks
    runs = []
    for seed, data in enumerate(copies):
        runs.append(fake_run(tmp_path / f"r{seed}", "ronin-resnet", seed, {w: 1.0 + seed for w in walks}, f"ronin:{data}"))
        runs.append(fake_run(tmp_path / f"c{seed}", "ckanio", seed, {w: 0.5 for w in walks}, f"ronin:{data}"))
    assert main(["compare", *map(str, runs), "--baseline", "ronin-resnet", "--json", "--metric", "ate_m"]) == 0
    (r,) = json.loads(capsys.readouterr().out)
    assert r["n_seeds"] == 2 and r["n_walks"] == 3
    runs.append(fake_run(tmp_path / "c9", "ckanio", 9, {w: 0.5 for w in walks}, f"ronin:{other}"))
    assert main(["compare", *map(str, runs)]) == 2
    assert "scored on other test walks" in capsys.readouterr().err
