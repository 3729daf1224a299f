"""Shared fixtures: a tiny synthetic dataset (RoNIN layout) and a tiny model config, so the
default test run stays well under 10 minutes on 2 cores."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import torch

from ckanio.data.synthetic.generate import SynthConfig, write_dataset

# 2 torch threads for the whole run on 2 cores; under pytest-xdist (`make test` runs `-n 2`) the cores are shared
# between the workers, one thread each
torch.set_num_threads(max(1, 2 // int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))))

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
TINY_MODEL = {"channels": [8, 16, 16], "head_hidden": 32}


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> Path:
    """15 synthetic sequences of 20 s at 200 Hz (split 12/1/2: two test sequences)."""
    root = tmp_path_factory.mktemp("data") / "tiny"
    return write_dataset(root, n_sequences=15, seed=1, cfg=SynthConfig(duration_s=20.0))


@pytest.fixture(scope="session")
def tiny_run(tiny_dataset, tmp_path_factory) -> Path:
    """A finished 1-epoch run of a small CKANIO on the tiny dataset."""
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment

    run = tmp_path_factory.mktemp("runs") / "tiny"
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=20), train=TrainConfig(epochs=2, lr=1e-3, batch_size=64))
    run_experiment(cfg, run, quiet=True)
    return run


@pytest.fixture(scope="session")
def two_runs(tiny_run, tmp_path_factory) -> list[Path]:
    """The tiny run and a copy whose predictions are shifted by 1 m in x, as a second 'model'."""
    import shutil

    import h5py

    other = tmp_path_factory.mktemp("cmp") / "shifted"
    shutil.copytree(tiny_run, other)
    with h5py.File(other / "predictions.h5", "r+") as f:
        for g in f.values():
            g["p_pred"][:, 0] += 1.0
    return [tiny_run, other]


@pytest.fixture(scope="session")
def resnet_run(tiny_dataset, tmp_path_factory) -> Path:
    """A 1-epoch RoNIN ResNet run on the tiny dataset (a model without ChebyKAN layers)."""
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment

    run = tmp_path_factory.mktemp("runs") / "resnet"
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ronin-resnet", windows=WindowConfig(stride=20),
                           train=TrainConfig(epochs=1, lr=1e-3, batch_size=64))
    run_experiment(cfg, run, quiet=True)
    return run


def sigint_default() -> None:
    """preexec_fn for a CLI started to be Ctrl-C'd: a runner started in the background (nohup, `cmd &`)
    hands its children SIGINT ignored, and Python then installs no KeyboardInterrupt handler."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)
