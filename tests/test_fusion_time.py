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
