"""The polar head (ckanio/models/polar.py): the map against an independent numpy form, the speed-and-heading loss
decoupled by it (the heading term moves no speed output, the speed term no direction), every learned network wrapped,
the canonical frame around it still exactly equivariant, CKANIO's shared prefix reading through it, ONNX (it and the
amplitude wrapper, alone and together), refusals, a run trained through the pipeline that records and rebuilds it,
and `compare`'s labels for both wrappers. Also CKANIO's context
windows (``context_windows``): the input it reads and the window history the plan gives it."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from ckanio.engine.trainer import speed_heading_loss
from ckanio.models import create_model
from ckanio.models.polar import PolarHeadModel, polar_velocity
from ckanio.models.registry import list_models, model_info
from ckanio.utils.errors import UsageError
from tests.conftest import TINY_MODEL
from tests.test_amplitude import _windows
from tests.test_canonical_frame import _args, act, group

NETWORKS = [m for m in list_models() if m != "pdr" and "sigma" not in model_info(m).outputs]


def test_the_map_is_the_documented_formula():
    o = torch.tensor([[3.0, 4.0, 0.2], [-1.0, 0.0, -2.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    v = polar_velocity(o).numpy()
    for row, out in zip(o.numpy(), v):
        speed = np.log1p(np.exp(row[2]))
        n = np.hypot(row[0], row[1])
        want = speed * row[:2] / max(n, 1e-6)
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(v[:2], axis=1), np.log1p(np.exp(o[:2, 2].numpy())), rtol=1e-12)
    three = polar_velocity(torch.tensor([[0.0, 2.0, 0.0, -0.7]], dtype=torch.float64))
    torch.testing.assert_close(three, torch.tensor([[0.0, np.log(2.0), -0.7]], dtype=torch.float64))  # vertical as is


def test_the_speed_and_heading_loss_is_decoupled_by_the_head():
    """|v| is the speed output alone and cos(v, y) the direction alone: the heading term's gradient on the speed
    logit is 0 and the speed term's on the direction logits is 0 (a vector head couples both)."""
    torch.manual_seed(0)
    o = torch.randn(16, 3, dtype=torch.float64, requires_grad=True)
    y = torch.randn(16, 2, dtype=torch.float64)
    v = polar_velocity(o)
    s, s_hat = y.norm(dim=1), v.norm(dim=1)
    cos = (v * y).sum(1) / (s * s_hat)
    speed_term, heading_term = ((s_hat - s) ** 2).mean(), (s ** 2 * (1 - cos)).mean()
    g_speed, = torch.autograd.grad(speed_term, o, retain_graph=True)
    g_heading, = torch.autograd.grad(heading_term, o)
    assert g_speed[:, :2].abs().max() < 1e-12 and g_speed[:, 2].abs().min() > 0
    assert g_heading[:, 2].abs().max() < 1e-12 and g_heading[:, :2].abs().max() > 0
    torch.testing.assert_close(speed_heading_loss(v, y), (speed_term + heading_term) / 2)


@pytest.mark.parametrize("name", NETWORKS)
def test_every_learned_network_wrapped_gives_a_speed_and_a_direction(name):
    torch.manual_seed(0)
    m = create_model(name, head="polar", **_args(name)).double().eval()
    assert isinstance(m, PolarHeadModel) and m.recorded_args()["head"] == "polar"
    x = _windows(b=3).repeat(1, 1, getattr(m, "context_windows", 1))
    with torch.no_grad():
        o = m.inner(x)
        assert o.shape == (3, 3)                                          # one more output than the velocity's
        torch.testing.assert_close(m(x), polar_velocity(o), rtol=0, atol=0)
    assert not hasattr(m, "forward_with_sigma") and not hasattr(m, "forward_frames")


