"""benchmarks/speed_cues.py's distance ratio per placement on a run's synthetic test walks, on planted predictions."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import speed_cues  # noqa: E402


def test_by_placement_reads_each_walks_schedule(tmp_path):
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 20.0, 0.1)                                  # window times, s
    speed = np.where(t < 2.0, 0.2, 0.8 + 0.4 * np.sin(t))           # the first 2 s too slow to count
    heading = rng.uniform(0, 2 * np.pi, len(t))
    v_gt = np.stack([speed * np.cos(heading), speed * np.sin(heading)], 1)
    preds = {}
    for walk, schedule in (("w0", [("handheld", 0, 10), ("bag", 10, 20)]), ("w1", [("bag", 0, 20)])):
        (tmp_path / walk).mkdir()
        (tmp_path / walk / "info.json").write_text(json.dumps({"synthetic": {"placements": [
            {"placement": p, "start_s": a, "end_s": b} for p, a, b in schedule]}}))
        scale = np.where((t < 10) & (walk == "w0"), 0.5, 1.0)     # hand-held read at half the speed, bag exactly
        preds[walk] = {"t_window": t, "v_gt": v_gt, "v_pred": v_gt * scale[:, None]}
    out = speed_cues.by_placement(preds, f"synthetic:{tmp_path}")
    walking = speed > 0.5
    assert out["handheld"]["windows"] == int((walking & (t < 10)).sum())
    assert out["bag"]["windows"] == int((walking & (t >= 10)).sum() + walking.sum())
    assert out["handheld"]["ratio"] == pytest.approx(0.5)
    assert out["bag"]["ratio"] == pytest.approx(1.0)
    assert out["handheld"]["speed_corr"] == pytest.approx(1.0)


def test_by_placement_is_empty_without_labels(tmp_path):
    t = np.arange(0.0, 5.0, 0.1)
    v = np.stack([np.ones_like(t), np.zeros_like(t)], 1)
    assert speed_cues.by_placement({"real": {"t_window": t, "v_gt": v, "v_pred": v}}, f"synthetic:{tmp_path}") == {}


def test_the_speed_ratio_is_of_the_window_speeds_whatever_their_directions():
    t = np.arange(50) * 0.05
    v = np.stack([np.cos(t), np.sin(t)], 1) * (1 + t[:, None])
    turned = np.stack([-v[:, 1], v[:, 0]], 1)                           # every window 90 deg off: the same speeds
    got = speed_cues.speed_ratio({"a": {"v_gt": v, "v_pred": 0.8 * v}, "b": {"v_gt": v, "v_pred": turned}})
    assert got["a"] == pytest.approx(0.8) and got["b"] == pytest.approx(1.0)


def test_by_turn_bins_the_distance_and_the_heading_error_by_the_window_s_turn_rate():
    window, n = 20, 30
    starts = np.arange(n) * 10
    features = np.zeros((starts[-1] + window, 6))
    features[:, 2] = np.radians(np.where(np.arange(len(features)) < 150, 5.0, 40.0))  # straight, then 40 deg/s
    v = np.tile([1.0, 0.0], (n, 1))
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    pred = 0.7 * v @ np.array([[c, s], [-s, c]])                        # 30 deg off, 0.7 of the speed
    got = speed_cues.by_turn({"w": {"features": features, "window_start": starts, "t_window": starts / 200.0, "v_gt": v,
                                    "v_pred": pred}}, window)
    straight = got[speed_cues.bin_label(*speed_cues.TURN_BINS[0])]
    assert straight["windows"] > 0 and straight["ratio"] == pytest.approx(0.7)
    assert straight["heading_err_deg"] == pytest.approx(30.0)
    assert sum(b["windows"] for b in got.values()) == n
