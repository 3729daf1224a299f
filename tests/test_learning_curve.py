"""The learning-curve rule (ckanio/engine/learning_curve.py) against hand-computed cases, and the trainer's
``stop_levelled`` stopping on it in a real run."""

from __future__ import annotations

import pytest

from ckanio.engine.learning_curve import has_levelled, levelled_off, quarter_gain
from tests.conftest import TINY_MODEL


def test_quarter_gain_is_the_best_so_far_over_the_last_quarter():
    val = [1.0, 0.8, 0.9, 0.7, 0.72, 0.69, 0.71, 0.68]
    # e = 8: best of the first ceil(6) = 6 epochs is 0.69, best of all 8 is 0.68
    assert quarter_gain(val, 8) == pytest.approx((0.69 - 0.68) / 0.69)
    # e = 4: best of the first 3 is 0.8, of all 4 is 0.7; a worse epoch is not progress, a noisy one is not a plateau
    assert quarter_gain(val, 4) == pytest.approx(0.125)
    assert quarter_gain([1.0, 1.2, 1.3, 1.4], 4) == 0.0
    with pytest.raises(ValueError):
        quarter_gain(val, 9)


def test_levelled_means_levelled_and_staying_so():
    falling = [1.0 * 0.8 ** k for k in range(12)]                # 20 % per epoch: never levels off
    assert levelled_off(falling) is None and not has_levelled(falling)
    flat_then_drop = [1.0, 0.5, 0.45, 0.44, 0.44, 0.44, 0.44, 0.44, 0.30]
    assert has_levelled(flat_then_drop[:8], min_epochs=8)       # flat over epochs 7-8
    assert not has_levelled(flat_then_drop[:8], min_epochs=9)   # too short to judge
    assert levelled_off(flat_then_drop) is None                  # the later drop: a pause is not a plateau
    assert levelled_off(flat_then_drop[:8]) == 4                 # e = 4: 0.45 -> 0.44 is 2.2 %, and so on after


def test_a_run_stops_where_the_rule_says_it_levelled_off(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import read_history

    def run(name, **train):
        cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                               windows=WindowConfig(stride=40), train=TrainConfig(
                                   epochs=6, batch_size=64, lr=1e-3, epoch_snapshots=False, health_every=0,
                                   patience=100, **train))
        run_experiment(cfg, tmp_path / name, quiet=True, validate_only=True)
        return [r["val_loss"] for r in read_history(tmp_path / name)]

    never = run("off")
    assert len(never) == 6
    # a threshold of 100 %: any run of >= min epochs has levelled off, so training stops right after epoch 4
    assert run("all", stop_levelled=0.999999, stop_min_epochs=4) == pytest.approx(never[:4])
    # the rule, applied to the run that did not stop, says where a stop at 5 % would fall; the run agrees
    expect = next((e for e in range(4, 7) if has_levelled(never[:e], 0.05, 4)), 6)
    assert len(run("five", stop_levelled=0.05, stop_min_epochs=4)) == expect


def test_bad_stop_settings_are_refused():
    from ckanio import ExperimentConfig, TrainConfig
    from ckanio.engine.plan import check_train
    from ckanio.models.registry import model_info
    from ckanio.utils.errors import UsageError
    for bad in ({"stop_levelled": 1.0}, {"stop_levelled": -0.1}, {"stop_levelled": 0.05, "stop_min_epochs": 3}):
        with pytest.raises(UsageError, match="stop"):
            check_train(TrainConfig(**bad), model_info("ckanio"))
    assert ExperimentConfig().train.stop_levelled == 0.0  # off by default: the paper's protocol
