"""Integrated gradients of every registered model: completeness (attributions sum to
f(x) - f(baseline) within 1 %), a planted dependence, and the model input of a window."""

import numpy as np
import pytest
import torch

pytest.importorskip("captum")

from ckanio.explain.attribution import attribute, model_input  # noqa: E402
from ckanio.models import create_model, list_models  # noqa: E402

SMALL = {"ckanio": {"channels": [8, 16, 16], "head_hidden": 16},  # the same architectures, narrower (fast)
         "ronin-resnet": {"group_sizes": [1, 1, 1, 1], "base_plane": 16, "fc_dim": 64},
         "tlio": {"group_sizes": [1, 1, 1, 1], "base_plane": 16},
         "rnin": {"group_sizes": [1, 1, 1, 1], "lstm_size": 32, "context_windows": 3},
         "ronin-lstm": {"hidden": 32, "layers": 2},
         "ronin-tcn": {"channels": [16, 16, 16, 16, 16, 16]}}


def window(model, seed=0):
    rng = np.random.default_rng(seed)
    n = 200 * getattr(model, "context_windows", 1)
    t = np.arange(n) / 200
    x = np.stack([0.3 * np.sin(2 * np.pi * 1.8 * t + k) for k in range(6)]) + rng.normal(0, 0.2, (6, n))
    x[5] += 9.81  # world-frame specific force: gravity up
    return torch.tensor(x[None], dtype=torch.float32)


@pytest.mark.parametrize("name", [m for m in list_models() if m != "pdr"])  # pdr: a step count, not a network
def test_completeness_for_every_registered_model(name):
    torch.manual_seed(0)
    kwargs = SMALL.get(name.split("-")[0] if name.startswith("ckanio") else name, {})
    # float64: an untrained model's f(x) - f(baseline) can be ~1e-4, near float32's resolution of f
    model = create_model(name, out_dim=2, window=200, **kwargs).double().eval()
    x = window(model).double()
    for target in (("speed", "vx") if name == "ckanio" else ("speed",)):
        a = attribute(model, x, target=target)  # points double from 128 until captum's delta is within 1 %
        assert a.values.shape == x.shape[1:]
        gap = a.f_x - a.f_baseline
        assert abs(a.values.sum() - gap) <= 0.01 * abs(gap) + 1e-6, (name, target, a.values.sum(), gap)


class Linear(torch.nn.Module):
    """vx = sum over time of 2 * gyro z (channel 2); vy = 0: only gyro z can matter."""
    def forward(self, x):
        return torch.stack([2 * x[:, 2].mean(dim=1), 0 * x[:, 0].mean(dim=1)], dim=1)


def test_a_planted_dependence_is_found_where_it_is():
    x = window(Linear()).double()
    a = attribute(Linear(), x, target="vx", baseline="zero")
    np.testing.assert_allclose(a.values[2], 2 * x[0, 2].numpy() / x.shape[2], rtol=1e-5)  # exact for a linear model
    assert np.abs(np.delete(a.values, 2, axis=0)).max() == 0.0


def test_model_input_takes_the_history_before_the_window():
    feats = np.arange(50 * 6, dtype=np.float32).reshape(50, 6)
    pred = {"features": feats, "window_start": np.array([0, 10, 20])}
    x = model_input(pred, 2, window=10, history=3)
    assert x.shape == (1, 6, 30)
    np.testing.assert_array_equal(x[0, :, -10:].numpy(), feats[20:30].T)      # the window itself last
    np.testing.assert_array_equal(x[0, :, :10].numpy(), feats[0:10].T)        # two windows before it
    first = model_input(pred, 0, window=10, history=3)
    np.testing.assert_array_equal(first[0, :, :20].numpy(), np.repeat(feats[:1].T, 20, axis=1))  # repeats sample 0
