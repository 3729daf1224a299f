"""CKANIO's first stages once per walk (ckanio/deploy/shared_prefix.py) against the per-window inference copy on the
same windows: exact where it applies, not applied where it cannot be."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

import ckanio.deploy.backends as backends
import ckanio.deploy.shared_prefix as shared_prefix
from ckanio.data.dataset import load_dataset
from ckanio.data.windows import WindowConfig, WindowSet
from ckanio.deploy.backends import Backend
from ckanio.deploy.shared_prefix import plan_prefix
from ckanio.eval.predict import predict_with_frames
from ckanio.models.registry import create_model
from conftest import TINY_MODEL


def _model(**kw) -> torch.nn.Module:
    """A CKANIO whose blocks are not their shortcuts (standard start, BatchNorm statistics drawn): every border
    position then depends on the samples the window's zero padding replaces."""
    torch.manual_seed(0)
    model = create_model("ckanio", in_channels=6, out_dim=2, window=200, residual_init="standard",
                         **{**TINY_MODEL, **kw})
    g = torch.Generator().manual_seed(1)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.copy_(torch.randn(m.num_features, generator=g) * 0.3)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.randn(m.num_features, generator=g))
    model.set_input_stats(torch.zeros(6), torch.full((6,), 2.0))
    return model.eval()


@pytest.fixture(scope="module")
def walks(tiny_dataset):
    return load_dataset(f"ronin:{tiny_dataset}")[:3]


def _both(model, ws):
    shared = Backend(model, "torch").predict_windows(ws)
    x, _ = ws.gather(np.arange(len(ws)))
    return shared, Backend(model, "torch", share_prefix=False)(x)


def test_plan_of_the_defaults():
    model = Backend(create_model("ckanio", in_channels=6, out_dim=2, window=200), "torch").model
    # stem k7 s2 and stage 1's two k3: S = 2, R = 3 + 2 * 1 + 2 * 1 = 7; j < 4 reaches below 0 (2 j - 7 < 0),
    # j > 96 above 199 (2 j + 7 > 199); the left slice needs samples 0..2*3+7 = 13
    assert plan_prefix(model, 200, 10) == shared_prefix.PrefixPlan(2, 2, 7, 100, 4, 3, 14)
    # stride 20 lines stage 2 up too: S = 4; its k3 at stride 2 (reach 1 x 2) and k3 at stride 4 (1 x 4) add 6
    p20 = plan_prefix(model, 200, 20)
    assert (p20.stages, p20.stride, p20.reach, p20.length) == (3, 4, 7 + 2 + 4, 50)
    assert plan_prefix(model, 200, 5) is None        # an odd stride lines up with no stage


@pytest.mark.parametrize("stride", [10, 20, 4])
def test_shared_equals_per_window(walks, stride):
    ws = WindowSet(walks, WindowConfig(stride=stride))
    shared, per_window = _both(_model(), ws)
    assert shared is not None and shared.shape == per_window.shape
    torch.testing.assert_close(shared, per_window, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("kw", [{"stem_kernel": 5, "kernel_size": 5}, {"degree": 3, "base_branch": True},
                                {"eksa": False, "blocks": [2, 1, 1]}])
def test_shared_equals_per_window_other_networks(walks, kw):
    ws = WindowSet(walks, WindowConfig())
    shared, per_window = _both(_model(**kw), ws)
    torch.testing.assert_close(shared, per_window, atol=1e-5, rtol=1e-5)


def test_walk_in_many_segments(walks, monkeypatch):
    monkeypatch.setattr(shared_prefix, "SEGMENT", 7)  # segment edges everywhere: the margins must cover the reach
    ws = WindowSet(walks, WindowConfig())
    shared, per_window = _both(_model(), ws)
    torch.testing.assert_close(shared, per_window, atol=1e-5, rtol=1e-5)


def test_borders_are_needed(walks, monkeypatch):
    """The check can fail: one border position too few on either side changes the result."""
    ws = WindowSet(walks, WindowConfig())
    model = _model()
    _, per_window = _both(model, ws)
    plan = plan_prefix(Backend(model, "torch").model, 200, 10)
    for short in ({"left": plan.left - 1}, {"right": plan.right - 1}):
        monkeypatch.setattr(backends, "plan_prefix", lambda *a, s=short: dataclasses.replace(plan, **s))
        got = Backend(model, "torch").predict_windows(ws)
        assert (got - per_window).abs().max() > 1e-3, short


def test_predict_uses_it_and_falls_back(walks, monkeypatch):
    ws = WindowSet(walks, WindowConfig(stride=5))             # no stage lines up: the per-window path
    model = _model()
    runner = Backend(model, "torch")
    assert runner.predict_windows(ws) is None
    v, _ = predict_with_frames(model, ws, backend=runner)
    x, _ = ws.gather(np.arange(len(ws)))
    np.testing.assert_allclose(v, runner(x).numpy(), atol=1e-6)
    calls = []
    monkeypatch.setattr(backends, "predict_shared", lambda *a, **k: calls.append(1) or torch.zeros(len(a[2]), 2))
    predict_with_frames(model, WindowSet(walks, WindowConfig()), backend=runner)
    assert len(calls) == len(walks)                           # one walk-shared pass per walk


@pytest.mark.parametrize("name,kw", [("ronin-resnet", {}), ("ckanio", {"frame": "canonical", **TINY_MODEL}),
                                     ("ckanio", {"amplitude": "normalized", **TINY_MODEL})])
def test_not_applied(walks, name, kw):
    model = create_model(name, in_channels=6, out_dim=2, window=200, **kw).eval()
    assert plan_prefix(Backend(model, "torch").model, 200, 10) is None
    assert Backend(model, "torch").predict_windows(WindowSet(walks, WindowConfig())) is None
    assert Backend(_model(), "torch", precision="bf16").share_prefix is False   # the fp32 per-sample numbers only
