"""benchmarks/turn_slowing.py on planted walkers: each slows in its turns by its own c; a model that reads c, one that
slows everybody by the mean, and one that does not slow at all, told apart by the slope of turn/straight against c."""

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import turn_slowing  # noqa: E402

RATE = 100.0


def _walker(c: float):
    """60 s at 1 m/s straight, turning at 60 deg/s for 10 s in every 20: the walker slows to 1 / (1 + c w^2) in
    turns. The phone lies flat (identity orientation), so its z gyro is the turn."""
    t = np.arange(0, 60, 1 / RATE)
    turning = (t % 20) >= 10
    w = np.where(turning, np.radians(60), 0.0)
    seq = SimpleNamespace(t=t, rate_hz=RATE, gyro=np.stack([0 * t, 0 * t, w], 1),
                          q_world_device=np.tile([1.0, 0, 0, 0], (len(t), 1)))
    tw = np.arange(1.0, 59.0, 0.5)                                        # window centres
    k = np.searchsorted(t, tw)
    speed = np.where(turning[k], 1 / (1 + c * w[k] ** 2), 1.0)
    v_gt = np.stack([speed, 0 * speed], 1)
    return seq, tw, v_gt, speed, turning[k]


def _rows(model):
    preds, seqs, cs = {}, {}, {}
    for i, c in enumerate((0.0, 0.1, 0.2, 0.3, 0.4)):
        seq, tw, v_gt, speed, turning = _walker(c)
        name = f"synth_{i:03d}"
        preds[name] = {"t_window": tw, "v_gt": v_gt, "v_pred": v_gt * model(c, turning, speed)[:, None]}
        seqs[name], cs[name] = seq, c
    return turn_slowing.walker_rows(preds, seqs, cs)


def test_a_model_that_reads_each_walkers_slowing_follows_it():
    rows = _rows(lambda c, turning, speed: np.ones_like(speed))
    assert len(rows) == 5
    for r in rows.values():  # the walkers slow by their c: the true turn / straight quotient is 1 / (1 + c w^2)
        assert r["true_quotient"] == pytest.approx(1 / (1 + r["c"] * np.radians(60) ** 2))
        assert r["model_quotient"] == pytest.approx(r["true_quotient"]) and r["turn"] == pytest.approx(1.0)
    f = turn_slowing.fit(rows, "true_quotient", "model_quotient")
    assert f["slope"] == pytest.approx(1.0) and f["corr"] == pytest.approx(1.0)
    assert turn_slowing.fit(rows, "c", "true_quotient")["corr"] < -0.95


def test_a_model_that_slows_everybody_alike_has_slope_zero():
    rows = _rows(lambda c, turning, speed: np.where(turning, 0.85 / speed, 1.0))
    f = turn_slowing.fit(rows, "true_quotient", "model_quotient")
    assert f["slope"] == 0.0 and np.isnan(f["corr"])  # one quotient for all
    assert all(r["model_quotient"] == pytest.approx(0.85) for r in rows.values())
    lo, hi = rows["synth_000"], rows["synth_004"]
    assert lo["turn"] < 1 < hi["turn"]                  # slows the steady walker, not enough the slow one


def test_half_way_reads_half_the_slowing():
    rows = _rows(lambda c, turning, speed: np.where(turning, 0.5 * (1 + 1 / speed), 1.0))  # speeds halfway to straight
    f = turn_slowing.fit(rows, "true_quotient", "model_quotient")
    assert 0.4 < f["slope"] < 0.6 and f["corr"] > 0.99
