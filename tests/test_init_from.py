"""Fine-tuning: `workbench train --init-from RUN` starts from the run's best weights (same model and arguments),
keeps its input standardisation, records where the weights came from, and refuses a run of another model or
other arguments with one line, before anything is written."""

from __future__ import annotations

import json

import pytest
import torch
from conftest import TINY_MODEL

from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
from ckanio.storage.run_folder import load_checkpoint
from ckanio.utils.errors import CkanioError


def _cfg(data, **kw):
    return ExperimentConfig(data=f"ronin:{data}", model="ckanio", model_args=dict(TINY_MODEL),
                            windows=WindowConfig(stride=20), train=TrainConfig(epochs=1, lr=1e-3, batch_size=64,
                                                                               windows_per_epoch=256,
                                                                               epoch_snapshots=False), **kw)


def test_fine_tuning_starts_from_the_runs_weights(tiny_run, tiny_dataset, tmp_path):
    out = tmp_path / "tuned"
    run_experiment(_cfg(tiny_dataset, init_from=str(tiny_run)), out, quiet=True)
    start = load_checkpoint(out / "checkpoint_init.pt")["state_dict"]
    source = load_checkpoint(tiny_run / "checkpoint.pt")["state_dict"]
    assert start.keys() == source.keys()
    for k in source:
        torch.testing.assert_close(start[k], source[k])  # every weight, and the standardisation buffers
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["init_from"]["run"] == str(tiny_run) and cfg["init_from"]["epoch"] >= 1
    assert cfg["init_from"]["resolved"] == str(tiny_run.resolve())
    fresh = tmp_path / "fresh"
    run_experiment(_cfg(tiny_dataset), fresh, quiet=True)
    w = next(k for k in source if k.endswith("weight") and source[k].ndim == 3)  # a KAN convolution's weights
    assert not torch.equal(load_checkpoint(fresh / "checkpoint_init.pt")["state_dict"][w], source[w])
    assert "init_from" not in json.loads((fresh / "config.json").read_text())


@pytest.mark.parametrize("change, message", [
    (dict(model="ckanio-noeksa"), "its model is 'ckanio', this run trains 'ckanio-noeksa'"),
    (dict(model_args={"channels": [8, 8, 8], "head_hidden": 32}), "other model arguments (channels"),
    (dict(init_from="/nonexistent/run"), "run folder does not exist"),
])
def test_another_model_or_arguments_is_refused(tiny_run, tiny_dataset, tmp_path, change, message):
    cfg = _cfg(tiny_dataset, init_from=str(tiny_run))
    cfg = ExperimentConfig(**{**cfg.__dict__, **change})
    with pytest.raises(CkanioError, match=message.replace("(", r"\(")) as e:
        run_experiment(cfg, tmp_path / "r", quiet=True)
    assert "\n" not in str(e.value) and not (tmp_path / "r").exists()


def test_init_from_is_a_train_option():
    from workbench.cli import parse

    assert parse("train", ["--init-from", "sessions/a"]).experiment.init_from == "sessions/a"
