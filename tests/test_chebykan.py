"""ChebyKAN layer against independent formulas: eq. (1)-(4)."""

import numpy as np
import torch

from ckanio.models.layers.chebykan import ChebyKANConv1d, chebyshev_basis


def test_basis_is_chebyshev_of_tanh():
    theta = torch.linspace(0.01, 3.13, 200, dtype=torch.float64)
    x = torch.atanh(torch.cos(theta))  # tanh(x) = cos(theta)
    b = chebyshev_basis(x, 6)
    for n in range(7):  # T_n(cos theta) = cos(n theta)
        torch.testing.assert_close(b[n], torch.cos(n * theta), atol=1e-5, rtol=0)
    u = np.tanh(np.linspace(-3, 3, 101))
    got = chebyshev_basis(torch.from_numpy(np.arctanh(u)), 4).numpy()
    for n in range(5):  # numpy's own Chebyshev series
        np.testing.assert_allclose(got[n], np.polynomial.chebyshev.chebval(u, np.eye(5)[n]), atol=1e-5)


def test_trig_recurrence_and_fused_agree_in_value_and_gradient():
    x = torch.randn(4, 3, 50) * 2
    torch.testing.assert_close(chebyshev_basis(x, 4, "trig"), chebyshev_basis(x, 4, "recurrence"), atol=2e-5, rtol=0)
    torch.testing.assert_close(chebyshev_basis(x, 4, "fused"), chebyshev_basis(x, 4, "recurrence"))
    xd = (torch.randn(2, 3, 7, dtype=torch.float64) * 2).requires_grad_()
    assert torch.autograd.gradcheck(lambda z: chebyshev_basis(z, 4, "fused"), (xd,))
    g = torch.randn(2, 3, 5, 7, dtype=torch.float64)
    ga, = torch.autograd.grad((chebyshev_basis(xd, 4, "trig") * g).sum(), xd)
    gb, = torch.autograd.grad((chebyshev_basis(xd, 4, "fused") * g).sum(), xd)
    torch.testing.assert_close(ga, gb, atol=1e-4, rtol=1e-6)  # same derivative inside the arccos clip


def test_gradients_finite_near_saturation():
    layer = ChebyKANConv1d(2, 3, 3, degree=4)
    x = torch.tensor([[[-1e4, -40.0, -8.0, -7.0, -3.0, 0.0, 3.0, 7.0, 8.0, 40.0, 1e4]] * 2], requires_grad=True)
    layer(x).sum().backward()
    assert torch.isfinite(x.grad).all() and torch.isfinite(layer.weight.grad).all()


def test_layer_is_a_sum_of_weighted_basis_terms():
    """Y = sum_i W_i * T_i(tanh X), computed here with an explicit loop over degrees and taps."""
    torch.manual_seed(0)
    layer = ChebyKANConv1d(2, 3, kernel_size=3, stride=1, degree=4).double()
    x = torch.randn(1, 2, 9, dtype=torch.float64)
    y = layer(x)
    coef = layer.coefficients()                      # (out, in, n+1, k)
    T = chebyshev_basis(x, 4)[0]                     # (in, n+1, L)
    Tp = torch.nn.functional.pad(T, (1, 1))          # zero padding as in the conv
    expect = torch.zeros(3, 9, dtype=torch.float64)
    for o in range(3):
        for c in range(2):
            for i in range(5):
                for k in range(3):
                    expect[o] += coef[o, c, i, k] * Tp[c, i, k:k + 9]
    torch.testing.assert_close(y[0], expect)


def test_activation_curves_match_constant_input_response():
    torch.manual_seed(1)
    layer = ChebyKANConv1d(3, 2, kernel_size=3, degree=4).double()
    grid = torch.linspace(-2, 2, 7, dtype=torch.float64)
    curves = layer.activation_curves(grid)           # (out, in, G)
    for g, value in enumerate(grid):
        x = torch.zeros(1, 3, 11, dtype=torch.float64)
        base = layer(x)[0, :, 5]
        x[0, 1] = value
        # channel 1 alone at `value`, the others at 0: the interior response differs by phi_1(v) - phi_1(0)
        torch.testing.assert_close(layer(x)[0, :, 5] - base, curves[:, 1, g] - layer.activation_curves(torch.zeros(1, dtype=torch.float64))[:, 1, 0])
