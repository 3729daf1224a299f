"""The Chebyshev basis written into the convolution's layout (ckanio/models/layers/chebykan_layout.py) against the
paper's trig form: the same layer output and the same gradients, in every path (eager writer, autograd, functional
under tracing/compile)."""

import pytest
import torch

from ckanio.models.layers.chebykan import ChebyKANConv1d
from ckanio.models.layers.chebykan_layout import _LayoutBasis, _functional, _write, layout_basis, signs


def test_signs_make_the_recurrence_one_multiply_add():
    assert signs(6) == [1, 1, -1, -1, 1, 1, -1]
    from ckanio.models.layers.chebykan_layout import layout_kernel
    w = torch.ones(1, 7, 1)  # one input channel, degree 6: the kernel's T_1..T_6 carry s_1..s_6
    assert layout_kernel(w, 1, 6).flatten().tolist() == signs(6)[1:]
    u = torch.linspace(-1, 1, 41, dtype=torch.float64)
    t = [torch.ones_like(u), u]
    for _ in range(5):
        t.append(2 * u * t[-1] - t[-2])  # T_i, independently
    p = _functional(u.view(1, 1, -1), 6)[0, :, 0]  # P_1..P_6
    for i in range(1, 7):
        torch.testing.assert_close(p[i - 1], signs(6)[i] * t[i])


@pytest.mark.parametrize("degree", [1, 2, 4, 5])
def test_writer_autograd_and_functional_forms_agree(degree):
    x = torch.randn(3, 4, 11, dtype=torch.float64) * 2
    want = _functional(torch.tanh(x), degree)
    torch.testing.assert_close(_write(x, degree), want)
    xd = x.clone().requires_grad_()
    assert torch.autograd.gradcheck(lambda z: _LayoutBasis.apply(z, degree), (xd,))
    g = torch.randn_like(want)
    ga, = torch.autograd.grad((_LayoutBasis.apply(xd, degree) * g).sum(), xd)
    gb, = torch.autograd.grad((_functional(torch.tanh(xd), degree) * g).sum(), xd)
    torch.testing.assert_close(ga, gb)
    assert layout_basis(x, degree).shape == (3, degree * 4, 11)


@pytest.mark.parametrize("stride,kernel,length", [(1, 3, 13), (2, 3, 13), (2, 7, 20), (2, 7, 9)])
def test_layout_layer_is_the_trig_layer_in_value_and_gradient(stride, kernel, length):
    """Output, input gradient and weight gradient of a 'layout' layer equal the paper's trig layer with the same
    weights, the zero-padded borders (where T_0's share is not a constant) included."""
    torch.manual_seed(0)
    trig = ChebyKANConv1d(5, 6, kernel, stride, degree=4, method="trig").double()
    lay = ChebyKANConv1d(5, 6, kernel, stride, degree=4, method="layout").double()
    lay.load_state_dict(trig.state_dict())
    x = (torch.randn(2, 5, length, dtype=torch.float64) * 1.5).requires_grad_()
    ya, yb = trig(x), lay(x)
    torch.testing.assert_close(yb, ya, atol=1e-9, rtol=1e-9)
    g = torch.randn_like(ya)
    gxa, gwa = torch.autograd.grad((ya * g).sum(), (x, trig.weight))
    gxb, gwb = torch.autograd.grad((yb * g).sum(), (x, lay.weight))
    torch.testing.assert_close(gxb, gxa, atol=1e-7, rtol=1e-7)  # trig's arccos clip differs only at |tanh x| ~ 1
    torch.testing.assert_close(gwb, gwa, atol=1e-9, rtol=1e-9)


def test_traced_layout_layer_takes_the_functional_path_and_agrees():
    torch.manual_seed(1)
    lay = ChebyKANConv1d(3, 4, 3, 2, degree=4, method="layout").eval()
    x = torch.randn(2, 3, 16)
    traced = torch.jit.trace(lay, x)
    assert "aten::stack" in str(traced.graph)  # the functional recurrence (the eager writer has no stack)
    torch.testing.assert_close(traced(x), lay(x), atol=1e-6, rtol=1e-6)


def test_unknown_method_is_refused_naming_the_choices():
    with pytest.raises(ValueError, match="trig, recurrence, fused, layout"):
        ChebyKANConv1d(2, 2, method="cosine")


def test_the_writer_s_tanh_is_torch_tanh_to_float32_rounding():
    """u = 2 sigmoid(2x) - 1 in the writer (cheaper than tanh): within 2.5e-7 of torch.tanh on |x| <= 20."""
    x = torch.linspace(-20, 20, 100_001).view(1, 1, -1)
    assert (_write(x, 1)[0, 0] - torch.tanh(x)).abs().max() <= 2.5e-7
