"""benchmarks/fusion_time.py: the rule that picks the heading fusion's time constant on synthetic walks, and its
refusals before anything runs."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import fusion_time  # noqa: E402


def test_the_lowest_run_mean_synthetic_ate_wins():
    rows = {"5": {"a": {"ate_yaw_aligned_m": 3.0, "path_ratio": 1.0}, "b": {"ate_yaw_aligned_m": 1.0, "path_ratio": 1.0}},
            "15": {"a": {"ate_yaw_aligned_m": 1.5, "path_ratio": 1.0}, "b": {"ate_yaw_aligned_m": 1.6, "path_ratio": 1.0}},
            "inf": {"a": {"ate_yaw_aligned_m": 1.0, "path_ratio": 1.0}, "b": {"ate_yaw_aligned_m": 2.5, "path_ratio": 1.0}}}
    assert fusion_time.choose(rows) == "15"   # means 2.0, 1.55, 1.75: not the best single run's (5 and inf)


def test_bad_time_constants_and_runs_are_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["fusion_time.py", "--runs", str(tmp_path), "--times", "15", "0"])
    assert fusion_time.main() == 2
    assert "positive" in capsys.readouterr().err
    monkeypatch.setattr(sys, "argv", ["fusion_time.py", "--runs", str(tmp_path / "nope"), "--times", "15"])
    assert fusion_time.main() == 2  # no config.json there
    assert list(tmp_path.iterdir()) == []


def test_walk_is_a_setting_and_a_word_that_is_not_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["fusion_time.py", "--runs", str(tmp_path), "--times", "15", "hand"])
    assert fusion_time.main() == 2
    assert "hand" in capsys.readouterr().err
    monkeypatch.setattr(sys, "argv", ["fusion_time.py", "--runs", str(tmp_path), "--times", "15", "walk"])
    assert fusion_time.main() == 2   # "walk" parses; the folder is no run (no config.json): refused after it
    assert "config.json" in capsys.readouterr().err


def test_the_causal_choice_leaves_the_offline_holds_out_and_each_setting_is_paired_against_it():
    """Planted fresh walks x runs: the offline hold (grip) lowest, the causal live-grip at 1.04x of it and live at
    2x; among the causal settings live-grip is chosen, live a loss against it with its interval above 1."""
    import numpy as np
    assert fusion_time.causal_settings(["15", "walk", "inf", "grip", "live", "live-grip"]) == [
        "15", "inf", "live", "live-grip"]
    rng = np.random.default_rng(0)
    base = rng.uniform(1.0, 4.0, (3, 12)) * rng.lognormal(0, 0.05, (3, 12))
    ate = {"grip": base, "live-grip": base * 1.04 * rng.lognormal(0, 0.02, base.shape),
           "live": base * 2.0 * rng.lognormal(0, 0.1, base.shape)}
    causal = {t: ate[t] for t in fusion_time.causal_settings(list(ate))}
    best = min(causal, key=lambda t: causal[t].mean())
    assert best == "live-grip"
    rows = {c["setting"]: c for c in fusion_time.against_best(causal, best)}
    assert set(rows) == {"live"} and rows["live"]["verdict"] == "loss" and rows["live"]["ci_low"] > 1.5
    assert {c["setting"] for c in fusion_time.against_best(ate, "grip")} == {"live-grip", "live"}
