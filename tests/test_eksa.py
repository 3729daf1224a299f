"""EKSA against independent formulas: eq. (5)-(8), and how far the paper's map is from exp(rho^2).

Measured here (C = 64, random Gaussian q, k; relative RMS error of the unnormalised kernel):
the paper's element-wise map is far from exp(rho^2) at every order (its entries are about C + 2
where exp(rho^2) is about 1), while a true Taylor truncation of order 2 is within 1e-4. After
row normalisation, the paper's map gives nearly uniform attention; see the README.
"""

import math

import numpy as np
import pytest
import torch

from ckanio.models.layers.eksa import (
    EKSA,
    eksa_linear,
    eksa_map,
    eksa_quadratic,
    exact_map,
    feature_map,
    kernel_gap,
    pearson_normalize,
)


def rand(*shape, seed=0):
    return torch.randn(*shape, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


@pytest.mark.parametrize("normalize", ["row", "none"])
@pytest.mark.parametrize("length,dim", [(40, 16), (10, 32)])  # eksa_linear's two associations: L >= C and L < C
def test_associativity_linear_equals_quadratic(normalize, length, dim):
    q, k, v = rand(2, length, dim, seed=1), rand(2, length, dim, seed=2), rand(2, length, dim, seed=3)
    got = eksa_linear(q, k, v, 3, normalize)
    torch.testing.assert_close(got, eksa_quadratic(q, k, v, 3, normalize))
    fq, fk = feature_map(q, 3), feature_map(k, 3)  # the linear form, written out
    linear = fq @ (fk.transpose(-2, -1) @ v)
    if normalize == "row":
        linear = linear / (fq @ fk.sum(dim=-2).unsqueeze(-1))
    torch.testing.assert_close(got, linear)


def test_pearson_kernel_is_exp_of_squared_correlation_and_invariant():
    q, k = rand(1, 5, 12, seed=4), rand(1, 6, 12, seed=5)
    kernel = exact_map(q, k, normalize="none")[0].numpy()
    for i in range(5):
        for j in range(6):
            rho = np.corrcoef(q[0, i].numpy(), k[0, j].numpy())[0, 1]  # numpy's Pearson coefficient
            assert kernel[i, j] == pytest.approx(np.exp(rho**2), rel=1e-6)
    # offset and gain on any row leave rho^2 (and so the kernel) unchanged; a negative gain too
    q2 = q * torch.tensor([3.0, -0.5, 2.0, 7.0, 0.1]).view(1, 5, 1) + 4.2
    torch.testing.assert_close(exact_map(q2, k, "none"), exact_map(q, k, "none"))
    torch.testing.assert_close(feature_map(q2, 2), feature_map(q, 2), atol=1e-5, rtol=1e-5)  # EPS in the norm


def test_feature_map_is_the_papers_series():
    q = rand(3, 8, seed=6)
    qt = pearson_normalize(q).numpy()
    expect = sum(qt ** (2 * n) / np.sqrt(math.factorial(n)) for n in range(4))
    np.testing.assert_allclose(feature_map(q, 3).numpy(), expect)


def test_kernel_gap_is_measured_honestly():
    q, k = rand(1, 64, 64, seed=7), rand(1, 64, 64, seed=8)
    gaps = {n: kernel_gap(q, k, n) for n in (1, 2, 3)}
    assert gaps[1]["taylor"] > gaps[2]["taylor"] > gaps[3]["taylor"]
    assert gaps[2]["taylor"] < 1e-3
    assert all(g["paper_map"] > 10 for g in gaps.values())  # the literal map is not exp(rho^2)


def test_module_never_forms_l_by_l_and_maps_match():
    torch.manual_seed(0)
    m = EKSA(16, order=2).double()
    x = rand(2, 30, 16, seed=9)
    y = m(x)
    assert y.shape == x.shape
    a, exact = m.maps(x)
    assert a.shape == exact.shape == (2, 30, 30)
    torch.testing.assert_close(a.sum(-1), torch.ones(2, 30, dtype=torch.float64))
    q, k, v = m.q(x), m.k(x), m.v(x)
    torch.testing.assert_close(y, x + m.out(a @ v))
    torch.testing.assert_close(eksa_map(q, k, 2), a)