def test_the_frame_around_it_stays_exactly_equivariant_and_the_prefix_reads_through_it():
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.shared_prefix import plan_prefix
    torch.manual_seed(0)
    m = create_model("ckanio", head="polar", frame="canonical", frame_hidden=8, **_args("ckanio")).double().eval()
    x = _windows(b=3)
    with torch.no_grad():
        g = group(0.9, True, torch.float64)
        torch.testing.assert_close(m(act(x, g, ("pseudo", "vector"))), m(x) @ g.T, rtol=1e-9, atol=1e-9)
    model = create_model("ckanio", head="polar", **_args("ckanio")).eval()
    with torch.no_grad():
        model.inner.head[-1].bias.copy_(torch.tensor([0.3, -0.2, 0.5]))   # a speed well off softplus(0)
    copy = Backend(model, "torch").model
    assert plan_prefix(copy, 200, 10) is not None                         # CKANIO's first stages shared per walk
    with torch.no_grad():
        h = copy.normalise(x.float())
        torch.testing.assert_close(copy.finish(h, 0), model(x.float()), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("wrappers", [{"head": "polar"}, {"amplitude": "normalized"},
                                      {"head": "polar", "amplitude": "normalized"}])
def test_the_wrappers_export_to_onnx_and_run_the_same(wrappers):
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.backends import Backend
    from ckanio.deploy.onnx_export import onnx_bytes
    torch.manual_seed(0)
    m = create_model("ckanio", **wrappers, **TINY_MODEL).eval()
    b = Backend(m, "onnxruntime", onnx_model=onnx_bytes(m, 200))
    x = _windows().float()
    with torch.no_grad():
        torch.testing.assert_close(b(x), m(x), rtol=1e-4, atol=1e-5)


def test_bad_heads_and_models_without_a_velocity_output_are_refused(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, run_experiment
    with pytest.raises(UsageError, match="head must be vector or polar"):
        create_model("ckanio", head="round", **_args("ckanio"))
    with pytest.raises(UsageError, match="closed form"):
        create_model("pdr", head="polar")
    for name in ("tlio", "ckanio-sigma"):
        with pytest.raises(UsageError, match="sigma output"):
            create_model(name, head="polar", **_args(name))
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ronin-lstm", model_args={"head": "polar"},
                           train=TrainConfig(epochs=1, protocol="sequence"))
    with pytest.raises(UsageError, match="protocol 'sequence'"):
        run_experiment(cfg, tmp_path / "seq", quiet=True)
    assert not (tmp_path / "seq").exists()


def test_a_run_trains_records_and_rebuilds_the_wrapper(tiny_dataset, tmp_path):
    from ckanio import ExperimentConfig, TrainConfig, WindowConfig, run_experiment
    from ckanio.storage.run_folder import load_model, read_config, read_predictions
    cfg = ExperimentConfig(data=f"ronin:{tiny_dataset}", model="ckanio", model_args={"head": "polar", **TINY_MODEL},
                           windows=WindowConfig(stride=40),
                           train=TrainConfig(epochs=1, batch_size=64, lr=1e-3, loss="speed-heading",
                                             epoch_snapshots=False, health_every=0))
    run_experiment(cfg, tmp_path / "run", quiet=True)
    args = read_config(tmp_path / "run")["model"]["args"]
    assert args["head"] == "polar" and args["out_dim"] == 2                # the velocity's dimension, not the inner's
    model = load_model(tmp_path / "run", "checkpoint.pt").eval()
    assert isinstance(model, PolarHeadModel)
    v = next(iter(read_predictions(tmp_path / "run").values()))["v_pred"]
    assert v.shape[1] == 2 and np.isfinite(v).all()


@pytest.mark.parametrize("arg, plain, other", [("head", "vector", "polar"), ("amplitude", "raw", "normalized")])
def test_compare_names_a_wrapper_and_its_explicit_default_is_the_plain_method(tiny_run, arg, plain, other):
    """The wrappers' arguments (ckanio/study/identity.py MODEL_ARG_DEFAULTS): the default written out is the plain
    method, the other value another method, and the labels name both."""
    import copy

    from ckanio.storage.run_folder import read_config
    from ckanio.study.identity import method_labels, method_settings
    run = read_config(tiny_run)
    explicit, wrapped = copy.deepcopy(run), copy.deepcopy(run)
    explicit["model"]["args"][arg] = plain
    wrapped["model"]["args"][arg] = other
    assert method_settings(explicit) == method_settings(run)
    labels = method_labels({"a": method_settings(run), "b": method_settings(wrapped)})
    assert labels == {"a": f"ckanio ({arg}={plain})", "b": f"ckanio ({arg}={other})"}, labels


def test_ckanio_reads_its_context_windows_and_the_plan_gives_it_that_history(tmp_path):
    from ckanio import ExperimentConfig
    from ckanio.engine.plan import check_request
    torch.manual_seed(0)
    m = create_model("ckanio", context_windows=3, **TINY_MODEL).eval()
    assert m.context_windows == 3
    with torch.no_grad():
        assert m(torch.randn(2, 6, 600)).shape == (2, 2)
    with pytest.raises(RuntimeError):
        m(torch.randn(2, 6, 200))                                         # one window is not its input
    with pytest.raises(ValueError, match="context_windows must be a positive integer"):
        create_model("ckanio", context_windows=0, **TINY_MODEL)
    cfg = ExperimentConfig(data="synthetic:nowhere", model="ckanio", model_args={"context_windows": 4, **TINY_MODEL})
    planned = check_request(cfg, tmp_path / "run")[0]
    assert planned.windows.history == 4 and not (tmp_path / "run").exists()
