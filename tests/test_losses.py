"""The speed-heading loss (TrainConfig.loss "speed-heading", ckanio/engine/trainer.py): hand-computed values, the
shrinkage MSE has and it has not (planted: headings the input cannot tell), and a real run trained with it."""

from __future__ import annotations

import math

import pytest
import torch

from ckanio.engine.trainer import speed_heading_loss
from tests.conftest import TINY_MODEL


def test_hand_computed_values():
    y = torch.tensor([[1.0, 0.0]])
    assert float(speed_heading_loss(y, y)) == 0.0
    # |v^| = 2, |v| = 1, 90 degrees apart: ((2 - 1)^2 + 1 * (1 - 0)) / 2 components
    assert float(speed_heading_loss(torch.tensor([[0.0, 2.0]]), y)) == pytest.approx(1.0)
    # the right speed, the opposite way: (0 + 1 * 2) / 2
    assert float(speed_heading_loss(torch.tensor([[-1.0, 0.0]]), y)) == pytest.approx(1.0)
    y3, p3 = torch.tensor([[0.0, 1.0, 0.5]]), torch.tensor([[0.0, 1.0, -0.5]])   # a vertical part: squared error
    assert float(speed_heading_loss(p3, y3)) == pytest.approx(1.0 / 3)


def test_mse_shrinks_an_uncertain_heading_and_speed_heading_does_not():
    """One constant prediction for walks whose heading the input cannot tell (uniform), all at 1.3 m/s: MSE's best
    constant is the mean vector (near zero: it walks short), speed-heading's has the true speed."""
    g = torch.Generator().manual_seed(0)
    theta = torch.rand(4096, generator=g) * 2 * math.pi
    y = 1.3 * torch.stack([theta.cos(), theta.sin()], 1)
    for loss, want in ((lambda p: ((p - y) ** 2).mean(), 0.0), (lambda p: speed_heading_loss(p, y), 1.3)):
        c = torch.tensor([[0.3, 0.2]], requires_grad=True)
        opt = torch.optim.Adam([c], lr=0.02)
        for _ in range(800):
            opt.zero_grad()
            loss(c.expand_as(y)).backward()
            opt.step()
        assert float(c.detach().norm()) == pytest.approx(want, abs=0.08)


def test_a_run_trains_with_it_and_a_sequence_protocol_refuses_it(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.engine.plan import check_train
    from ckanio.models.registry import model_info
    from ckanio.storage.run_folder import read_history
    from ckanio.utils.errors import UsageError
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                           windows=WindowConfig(stride=40), train=TrainConfig(
                               epochs=2, batch_size=64, lr=1e-3, loss="speed-heading", epoch_snapshots=False,
                               health_every=0))
    run_experiment(cfg, tmp_path / "run", quiet=True, validate_only=True)
    rows = read_history(tmp_path / "run")
    assert len(rows) == 2 and all(math.isfinite(r["val_loss"]) for r in rows)
    with pytest.raises(UsageError, match="speed-heading is a window loss"):
        check_train(TrainConfig(loss="speed-heading", protocol="sequence"), model_info("ronin-lstm"))
    check_train(TrainConfig(loss="speed-heading"), model_info("ronin-resnet"))     # any model with a velocity


def test_groups_are_windows_laid_end_to_end_turned_as_one(tiny_dataset):
    import numpy as np

    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowConfig, WindowSet
    ws = WindowSet(load_dataset(f"ronin:{tiny_dataset}")[:3], WindowConfig(stride=20))
    anchors = ws.group_anchors(4)
    k = ws.cfg.window // ws.cfg.stride
    assert len(anchors) and all(ws.seq_ids[a + 3 * k] == ws.seq_ids[a] for a in anchors)
    assert all(ws.starts[a + 3 * k] - ws.starts[a] == 3 * ws.cfg.window for a in anchors)
    x, y = next(ws.group_batches(16, 4, np.random.default_rng(0), augment=False))
    assert x.shape[0] == 16 and y.shape == (4, 4, 2)
    first = int(np.flatnonzero((ws.targets == y[0, 0].numpy()).all(1))[0])      # the first group's first window
    torch.testing.assert_close(y[0], torch.from_numpy(ws.targets[first + k * np.arange(4)]))
    xa, ya = next(ws.group_batches(16, 4, np.random.default_rng(0), augment=True))
    # one yaw per group: every window of a group turned by the same angle (from its targets)
    ang = torch.atan2(ya[..., 1], ya[..., 0]) - torch.atan2(y[..., 1], y[..., 0])
    spread = torch.angle(torch.exp(1j * (ang - ang[:, :1]).to(torch.complex64)))
    assert float(spread.abs().max()) < 1e-4


def test_the_displacement_loss_and_a_run_with_it(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.engine.trainer import displacement_loss
    from ckanio.storage.run_folder import read_history
    from ckanio.utils.errors import UsageError
    y = torch.zeros(1, 3, 2)
    assert float(displacement_loss(torch.tensor([[1.0, 0], [-1.0, 0], [0.0, 0]]), y)) == 0.0   # errors cancel
    # an error that adds up: 0.5 in x in each of 3 windows: (1.5^2 + 0) / 2 components / 3 windows
    assert float(displacement_loss(torch.tensor([[0.5, 0]] * 3), y)) == pytest.approx(1.5 ** 2 / 2 / 3)

    def cfg(**train):
        return ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                                windows=WindowConfig(stride=40), train=TrainConfig(
                                    epochs=2, batch_size=64, lr=1e-3, loss="displacement", epoch_snapshots=False,
                                    health_every=1, **train))
    run_experiment(cfg(displacement_windows=3), tmp_path / "run", quiet=True, validate_only=True)
    rows = read_history(tmp_path / "run")
    assert len(rows) == 2 and all(math.isfinite(r["val_loss"]) and math.isfinite(r["train_loss"]) for r in rows)
    bad = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", windows=WindowConfig(stride=30),
                           train=TrainConfig(loss="displacement"))
    with pytest.raises(UsageError, match="multiple of --stride 30"):
        run_experiment(bad, tmp_path / "bad", quiet=True, validate_only=True)
    assert not (tmp_path / "bad").exists()
