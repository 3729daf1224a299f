"""The working forms beside the faithful CKANIO ("CKANIO that learns"): each against an independent formula,
recorded in the run, migrated for old runs; and the tuning rule that can rank."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from ckanio.models import create_model
from ckanio.models.layers.chebykan import ChebyKANConv1d
from tests.conftest import TINY_MODEL


def test_zero_residual_init_starts_every_block_as_its_shortcut():
    torch.manual_seed(0)
    model = create_model("ckanio", **TINY_MODEL, residual_init="zero")
    x = torch.randn(3, 8, 50)
    for block in model.resckan:
        assert (block.bn2.weight == 0).all() and (block.bn1.weight == 1).all()
    block = model.resckan[0]  # 8 -> 8, identity shortcut
    block.train()
    assert torch.equal(block(x), x)                                   # train mode: BN gives beta = 0
    assert all((b.bn2.weight == 0).all() for b in create_model("ckanio", **TINY_MODEL).resckan)   # the default
    standard = create_model("ckanio", **TINY_MODEL, residual_init="standard")                      # the faithful form
    assert all((b.bn2.weight == 1).all() for b in standard.resckan)
    with pytest.raises(ValueError, match="residual_init"):
        create_model("ckanio", **TINY_MODEL, residual_init="half")


def test_base_branch_adds_silu_convolution_and_is_folded_and_measured_exactly():
    from ckanio.deploy.fold import inference_copy
    from ckanio.explain.kan.edges import importance
    torch.manual_seed(1)
    layer = ChebyKANConv1d(3, 4, kernel_size=3, stride=2, degree=3, base=True)
    plain = ChebyKANConv1d(3, 4, kernel_size=3, stride=2, degree=3)
    plain.weight.data.copy_(layer.weight.data)
    x = torch.randn(2, 3, 21) * 2
    want = plain(x) + F.conv1d(F.silu(x), layer.base_weight, stride=2, padding=1)
    assert torch.allclose(layer(x), want, atol=1e-6)
    # the edge's curve and importance include w_b silu(x): importance = std over the inputs of phi(x), computed here
    # by evaluating the curve on the samples themselves
    samples = (torch.randn(3, 500) * 1.5).double()
    imp = importance(layer, samples.numpy())
    curves = np.stack([layer.activation_curves(samples[c].float()).double().numpy()[:, c] for c in range(3)], 1)
    assert np.allclose(imp, curves.std(axis=-1), rtol=1e-4)
    model = create_model("ckanio", **TINY_MODEL, base_branch=True).eval()
    with torch.no_grad():
        for m in model.modules():
            if isinstance(m, torch.nn.BatchNorm1d):  # non-trivial statistics, so the fold has work to do
                m.running_mean.uniform_(-0.5, 0.5)
                m.running_var.uniform_(0.5, 2.0)
        xin = torch.randn(4, 6, 200)
        assert torch.allclose(inference_copy(model)(xin), model(xin), atol=1e-5)


def test_pooled_xy_statistics_commute_with_the_yaw_augmentation(tiny_dataset):
    from ckanio.data.dataset import load_dataset
    from ckanio.data.windows import WindowConfig, WindowSet, rotate_yaw
    ws = WindowSet(load_dataset(f"ronin:{tiny_dataset}")[:3], WindowConfig(stride=50))
    x = ws.features[:400].reshape(4, 100, 6)
    y = np.zeros((4, 2), np.float32)
    yaw = np.array([0.3, 1.2, 2.5, -2.0])

    def standardise(a, stats):
        return (a - stats[0]) / stats[1]

    for xy, commutes in (("pooled", True), ("per-channel", False)):
        stats = ws.channel_stats(xy)
        a = standardise(rotate_yaw(x, y, yaw)[0], stats)
        b = rotate_yaw(standardise(x, stats), y, yaw)[0]
        assert np.allclose(a, b, atol=1e-4) == commutes, xy
    mean, std = ws.channel_stats("pooled")
    f = ws.features.astype(np.float64)
    assert mean[0] == mean[1] == 0 and std[0] == std[1] == pytest.approx(np.sqrt((f[:, :2] ** 2).sum(1).mean() / 2), rel=1e-5)
    assert mean[5] == pytest.approx(f[:, 5].mean(), rel=1e-5)         # z keeps its own statistics


def test_clip_and_warmup_act_on_the_step_and_leave_the_schedule_alone():
    from ckanio.engine.trainer import _step
    torch.manual_seed(0)
    lin = torch.nn.Linear(4, 1)
    opt = torch.optim.SGD(lin.parameters(), lr=1.0)
    x, y = torch.randn(8, 4) * 100, torch.randn(8, 1)
    before = torch.cat([p.detach().flatten().clone() for p in lin.parameters()])
    _step(lambda a, b, nll: ((lin(a) - b) ** 2).mean(), opt, x, y, False, clip=0.5, lr_scale=0.25)
    after = torch.cat([p.detach().flatten() for p in lin.parameters()])
    assert float((after - before).norm()) == pytest.approx(0.25 * 0.5, rel=1e-5)   # lr 0.25 x the clipped norm 0.5
    assert opt.param_groups[0]["lr"] == 1.0                                         # the group's LR is restored


def test_warmup_and_a_true_prefix_in_a_real_run(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.explain.health import read_health
    from ckanio.storage.run_folder import read_history

    def run(name, **train):
        cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args=dict(TINY_MODEL),
                               windows=WindowConfig(stride=40), train=TrainConfig(
                                   batch_size=64, lr=1e-3, lr_schedule="cosine", epoch_snapshots=False, **train))
        run_experiment(cfg, tmp_path / name, quiet=True, validate_only=True)
        return tmp_path / name

    warm = run("warm", epochs=1, warmup_steps=4, health_every=1)
    h = read_health(warm)
    t, lo = h["steps_per_epoch"], 1e-5                                               # cosine over the epoch, to lr/100
    cosine = [lo + (1e-3 - lo) * (1 + math.cos(math.pi * (s - 1) / t)) / 2 for s in range(1, 7)]
    assert h["lr"][:6] == pytest.approx([c * min(1, s / 4) for s, c in zip(range(1, 7), cosine)], rel=1e-4)
    short = read_history(run("prefix", epochs=1, schedule_epochs=2, health_every=0))
    full = read_history(run("full", epochs=2, health_every=0))
    assert short[0]["val_loss"] == full[0]["val_loss"] and short[0]["lr"] == full[0]["lr"]  # the same first epoch


def test_runs_record_the_working_forms_and_old_runs_migrate_to_the_faithful_ones():
    from ckanio.config.experiment import ExperimentConfig, migrate
    from ckanio.engine.plan import build_model
    _, args = build_model(ExperimentConfig(model="ckanio", model_args=dict(TINY_MODEL)))
    assert (args["residual_init"], args["base_branch"]) == ("zero", False)   # the default, recorded
    old = {"format_version": 4, "model": {"name": "ckanio-noeksa", "args": {}}, "train": {"lr": 1e-3}}
    d = migrate(old)
    assert d["format_version"] == 5 and d["model"]["args"] == {"residual_init": "standard", "base_branch": False}
    assert (d["train"]["warmup_steps"], d["train"]["grad_clip"], d["train"]["xy_stats"], d["train"]["health_every"]) == \
        (0, 0.0, "per-channel", 0)
    assert migrate({"format_version": 4, "model": {"name": "ronin-resnet"}})["model"].get("args", {}) == {}


def test_the_tuning_rule_ranks_ties_and_divergence():
    from ckanio.study.tuning import rank
    from ckanio.utils.errors import RunError
    assert rank({3e-4: 0.100, 1e-3: 0.098, 3e-3: 0.20}, tie=0.05) == 3e-4        # tied within 5 %: the smaller LR
    assert rank({3e-4: 0.120, 1e-3: 0.098, 3e-3: 0.20}, tie=0.05) == 1e-3        # outside the tie: the best
    assert rank({3e-4: math.nan, 1e-3: 0.5, 3e-3: math.inf}, tie=0.05) == 1e-3   # diverged ones always lose
    with pytest.raises(RunError, match="every learning rate of the grid diverged"):
        rank({3e-4: math.nan, 1e-3: math.inf}, tie=0.05, where="synth / ckanio")


def test_a_tuning_run_is_a_true_prefix_of_its_cell(tmp_path):
    from ckanio.config.train import TrainConfig
    from ckanio.study.matrix import Column, MatrixConfig, _experiment
    cfg = MatrixConfig(columns=[Column("c", "ronin:x")], methods=["ckanio"],
                       train=TrainConfig(epochs=4, lr_schedule="cosine"), tune_lr=[1e-3], tune_epochs=1)
    t = _experiment(cfg, cfg.columns[0], "ckanio", 1e-3, tune=True).train
    assert (t.epochs, t.schedule_epochs, t.lr) == (1, 4, 1e-3)
    assert _experiment(cfg, cfg.columns[0], "ckanio", 1e-3).train.schedule_epochs is None
    old = {k: v for k, v in cfg.to_dict().items() if k != "tune_tie"}               # a matrix made before the rule
    assert MatrixConfig.from_dict(old).tune_tie == 0.0                                # keeps the strict minimum
