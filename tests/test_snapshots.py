"""Epoch snapshots (RUN/epochs.h5): one row per epoch, the last one equal to the trained model,
resumed runs without duplicate epochs, and the size per epoch of the default CKANIO."""

import dataclasses

import numpy as np
import pytest
import torch
from conftest import TINY_MODEL

from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
from ckanio.explain.kan.edges import basis_values, edge_coefficients
from ckanio.explain.kan.snapshots import GRID, EpochSnapshots, read_snapshots
from ckanio.models.layers.chebykan import chebykan_layers
from ckanio.storage.run_folder import load_model


def _cfg(data, epochs=3):
    return ExperimentConfig(data=f"ronin:{data}", model_args=dict(TINY_MODEL), windows=WindowConfig(stride=40),
                            train=TrainConfig(epochs=epochs, lr=1e-3, batch_size=64, seed=3, patience=epochs))


def test_every_epoch_is_kept_and_the_last_is_the_trained_model(tiny_dataset, tmp_path):
    run_experiment(_cfg(tiny_dataset), tmp_path / "run", quiet=True)
    snap = read_snapshots(tmp_path / "run")
    assert snap["epoch"].tolist() == [1, 2, 3] and snap["eksa"].shape[:2] == (3, 3)
    model = load_model(tmp_path / "run", "checkpoint_last.pt")
    for name, layer in chebykan_layers(model):
        want = (edge_coefficients(layer) @ basis_values(layer, GRID[None])[0]).mean(0)
        np.testing.assert_allclose(snap[f"{name}/curves"][-1], want, rtol=2e-3, atol=2e-3)  # float16
        assert snap[f"{name}/importance"].shape == (3, layer.out_channels, layer.in_channels)
    assert not np.allclose(snap["stem.0/curves"][0], snap["stem.0/curves"][-1])  # training moved them
    hist = (tmp_path / "run" / "history.csv").read_text().splitlines()
    assert "snapshot_seconds" in hist[0]


def test_a_resumed_run_keeps_one_row_per_epoch(tiny_dataset, tmp_path, monkeypatch):
    import ckanio.engine.trainer as train_mod
    real = train_mod.log

    def dying(msg, quiet=False):
        real(msg, quiet)
        if msg.startswith("epoch 2:"):
            raise KeyboardInterrupt
    monkeypatch.setattr(train_mod, "log", dying)
    with pytest.raises(KeyboardInterrupt):
        run_experiment(_cfg(tiny_dataset), tmp_path / "run", quiet=True)
    monkeypatch.setattr(train_mod, "log", real)
    run_experiment(_cfg(tiny_dataset), tmp_path / "run", resume=True, quiet=True)
    assert read_snapshots(tmp_path / "run")["epoch"].tolist() == [1, 2, 3]


def test_off_and_for_models_without_kan_layers_nothing_is_written(tiny_dataset, tmp_path):
    cfg = _cfg(tiny_dataset, 1)
    run_experiment(dataclasses.replace(cfg, train=dataclasses.replace(cfg.train, epoch_snapshots=False)),
                   tmp_path / "off", quiet=True)
    assert read_snapshots(tmp_path / "off") is None
    run_experiment(dataclasses.replace(cfg, model="ronin-tcn", model_args={"channels": [8, 8, 8, 8, 8, 8]}),
                   tmp_path / "tcn", quiet=True)
    assert read_snapshots(tmp_path / "tcn") is None


def test_size_per_epoch_of_the_default_ckanio(tmp_path):
    from ckanio.models import create_model
    model = create_model("ckanio")
    snaps = EpochSnapshots(tmp_path, model, torch.randn(64, 6, 200))
    sizes = []
    for e in range(1, 11):
        snaps.record(model, e, 0.1, 0.2)
        sizes.append((tmp_path / "epochs.h5").stat().st_size)
    per_epoch = (sizes[-1] - sizes[1]) / 8             # the growth per epoch, past the file's fixed overhead
    print(f"epochs.h5: {per_epoch / 1e3:.0f} KB per epoch for the default CKANIO (10 epochs: {sizes[-1] / 1e6:.2f} MB)")
    assert per_epoch < 110e3
