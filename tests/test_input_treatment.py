"""Fed alike: every network can read its input standardised with the training split's per-channel mean
and std (``TrainConfig.input_treatment``), stored in the model, its checkpoint and its ONNX graph; the
baselines' "as published" raw input stays available; old checkpoints load as raw."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ckanio.config.experiment import FORMAT_VERSION, ExperimentConfig, migrate
from ckanio.config.train import TrainConfig
from ckanio.data.windows import WindowConfig
from ckanio.models import create_model, list_models
from ckanio.models.layers.standardize import InputStandardization

NETWORKS = [m for m in list_models() if m != "pdr"]  # pdr: closed-form physics on raw input


def _small(name: str) -> torch.nn.Module:
    window = 100 if name == "rnin" else 200
    kw = {"in_channels": 6, "out_dim": 2, "window": window}
    if name == "rnin":
        kw["context_windows"] = 2
    if name.startswith("ckanio"):
        kw.update(channels=[8, 16, 16], head_hidden=32)
    return create_model(name, **kw).eval(), (2 * window if name == "rnin" else window)


@pytest.mark.parametrize("name", NETWORKS)
def test_every_network_standardises_in_front(name):
    """Independent check: the model with statistics (m, s) on raw x equals the model without them on
    (x - m) / s, for every registered network."""
    torch.manual_seed(0)
    model, n = _small(name)
    x = torch.randn(3, 6, n) * 2 + 9.81 * torch.tensor([0, 0, 0, 0, 0, 1.0])[:, None]
    mean, std = torch.tensor([0.1, -0.2, 0.0, 0.3, 0.0, 9.8]), torch.tensor([0.5, 0.6, 0.7, 1.5, 1.4, 1.2])
    with torch.no_grad():
        raw = model((x - mean[:, None]) / std[:, None])
        if hasattr(model, "set_input_stats") and not isinstance(getattr(model, "input_norm", None), InputStandardization):
            model.set_input_stats(mean, std)
        else:
            model.input_norm.set(mean, std)
        torch.testing.assert_close(model(x), raw, rtol=1e-5, atol=1e-5)
    keys = model.state_dict().keys()
    assert {"input_norm.mean", "input_norm.std"} <= set(keys) or {"input_mean", "input_std"} <= set(keys)


def test_old_checkpoints_load_as_raw_input():
    model, _ = _small("ronin-resnet")
    state = {k: v for k, v in model.state_dict().items() if not k.startswith("input_norm.")}
    model.input_norm.set(torch.ones(6), torch.full((6,), 2.0))
    model.load_state_dict(state)  # strict: the missing buffers are the identity, as the old model read its input
    assert not model.input_norm.active


def test_migration_keeps_old_runs_as_published():
    d = migrate({"format_version": 3, "model": {"name": "ronin-resnet"}, "train": {"lr": 1e-3}})
    assert d["train"]["input_treatment"] == "as-published" and d["format_version"] == FORMAT_VERSION
    assert ExperimentConfig.from_dict(d).train.input_treatment == "as-published"
    assert TrainConfig().input_treatment == "standardised"


@pytest.mark.parametrize("treatment", ["standardised", "as-published"])
def test_the_plan_sets_the_training_split_statistics(tiny_dataset, tmp_path, treatment):
    from ckanio.engine.plan import resolve
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ronin-resnet", windows=WindowConfig(stride=50),
                           train=TrainConfig(epochs=1, input_treatment=treatment))
    plan = resolve(cfg, tmp_path / "run")
    mean, std = plan.train_set.channel_stats()
    if treatment == "standardised":
        np.testing.assert_allclose(plan.model.input_norm.mean.numpy(), mean, rtol=1e-6)
        np.testing.assert_allclose(plan.model.input_norm.std.numpy(), std, rtol=1e-6)
        assert abs(mean[5] - 9.81) < 0.2  # gravity on world z is in the mean it removes
    else:
        assert not plan.model.input_norm.active
    ck = resolve(ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args={"channels": [8, 16, 16]},
                                  windows=WindowConfig(stride=50), train=TrainConfig(input_treatment=treatment)),
                 tmp_path / "run2")
    np.testing.assert_allclose(ck.model.input_mean.numpy(), mean, rtol=1e-6)  # CKANIO standardises under both


def test_standardised_inputs_with_and_without_gravity_are_the_same(tiny_dataset, tmp_path):
    """Why the gravity ablation only means something as published: subtracting g from acc z moves the
    training mean by g as well, so the standardised windows agree to float rounding."""
    from ckanio.engine.plan import resolve
    sets = []
    for remove in (False, True):
        cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ronin-resnet",
                               windows=WindowConfig(stride=50, remove_gravity=remove), train=TrainConfig(epochs=1))
        plan = resolve(cfg, tmp_path / f"r{remove}")
        x, _ = plan.val_set.gather(np.arange(8))
        with torch.no_grad():
            sets.append(plan.model.input_norm(x))
    torch.testing.assert_close(sets[0], sets[1], rtol=0, atol=1e-4)


def test_the_onnx_graph_holds_the_standardisation():
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.onnx_export import max_difference, onnx_bytes
    model, n = _small("ronin-resnet")
    model.input_norm.set(torch.tensor([0.1, -0.2, 0.0, 0.3, 0.0, 9.8]), torch.tensor([0.5, 0.6, 0.7, 1.5, 1.4, 1.2]))
    data = onnx_bytes(model, n)
    assert max_difference(data, model, n) < 1e-4
    model.input_norm.set(torch.zeros(6), torch.ones(6))
    assert max_difference(data, model, n) > 1e-2  # the graph carries its own statistics, not the identity's
