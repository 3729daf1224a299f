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


def test_gait_by_turn_gives_each_turn_bins_median_speed_of_its_walking_windows():
    """A walker who slows from 0.8 to 0.5 m/s in turns over 60 deg/s: the bins say so; standing windows are left out."""
    from ckanio.data.gait import GaitWindows
    turn = np.array([5.0, 5.0, 5.0, 70.0, 70.0, 90.0, 5.0])
    speed = np.array([0.8, 0.8, 0.9, 0.5, 0.5, 0.4, 0.0])
    k = len(turn)
    g = GaitWindows(walk=np.zeros(k), t_center_s=np.arange(k, dtype=float), speed_m_s=speed, step_hz=np.full(k, 1.5),
                    acc_std_m_s2=np.full(k, 2.0), gyro_rms_rad_s=np.full(k, 1.0), turn_deg_s=turn,
                    placement=np.array(["handheld"] * k), acc_psd=np.zeros((k, 2)), gyro_psd=np.zeros((k, 2)))
    got = speed_cues.gait_by_turn(g)
    straight, sharp = got[speed_cues.bin_label(*speed_cues.TURN_BINS[0])], got[speed_cues.bin_label(*speed_cues.TURN_BINS[-1])]
    assert straight["windows"] == 3 and straight["speed_m_s"] == pytest.approx(0.8)
    assert sharp["windows"] == 3 and sharp["speed_m_s"] == pytest.approx(0.5) and sharp["step_hz"] == 1.5


def test_speed_by_turn_reads_a_walker_who_halves_their_speed_in_a_fast_turn():
    """10 s straight at 0.8 m/s, then 10 s at 0.4 m/s turning 80 deg/s: the 1-s windows say so, from the world-z gyro
    and the ground truth; a phone rolled about its forward axis reads the same (the gyro is turned to the world)."""
    from ckanio.data.sequence import ImuSequence
    from ckanio.utils.geometry import quat_from_rotvec
    rate = 100.0
    t = np.arange(2000) / rate
    turning = t >= 10.0
    yaw_rate = np.where(turning, np.radians(80.0), 0.0)
    q = quat_from_rotvec(np.tile([0.3, 0.0, 0.0], (len(t), 1)))  # device -> world, rolled, not turning (the gyro alone is read)
    gyro = np.stack([np.zeros_like(t), np.sin(0.3) * yaw_rate, np.cos(0.3) * yaw_rate], axis=1)  # world z in device axes
    v = np.stack([np.where(turning, 0.4, 0.8), np.zeros_like(t), np.zeros_like(t)], axis=1)
    seq = ImuSequence("w", t, gyro, np.zeros_like(gyro), q, np.cumsum(v, axis=0) / rate, v)
    got = speed_cues.speed_by_turn([seq])
    first, last = (got[speed_cues.bin_label(*b)] for b in (speed_cues.SPEED_TURN_BINS[0], speed_cues.SPEED_TURN_BINS[-1]))
    assert first["windows"] == 10 and first["speed_m_s"] == pytest.approx(0.8) and first["ratio_to_straight"] == 1.0
    assert last["windows"] == 10 and last["ratio_to_straight"] == pytest.approx(0.5)


def test_speed_tracking_reads_the_slope_and_correlation_of_10_s_blocks():
    """Planted: a walker alternating 0.6 and 1.0 m/s every 10 s; an estimate that follows every change (slope 1), one
    that follows half of each change (0.5) and one speed throughout (0); the last, short block is left out."""
    t = np.arange(0, 95, 0.05)                                    # 20 windows a second, 9.5 blocks of 10 s
    speed = np.where(np.floor(t / 10) % 2 == 0, 0.6, 1.0)
    v = np.stack([speed, np.zeros_like(t)], 1)
    rng = np.random.default_rng(0)
    jitter = rng.normal(0, 0.05, len(t))                          # window noise averages out within a block
    est = {"follows": speed + jitter, "half": 0.8 + 0.5 * (speed - 0.8) + jitter, "flat": 0.8 + jitter}
    got = speed_cues.speed_tracking({k: {"t_window": t, "v_gt": v, "v_pred": np.stack([e, 0 * e], 1)}
                                     for k, e in est.items()})
    assert {r["blocks"] for r in got.values()} == {9}
    assert got["follows"]["slope"] == pytest.approx(1.0, abs=0.03) and got["follows"]["corr"] > 0.99
    assert got["half"]["slope"] == pytest.approx(0.5, abs=0.03) and got["half"]["corr"] > 0.98
    assert abs(got["flat"]["slope"]) < 0.03 and abs(got["flat"]["corr"]) < 0.5


def test_the_tracking_slopes_interval_covers_a_planted_slope_and_says_what_it_is_read_over():
    """Planted: 400 walks of 20 blocks, true block speeds over a narrow spread (std 0.07 m/s, user 2's) and an
    estimate following half of each change plus block noise: the 95 % interval holds 0.5 in 93-97 % of them, and is
    wide (over a spread as narrow as that, 20 blocks cannot tell 0.5 from much); the spread and RMS error written."""
    rng = np.random.default_rng(1)
    hits, widths = 0, []
    for _ in range(400):
        true = 0.8 + 0.07 * rng.standard_normal(20)
        est = 0.8 + 0.5 * (true - 0.8) + 0.05 * rng.standard_normal(20)
        b, lo, hi = speed_cues.slope_interval(true, est)
        assert lo < b < hi
        hits += lo <= 0.5 <= hi
        widths.append(hi - lo)
    assert 0.93 <= hits / 400 <= 0.97 and 0.5 < np.median(widths) < 1.5
    t = np.arange(0, 95, 0.05)
    speed = np.where(np.floor(t / 10) % 2 == 0, 0.6, 1.0)
    got = speed_cues.speed_tracking({"w": {"t_window": t, "v_gt": np.stack([speed, 0 * t], 1),
                                           "v_pred": np.stack([speed + 0.1, 0 * t], 1)}})["w"]
    assert got["true_std_m_s"] == pytest.approx(np.std([0.6, 1.0] * 4 + [0.6]), abs=1e-9)
    assert got["rmse_m_s"] == pytest.approx(0.1, abs=1e-9) == got["bias_m_s"]   # an offset: followed, 0.1 m/s off
    assert got["slope_ci95"][0] - 1e-9 <= 1.0 <= got["slope_ci95"][1] + 1e-9
