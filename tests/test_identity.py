"""A method is a configuration (ckanio/study/identity.py): a setting an older run or matrix did not record is the
default it ran with, so a matrix written before a setting existed and one written after are one method."""

from ckanio.study.identity import differing, matrix_settings, method_settings


def test_a_missing_train_setting_is_its_default_not_another_method():
    old = {"train": {"lr": 1e-3, "loss": "mse"}, "windows": {"stride": 10}}
    new = {"train": {"lr": 1e-3, "loss": "mse", "displacement_windows": 5}, "windows": {"stride": 10}}
    assert differing([matrix_settings(old), matrix_settings(new)]) == []
    other = {"train": {"lr": 1e-3, "loss": "mse", "displacement_windows": 7}, "windows": {"stride": 10}}
    assert differing([matrix_settings(old), matrix_settings(other)]) == ["displacement_windows"]
    run = {"model": {"name": "ckanio", "args": {}}, "train": {"lr": 3e-4}, "windows": {}}
    assert method_settings(run)["lr"] == 3e-4 and method_settings(run)["displacement_windows"] == 5
