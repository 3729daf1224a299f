"""benchmarks/window_choice.py: the rule that picks a method's window on fresh synthetic walks, its paired
comparisons (planted), its refusals before anything runs, and one pass end to end through `workbench infer`."""

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import window_choice  # noqa: E402


def test_run_names_are_sim_to_real_s():
    assert window_choice.run_name("ckanio-amp-polar-v6-speed-heading", None, 0) == "ckanio-amp-polar-v6-speed-heading"
    assert window_choice.run_name("t", 400, 0) == "t-w400" and window_choice.run_name("t", 400, 3) == "t-w400-s3"
    assert window_choice.run_name("t", None, 2) == "t-s2"


def test_the_lowest_mean_over_walks_and_seeds_wins_and_the_others_are_paired_against_it():
    rng = np.random.default_rng(0)
    walk = rng.uniform(1.0, 3.0, 12)                    # walk difficulty shared by every window and seed
    seed = rng.normal(0.0, 0.03, (5, 1))               # a lucky initialisation, paired by seed
    ate = {"200": walk * np.exp(seed + rng.normal(0, 0.05, (5, 12))),
           "400": 0.8 * walk * np.exp(seed + rng.normal(0, 0.05, (5, 12))),
           "800": 0.9 * walk * np.exp(seed + rng.normal(0, 0.05, (5, 12)))}
    ate["800"][0, 0] = 0.01                              # the best single cell is not the best mean
    assert window_choice.choose(ate) == "400"
    rows = {c["window"]: c for c in window_choice.against_best(ate, "400", "window")}
    assert set(rows) == {"200", "800"} and all(c["baseline"] == "400" for c in rows.values())
    assert rows["200"]["ratio"] == pytest.approx(ate["200"].mean() / ate["400"].mean())
    assert rows["200"]["verdict"] == "loss" and rows["200"]["ci_low"] > 1.0     # 1.25x, well outside the noise
    assert rows["200"]["n_walks"] == 12 and rows["200"]["n_seeds"] == 5


def test_untrained_windows_and_bad_windows_are_refused_and_nothing_is_written(tmp_path, monkeypatch, capsys):
    out = tmp_path / "choice.json"
    monkeypatch.setattr(sys, "argv", ["window_choice.py", "--tag", "t", "--work", str(tmp_path), "--windows", "200",
                                      "400", "--seeds", "0", "--out", str(out)])
    assert window_choice.main() == 2
    err = capsys.readouterr().err
    assert "not trained" in err and str(tmp_path / "t") in err and str(tmp_path / "t-w400") in err
    monkeypatch.setattr(sys, "argv", ["window_choice.py", "--tag", "t", "--work", str(tmp_path), "--windows", "2x",
                                      "--out", str(out)])
    assert window_choice.main() == 2
    assert "'2x'" in capsys.readouterr().err
    monkeypatch.setattr(sys, "argv", ["window_choice.py", "--tag", "t", "--work", str(tmp_path), "--hold", "hand",
                                      "--out", str(out)])
    assert window_choice.main() == 2
    assert "--hold 'hand': a time constant in seconds or one of walk, live, grip" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_one_pass_end_to_end_scores_each_window_on_the_same_fresh_walks(tiny_run, tmp_path, monkeypatch, capsys):
    """The tiny run under two windows' names (the same network: the plumbing, not the finding): both are inferred on
    the same fresh walks, the JSON holds each seed's per-walk figures, their means and the lower one chosen."""
    work = tmp_path / "work"
    for name in ("t", "t-w400"):
        shutil.copytree(tiny_run, work / name, ignore=shutil.ignore_patterns("evaluations", "analysis*"))
    out = tmp_path / "choice.json"
    monkeypatch.setattr(sys, "argv", ["window_choice.py", "--tag", "t", "--work", str(work), "--windows", "200", "400",
                                      "--seeds", "0", "--walks", "1", "--out", str(out)])
    assert window_choice.main() == 0
    d = json.loads(out.read_text())
    assert d["hold"] == "walk" and d["windows"] == ["200", "400"] and d["fresh_placements"] == "handheld"
    walks = [sorted(d["fresh"][w]["0"]) for w in ("200", "400")]
    assert walks[0] == walks[1] and len(walks[0]) == 1
    for w in ("200", "400"):
        cell = d["fresh"][w]["0"][walks[0][0]]
        assert d["mean_ate_yaw_aligned_m"][w] == pytest.approx(cell["ate_yaw_aligned_m"])
        assert d["mean_speed_tracking"][w]["slope"] == pytest.approx(cell["speed_tracking_slope"])
        assert -1.0 <= cell["speed_tracking_corr"] <= 1.0
    assert d["mean_ate_yaw_aligned_m"]["200"] == pytest.approx(d["mean_ate_yaw_aligned_m"]["400"])  # one network
    c = d["against_chosen"][0]                                           # the same network: 1 [1, 1]
    assert d["chosen"] in ("200", "400") and (c["ratio"], c["ci_low"], c["ci_high"]) == pytest.approx((1, 1, 1))
    assert "chosen on the synthetic walks: window" in capsys.readouterr().out
    assert sorted(p.name for p in work.iterdir()) == ["t", "t-w400"]      # the fresh walks lived in a temp folder
