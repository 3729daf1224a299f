"""Every registered model: output shape, finite output, every parameter receives a gradient;
checkpoints rebuild their model; the registry refuses duplicates."""

import pytest
import torch

from ckanio.models import create_model, list_models, model_info, register_model
from ckanio.storage.run_folder import model_from_checkpoint

SMALL = {"ckanio": {"channels": [8, 16, 16], "head_hidden": 16}, "ckanio-noeksa": {"channels": [8, 16, 16], "head_hidden": 16}}


def input_channels(name: str) -> int:
    return 9 if "forward_axis" in model_info(name).inputs else 6


@pytest.mark.parametrize("name", list_models())
@pytest.mark.parametrize("out_dim", [2, 3])
def test_forward_backward(name, out_dim):
    torch.manual_seed(0)
    model = create_model(name, out_dim=out_dim, window=200, **SMALL.get(name, {}))
    # RNIN reads its window and the windows before it, end to end; PDR reads the forward axis too
    x = torch.randn(4, input_channels(name), 200 * getattr(model, "context_windows", 1)) * 5
    y = model(x)
    assert y.shape == (4, out_dim) and torch.isfinite(y).all()
    loss = y.square().sum()
    if hasattr(model, "forward_with_sigma"):  # the log-sigma head learns only under the NLL loss
        mean, log_sigma = model.forward_with_sigma(x)
        assert log_sigma.shape == mean.shape
        loss = loss + log_sigma.sum()
    loss.backward()
    # the mean kernel ignores q and k by definition; its W_q, W_k only draw the exp(rho^2) reference map
    unused = ("eksa.q.", "eksa.k.") if name == "ckanio-mean" else ()
    missing = [n for n, p in model.named_parameters()
               if not n.startswith(unused) and (p.grad is None or not torch.isfinite(p.grad).all())]
    assert not missing, f"parameters without a finite gradient: {missing}"
    dead = [n for n, p in model.named_parameters() if p.grad is not None and not p.grad.abs().sum() > 0]
    if getattr(getattr(model, "cfg", None), "residual_init", None) == "zero":
        # every ResCKAN block starts as its shortcut (bn2's gamma = 0): at the first step only gamma (and beta) learn,
        # and the branch inside is silent; one step later every parameter has a gradient
        branch = {n for n, _ in model.named_parameters() if n.startswith("resckan.") and ".bn2." not in n
                  and ".shortcut." not in n}
        assert set(dead) == branch, sorted(set(dead) ^ branch)
        torch.optim.SGD(model.parameters(), lr=1e-2).step()
        model.zero_grad()
        model(x).square().sum().backward()
        dead = [n for n, p in model.named_parameters() if p.grad is not None and not p.grad.abs().sum() > 0]
    assert not dead, f"parameters whose gradient is exactly zero: {dead}"


# the originals' counts (../shared/notes/datasets-and-metrics.md) at their own window and output
ORIGINALS = [("ronin-resnet", {}, 4_634_882), ("ronin-lstm", {}, 205_832), ("ronin-tcn", {}, 540_488),
             ("rnin", {"window": 100, "out_dim": 3}, 5_358_342), ("imunet", {}, 3_661_618),
             ("tlio", {"window": 200, "out_dim": 3}, 5_424_646)]


@pytest.mark.parametrize("name,args,count", ORIGINALS)
def test_baselines_match_the_original_parameter_counts(name, args, count):
    assert sum(p.numel() for p in create_model(name, **args).parameters()) == count


@pytest.mark.parametrize("name", ["tlio", "rnin"])
def test_forward_is_the_mean_head(name):
    model = create_model(name, window=200, out_dim=2).eval()
    x = torch.randn(3, 6, 200 * getattr(model, "context_windows", 1))
    with torch.no_grad():
        mean, log_sigma = model.forward_with_sigma(x)
        torch.testing.assert_close(model(x), mean)
    assert (log_sigma >= -5).all() and (log_sigma <= 5).all()


def test_tlio_heads_are_the_originals_size():
    model = create_model("tlio", out_dim=3)
    assert sum(p.numel() for p in model.mean_head.parameters()) == 789_251
    assert sum(p.numel() for p in model.log_sigma_head.parameters()) == 789_251


def test_tcn_is_causal_and_sees_the_whole_window():
    model = create_model("ronin-tcn").eval()
    assert model.receptive_field == 253 >= 200
    x = torch.randn(1, 6, 200)
    x2 = x.clone()
    x2[..., 0] += 10.0  # the first frame still reaches the output (receptive field covers the window)
    with torch.no_grad():
        assert not torch.allclose(model(x), model(x2))


def test_imunet_refuses_windows_its_noise_layer_cannot_take():
    with pytest.raises(ValueError, match="noise layer needs"):
        create_model("imunet", window=300)


def test_rnin_refuses_an_input_without_its_context():
    model = create_model("rnin", window=200, out_dim=2)
    with pytest.raises(ValueError, match="expects 10 windows"):
        model(torch.randn(2, 6, 200))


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
    from ckanio.utils.errors import UsageError
    with pytest.raises(UsageError, match="unknown model no-such-model; registered: ronin-resnet, "):
        create_model("no-such-model")
