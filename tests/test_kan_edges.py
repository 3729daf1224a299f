"""Inside the KAN: edge importance against an independent recomputation, symbolic fits of planted
edges, pruning, and `workbench inspect`."""

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from numpy.polynomial import chebyshev as C

from ckanio.explain.kan.edges import (
    edge_curve,
    fit_symbolic,
    importance,
    layer_inputs,
    pruned,
    threshold_for,
)
from ckanio.models.layers.chebykan import ChebyKANConv1d

ROOT = Path(__file__).resolve().parents[1]


def test_importance_is_the_std_of_each_edge_activation_over_its_inputs():
    torch.manual_seed(0)
    layer = ChebyKANConv1d(3, 4, kernel_size=3, degree=4).double()
    x = np.random.default_rng(0).normal(0, [[0.5], [1.0], [2.0]], (3, 700))
    got = importance(layer, x)
    w = layer.weight.detach().numpy().reshape(4, 3, 5, 3).sum(-1)      # taps summed: phi_{o,c}
    for o in range(4):
        for c in range(3):
            phi = C.chebval(np.tanh(x[c]), w[o, c])                       # numpy's own Chebyshev series
            assert got[o, c] == pytest.approx(np.std(phi), rel=1e-9)


def test_layer_inputs_are_what_the_layer_sees():
    torch.manual_seed(1)
    layer = ChebyKANConv1d(2, 3, kernel_size=3, degree=3)
    model = torch.nn.Sequential(torch.nn.Conv1d(6, 2, 1), layer)
    x = torch.randn(5, 6, 40)
    got = layer_inputs(model, x, per_channel=10_000)
    want = model[0](x).detach().transpose(0, 1).flatten(1).numpy()
    np.testing.assert_allclose(got[next(iter(got))], want, rtol=1e-6)


def planted_tanh_edge():
    """A layer whose edge (1, 0) is 0.7 tanh(1.3 x), least-squares in its Chebyshev basis on [-2, 2]."""
    layer = ChebyKANConv1d(2, 2, kernel_size=1, degree=8).double()
    xs = np.linspace(-2, 2, 400)
    coef = C.chebfit(np.tanh(xs), 0.7 * np.tanh(1.3 * xs), 8)
    with torch.no_grad():
        layer.weight.zero_()
        layer.weight.view(2, 2, 9, 1)[1, 0, :, 0] = torch.tensor(coef)
    return layer, xs


def test_symbolic_fit_recovers_a_planted_tanh_edge():
    layer, xs = planted_tanh_edge()
    y = edge_curve(layer, 1, 0, xs)
    assert np.abs(y - 0.7 * np.tanh(1.3 * xs)).max() < 0.02             # the planted curve is in the layer
    fit = fit_symbolic(xs, y)
    assert fit.function == "tanh" and fit.r2 > 0.99
    assert fit.a == pytest.approx(0.7, rel=0.05) and fit.b == pytest.approx(1.3, rel=0.1)
    assert fit_symbolic(xs, 2 * xs + 1).formula() == "2·x +1"
    assert fit_symbolic(xs, np.full_like(xs, 3.0)).function == "0"


def test_pruning_threshold_zero_changes_no_prediction_and_weights_come_back():
    torch.manual_seed(2)
    model = torch.nn.Sequential(ChebyKANConv1d(6, 4, 3, 1, 4), ChebyKANConv1d(4, 2, 3, 1, 4)).eval()
    x = torch.randn(3, 6, 30)
    inputs = layer_inputs(model, x)
    scores = {n: importance(m, inputs[n]) for n, m in [("0", model[0]), ("1", model[1])]}
    before = model(x).detach().clone()
    with pruned(model, scores, threshold_for(scores, 0.0)) as cut:
        assert cut == 0.0 and torch.equal(model(x), before)
    with pruned(model, scores, threshold_for(scores, 0.5)) as cut:
        assert cut == pytest.approx(0.5, abs=0.05) and not torch.equal(model(x), before)
        zeroed = model[0].weight.view(4, 6, 5, 3).abs().sum((2, 3)) == 0
        assert torch.equal(zeroed, torch.as_tensor(scores["0"] < threshold_for(scores, 0.5)))
    assert torch.equal(model(x), before)                                 # restored


def test_inspect_cli_writes_importance_and_refuses_a_model_without_kan(tiny_run, resnet_run, tmp_path):
    import shutil
    run = Path(shutil.copytree(tiny_run, tmp_path / "run"))
    r = subprocess.run([sys.executable, "-m", "workbench", "inspect", str(run), "--symbolic", "--top", "2", "--prune"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "Spearman rank correlation" in r.stdout and "### Symbolic fits" in r.stdout and "| 0% |" in r.stdout
    with h5py.File(run / "kan_edges.h5") as f:
        assert f["stem.0/importance"].shape == (8, 6) and f["channel_importance"].shape == (6,)
        assert "validation split" in f.attrs["source"]
    rows = (run / "pruning.csv").read_text().splitlines()
    assert len(rows) == 11 and rows[0].startswith("fraction_asked")
    bad = subprocess.run([sys.executable, "-m", "workbench", "inspect", str(resnet_run)], capture_output=True,
                         text=True, cwd=ROOT)
    assert bad.returncode == 2 and "no learnable activations" in bad.stderr
    assert not (resnet_run / "kan_edges.h5").exists()


def test_spearman_gives_ties_their_average_rank():
    from ckanio.explain.kan.inspection import spearman

    a, b = np.array([1.0, 1.0, 2.0, 5.0]), np.array([3.0, 1.0, 2.0, 9.0])
    ra, rb = np.array([1.5, 1.5, 3.0, 4.0]), np.array([3.0, 1.0, 2.0, 4.0])  # ranks by hand
    assert spearman(a, b) == pytest.approx(np.corrcoef(ra, rb)[0, 1], abs=1e-12)
    assert spearman(a, -a) == pytest.approx(-1.0) and np.isnan(spearman(np.ones(3), a[:3]))
