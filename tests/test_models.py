"""Every registered model: output shape, finite output, every parameter receives a gradient;
checkpoints rebuild their model; the registry refuses duplicates."""

import pytest
import torch

from ckanio.models import create_model, list_models, register_model
from ckanio.runs import model_from_checkpoint

SMALL = {"ckanio": {"channels": [8, 16, 16], "head_hidden": 16}, "ckanio-noeksa": {"channels": [8, 16, 16], "head_hidden": 16}}


@pytest.mark.parametrize("name", list_models())
@pytest.mark.parametrize("out_dim", [2, 3])
def test_forward_backward(name, out_dim):
    torch.manual_seed(0)
    model = create_model(name, out_dim=out_dim, **SMALL.get(name, {}))
    x = torch.randn(4, 6, 200) * 5
    y = model(x)
    assert y.shape == (4, out_dim) and torch.isfinite(y).all()
    y.square().sum().backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not torch.isfinite(p.grad).all()]
    assert not missing, f"parameters without a finite gradient: {missing}"


def test_baselines_match_the_original_parameter_counts():
    # from the original projects' own classes (../shared/notes/datasets-and-metrics.md)
    assert sum(p.numel() for p in create_model("ronin-resnet").parameters()) == 4_634_882
    assert sum(p.numel() for p in create_model("ronin-lstm").parameters()) == 205_832


def test_default_ckanio_is_the_documented_architecture():
    model = create_model("ckanio")
    assert model.length_r == 25 and model.eksa is not None
    assert sum(p.numel() for p in model.parameters()) == 1_395_842
    assert create_model("ckanio-noeksa").eksa is None


def test_checkpoint_rebuilds_the_model(tmp_path):
    model = create_model("ckanio", **SMALL["ckanio"])
    model.set_input_stats(torch.arange(6.0), torch.ones(6) * 2)
    from ckanio.models.ckanio import config_dict
    ckpt = {"model": "ckanio", "model_args": config_dict(model), "state_dict": model.state_dict()}
    torch.save(ckpt, tmp_path / "c.pt")
    again = model_from_checkpoint(torch.load(tmp_path / "c.pt", weights_only=True), tmp_path / "c.pt")
    x = torch.randn(2, 6, 200)
    model.eval()
    torch.testing.assert_close(again(x), model(x))


def test_registry_refuses_duplicates_and_unknown_names():
    with pytest.raises(ValueError, match="already registered"):
        register_model("ckanio")(lambda **kw: None)
    with pytest.raises(KeyError, match="unknown model"):
        create_model("no-such-model")
