"""The shared array helpers against independent formulas: numpy's trapezoid on every prefix,
and evenly spaced indices' defining properties."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ckanio.utils.arrays import cumulative_trapezoid, evenly_spaced


def test_cumulative_trapezoid_is_numpys_trapezoid_of_every_prefix():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.01, 0.2, 50))
    y = rng.normal(size=(50, 3))
    out = cumulative_trapezoid(y, t)
    expect = np.stack([np.trapezoid(y[:k + 1], t[:k + 1], axis=0) for k in range(50)])
    np.testing.assert_allclose(out, expect, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cumulative_trapezoid(y[:, 0], dt=0.5),
                               [np.trapezoid(y[:k + 1, 0], dx=0.5) for k in range(50)], atol=1e-12)
    assert cumulative_trapezoid(np.ones((1, 2)), dt=1.0).tolist() == [[0.0, 0.0]]
    with pytest.raises(ValueError):
        cumulative_trapezoid(y, t, dt=1.0)


@given(st.integers(0, 500), st.integers(0, 600))
def test_evenly_spaced(n, k):
    idx = evenly_spaced(n, k)
    assert len(idx) == min(n, k) and len(np.unique(idx)) == len(idx)
    if len(idx):
        assert idx[0] == 0 and (k == 1 or idx[-1] == n - 1)
        assert idx.min() >= 0 and idx.max() < n
        gaps = np.diff(idx)
        assert len(gaps) == 0 or gaps.max() - gaps.min() <= 1  # as even as integers allow
    inner = evenly_spaced(n, k, interior=True)
    assert len(inner) <= min(k, n) and all(0 <= i < n for i in inner)
    if k <= n - 2:  # room for k points strictly between the ends
        assert len(inner) == k and all(0 < i < n - 1 for i in inner)
