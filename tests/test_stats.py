"""Paired statistics on planted data (the true ratio is known), and `workbench compare` on small
hand-made run and matrix folders: A vs A is exactly 1, different test walks are refused."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ckanio.study.stats import paired_ratio
from ckanio.utils.errors import UsageError
from workbench.cli import main


def planted(rng, ratio, seeds=3, walks=20, walk_sd=0.5, seed_sd=0.05, noise_sd=0.15):
    """ATE of two methods on the same walks: walk difficulty shared, seed and noise factors independent,
    all multiplicative with the same law, so E[a] / E[b] = ratio exactly."""
    d = np.exp(rng.normal(0, walk_sd, walks))
    a = ratio * d * np.exp(rng.normal(0, seed_sd, (seeds, 1)) + rng.normal(0, noise_sd, (seeds, walks)))
    b = d * np.exp(rng.normal(0, seed_sd, (seeds, 1)) + rng.normal(0, noise_sd, (seeds, walks)))
    return a, b


@pytest.mark.parametrize("truth", [1.0, 0.8])
def test_interval_covers_the_planted_ratio(truth):
    rng = np.random.default_rng(1)
    covered = excluded_one = 0
    for i in range(200):
        c = paired_ratio(*planted(rng, truth), n_boot=2000, seed=i)
        covered += c.ci_low <= truth <= c.ci_high
        excluded_one += c.ci_high < 1.0
    assert covered / 200 >= 0.90, covered
    if truth == 0.8:
        assert excluded_one / 200 >= 0.9  # a real 20 % improvement is found
    else:
        assert excluded_one / 200 <= 0.1  # no difference is rarely called a win


def test_identical_methods_give_exactly_one_and_verdicts():
    a = np.random.default_rng(0).lognormal(size=(3, 10))
    c = paired_ratio(a, a)
    assert (c.ratio, c.ci_low, c.ci_high, c.verdict) == (1.0, 1.0, 1.0, "tie")
    assert paired_ratio(a * 0.5, a).verdict == "win" and paired_ratio(a * 2, a).verdict == "loss"
    with pytest.raises(UsageError, match="different numbers of test walks"):
        paired_ratio(a, a[:, :9])
    with pytest.raises(UsageError, match="NaN"):
        paired_ratio(a * np.nan, a)


def fake_run(path: Path, model: str, seed: int, values: dict[str, float], data="ronin:/d/walks") -> Path:
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps({"model": {"name": model, "args": {}}, "seed": seed,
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
