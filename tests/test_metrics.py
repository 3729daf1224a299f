"""Metrics against brute-force definitions, and integration of true velocities."""

import numpy as np
import pytest

from ckanio.data.dataset import load_dataset
from ckanio.data.windows import WindowConfig, WindowSet
from ckanio.eval.evaluate import sequence_result
from ckanio.eval.integrate import integrate_velocity
from ckanio.eval.metrics import (
    ate_elementwise,
    ate_euclidean,
    pde,
    pde_curve,
    rte_elementwise,
    rte_euclidean,
    trajectory_metrics,
)

rng = np.random.default_rng(0)
GT = np.cumsum(rng.normal(size=(500, 2)), axis=0)
EST = GT + rng.normal(size=(500, 2)) * 0.5 + np.linspace(0, 3, 500)[:, None]


def test_ate_conventions():
    e = EST - GT
    assert ate_elementwise(EST, GT) == pytest.approx(np.sqrt(np.mean(e.ravel() ** 2)))
    assert ate_euclidean(EST, GT) == pytest.approx(np.sqrt(np.mean([np.dot(r, r) for r in e])))
    # in 2-D the Euclidean RMSE is sqrt(2) x the element-wise one
    assert ate_euclidean(EST, GT) == pytest.approx(np.sqrt(2) * ate_elementwise(EST, GT))


def test_rte_brute_force_and_short_sequence_scaling():
    d = 100
    errs = [(EST[i + d] - EST[i]) - (GT[i + d] - GT[i]) for i in range(500 - d)]
    assert rte_elementwise(EST, GT, d) == pytest.approx(np.sqrt(np.mean(np.square(errs))))
    assert rte_euclidean(EST, GT, d) == pytest.approx(np.sqrt(np.mean([np.dot(x, x) for x in errs])))
    # shorter than a minute: D = N - 1, scaled by frames_per_minute / N (RoNIN)
    e_full = (EST[-1] - EST[0]) - (GT[-1] - GT[0])
    assert rte_elementwise(EST, GT, 12000) == pytest.approx(np.sqrt(np.mean(e_full ** 2)) * 12000 / 500)


def test_pde():
    gt = np.array([[0, 0], [3, 0], [3, 4]], float)
    est = np.array([[0, 0], [3, 0], [3, 5]], float)
    assert pde(est, gt) == pytest.approx(1 / 7)
    dist, curve = pde_curve(est, gt)
    np.testing.assert_allclose(dist, [0, 3, 7])
    assert curve[-1] == pytest.approx(1 / 7) and np.isnan(curve[0])
    m = trajectory_metrics(est, gt, 200.0)
    assert {"ate_m", "rte_m", "pde", "ate_euclid_m", "rte_euclid_m"} <= set(m)


def test_integrating_constant_velocity_is_exact():
    t = np.arange(1000) / 200.0
    starts = np.arange(0, 800, 10)
    v = np.tile([1.0, -0.5], (len(starts), 1))
    frames, p = integrate_velocity(t, starts, 200, v, np.array([2.0, 3.0]))
    assert frames[0] == 100 and frames[-1] == starts[-1] + 100
    np.testing.assert_allclose(p, np.array([2.0, 3.0]) + (t[frames] - t[100])[:, None] * [1.0, -0.5], atol=1e-12)


def test_true_window_velocities_reproduce_the_ground_truth(tiny_dataset):
    """Integrating the targets themselves: what is left is the integration scheme's error."""
    seq = load_dataset(f"ronin:{tiny_dataset}")[0]
    ws = WindowSet([seq], WindowConfig())
    r = sequence_result(seq, ws, ws.targets.astype(np.float64))
    assert r["metrics"]["ate_m"] < 0.05 and r["metrics"]["pde"] < 0.01
    assert r["p_pred"].shape == r["p_gt"].shape == (len(r["t"]), 2)
