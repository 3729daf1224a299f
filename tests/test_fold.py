"""The inference copy (ckanio/deploy/fold.py) computes what the model computes: BatchNorm folded into the layer
before it and the Chebyshev-KAN T_0 channel turned into a per-position bias, checked on every registered network
with non-trivial BatchNorm statistics against its eval-mode original."""

from __future__ import annotations

import pytest
import torch
import torch.nn as nn

from ckanio.deploy.channels_last import ncw
from ckanio.deploy.fold import FoldedChebyKANConv1d, inference_copy
from ckanio.models import create_model, list_models
from ckanio.models.layers.chebykan import ChebyKANConv1d

NETWORKS = [m for m in list_models() if m != "pdr"]


def _model(name: str):
    window = 100 if name == "rnin" else 200
    kw = {"in_channels": 6, "out_dim": 2, "window": window}
    if name == "rnin":
        kw["context_windows"] = 2
    torch.manual_seed(1)
    model = create_model(name, **kw)
    for m in model.modules():  # trained-looking BN statistics and affine parameters
        if isinstance(m, nn.BatchNorm1d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            m.weight.data.uniform_(0.5, 1.5)
            m.bias.data.uniform_(-0.2, 0.2)
    return model.eval(), (2 * window if name == "rnin" else window)


@pytest.mark.parametrize("name", NETWORKS)
def test_the_inference_copy_is_the_same_function(name):
    model, n = _model(name)
    x = torch.randn(5, 6, n)
    with torch.no_grad():
        ref = model(x)
        folded = inference_copy(model)
        out = folded(x)
    torch.testing.assert_close(out, ref, rtol=1e-5, atol=1e-5)
    with torch.no_grad(), ncw():  # the plain NCW forms (what tracing, ONNX export and compile run) agree too
        torch.testing.assert_close(folded(x), ref, rtol=1e-5, atol=1e-5)
    assert not any(isinstance(m, nn.Conv1d) for m in folded.modules()), "a convolution was left NCW"
    assert not any(isinstance(m, nn.BatchNorm1d) for m in folded.modules()), "a BatchNorm was left unfolded"
    assert not any(isinstance(m, ChebyKANConv1d) for m in folded.modules())
    assert any(isinstance(m, nn.BatchNorm1d) for m in model.modules()) == (folded.folded_batchnorms > 0)
    assert model.training is False and all(p.requires_grad for p in model.parameters())  # the original untouched


@pytest.mark.parametrize("stride,length", [(1, 9), (2, 10), (2, 11)])
def test_the_t0_share_is_exact_at_the_padded_borders(stride, length):
    """Independent check of rewrite 2 alone: a KAN layer against its folded form, odd and even lengths, strides."""
    torch.manual_seed(2)
    layer = ChebyKANConv1d(3, 4, kernel_size=3, stride=stride, degree=4, method="trig")
    x = torch.randn(2, 3, length) * 2
    with torch.no_grad():
        torch.testing.assert_close(FoldedChebyKANConv1d(layer)(x), layer(x), rtol=1e-5, atol=1e-5)


def test_the_folded_copy_exports_to_onnx():
    pytest.importorskip("onnxruntime")
    from ckanio.deploy.onnx_export import max_difference, onnx_bytes
    model, n = _model("ckanio")
    folded = inference_copy(model)
    assert max_difference(onnx_bytes(folded, n), model, n) < 1e-4


def test_the_kan_layers_of_the_copy_hand_on_channels_last_memory():
    """Each folded KAN layer's output lies in memory as (B, L, C), which the next layer reads without a copy; EKSA's
    (B, L, C) input is then a view."""
    model, n = _model("ckanio")
    folded = inference_copy(model)
    seen = []
    for m in folded.modules():
        if isinstance(m, FoldedChebyKANConv1d):
            m.register_forward_hook(lambda mod, a, y: seen.append(y.transpose(1, 2).is_contiguous()))
    with torch.no_grad():
        folded(torch.randn(3, 6, n))
        assert seen and all(seen)
        seen.clear()
        with ncw():
            folded(torch.randn(3, 6, n))
        assert seen and not any(seen)



def test_the_reused_basis_buffer_is_per_call_and_per_thread():
    """The copy keeps each KAN layer's basis buffer for the next call (ckanio/deploy/fold.py): calls one after the
    other, and calls from several threads at once, give what each input gives alone."""
    import copy
    import threading
    torch.manual_seed(0)
    model = inference_copy(create_model("ckanio", in_channels=6, out_dim=2, window=200).eval())
    xs = [torch.randn(16, 6, 200) for _ in range(4)]
    with torch.no_grad():
        want = [copy.deepcopy(model)(x) for x in xs]    # each on a copy of its own, no buffer shared
        for x, w in zip(xs, want):                      # one after the other, one buffer per layer
            torch.testing.assert_close(model(x), w)
        got = [None] * len(xs)

        def run(i):
            with torch.no_grad():
                for _ in range(5):
                    got[i] = model(xs[i])
        threads = [threading.Thread(target=run, args=(i,)) for i in range(len(xs))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    for g, w in zip(got, want):
        torch.testing.assert_close(g, w)
    assert any(len(m._basis) > 1 for m in model.modules() if isinstance(m, FoldedChebyKANConv1d))
    from ckanio.deploy.fold import release_buffers
    release_buffers(model)                              # this thread's buffers go; the others' stay theirs
    assert all(threading.get_ident() not in m._basis for m in model.modules() if isinstance(m, FoldedChebyKANConv1d))
