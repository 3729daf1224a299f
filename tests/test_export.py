"""``workbench export``: TUM and CSV files that other odometry tools read; evo's APE on them
equals our Euclidean ATE (evo is an optional test dependency: pip install -e '.[evo]')."""


import numpy as np
import pytest

from ckanio.deploy.export import export_run, tum_text
from ckanio.storage.run_folder import read_metrics, read_predictions
from workbench.cli import main


def test_tum_lines_round_trip():
    t = np.array([0.0, 0.05, 0.1])
    p = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, -4.0]])
    rows = np.loadtxt(tum_text(t, p).splitlines())
    assert rows.shape == (3, 8)
    np.testing.assert_allclose(rows[:, 0], t)
    np.testing.assert_allclose(rows[:, 1:3], p)
    assert (rows[:, 3] == 0).all() and (rows[:, 7] == 1).all() and (rows[:, 4:7] == 0).all()


def test_export_writes_every_sequence(tiny_run, tmp_path):
    assert main(["export", str(tiny_run), "--out", str(tmp_path / "x")]) == 0
    preds = read_predictions(tiny_run)
    for name, s in preds.items():
        gt = np.loadtxt(tmp_path / "x" / f"{name}_gt.tum")
        pred = np.loadtxt(tmp_path / "x" / f"{name}_pred.tum")
        np.testing.assert_allclose(gt[:, 1:3], s["p_gt"], atol=1e-8)
        np.testing.assert_allclose(pred[:, 1:3], s["p_pred"], atol=1e-8)
        np.testing.assert_allclose(pred[:, 0], s["t"], atol=1e-6)
        table = np.loadtxt(tmp_path / "x" / f"{name}.csv", delimiter=",", skiprows=1)
        np.testing.assert_allclose(table[:, [4, 5]], s["p_pred"], atol=1e-8)


def test_export_of_a_broken_run_writes_nothing(tmp_path):
    (tmp_path / "run").mkdir()
    assert main(["export", str(tmp_path / "run"), "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()


def test_evo_ape_equals_our_euclidean_ate(tiny_run, tmp_path):
    pytest.importorskip("evo")
    from evo.core import metrics
    from evo.tools import file_interface

    export_run(tiny_run, tmp_path, formats=("tum",))
    ours = {r["sequence"]: r["ate_euclid_m"] for r in read_metrics(tiny_run)}
    for name, ate in ours.items():
        gt = file_interface.read_tum_trajectory_file(str(tmp_path / f"{name}_gt.tum"))
        est = file_interface.read_tum_trajectory_file(str(tmp_path / f"{name}_pred.tum"))
        ape = metrics.APE(metrics.PoseRelation.translation_part)
        ape.process_data((gt, est))  # no alignment, as our metrics (the prediction starts at gt[0])
        assert ape.get_statistic(metrics.StatisticsType.rmse) == pytest.approx(ate, rel=1e-6)
