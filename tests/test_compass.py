"""The magnetometer's yaw drift rate (ckanio/data/compass.py) on planted walks: a phone that turns and tilts in a
uniform field, its attitude drifting at a known rate, the field disturbed in patches; the estimator against the
ridge regression written out, its causality, and the correction's yaw."""

from __future__ import annotations

import numpy as np
import pytest

from ckanio.data import compass
from ckanio.utils.geometry import rot_x, rot_z

RATE = 100.0
FIELD = np.array([15.0, 4.0, -37.0])  # uT, the drift-free world


def _walk(seconds=180.0, drift_deg_s=0.4, seed=0, patches=()):
    """(R drifting (N,3,3), magnetometer (N,3), the drift (N,) rad): a phone turning 0.3 rad/s, tilting, whose
    attitude has turned by drift_deg_s * t about z; ``patches``: (start s, end s) where the field is 60 % stronger
    and turned by 70 deg (a steel door)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * RATE)) / RATE
    R_true = rot_z(0.3 * t + 0.5 * np.sin(0.05 * t)) @ rot_x(0.4 + 0.2 * np.sin(2 * np.pi * 1.4 * t))
    field = np.broadcast_to(FIELD, (len(t), 3)).copy()
    for a, b in patches:
        k = (t >= a) & (t < b)
        field[k] = 1.6 * np.einsum("ij,nj->ni", rot_z(np.array([np.radians(70)]))[0], field[k])
    mag = np.einsum("nji,nj->ni", R_true, field) + rng.normal(0, 0.8, (len(t), 3))
    drift = np.radians(drift_deg_s) * t
    return rot_z(drift) @ R_true, mag, drift


def test_a_steady_drift_is_read_and_taken_out():
    R, mag, drift = _walk()
    d, b = compass.drift_rate(R, mag, RATE, ref_s=20.0)
    assert np.degrees(b[-1]) == pytest.approx(0.4, abs=0.01)
    # the drift is counted from the reference's middle (10 s), where an alignment on the first 20 s holds
    # and the prior (zero, worth PRIOR_S of field) shrinks it by lambda / (sum w tau^2 + lambda): 18 % at 60 s
    err = np.degrees(np.abs(d - (drift - drift[1000])))
    assert err[6000] < 4.5 and err[12000:].max() < 1.5
    # corrected: the yaw of R' against R is -d (an independent reading: the x axis's azimuth)
    Rc = compass.corrected(R, d)
    ax = lambda M: np.arctan2(M[:, 1, 0], M[:, 0, 0])  # noqa: E731
    np.testing.assert_allclose(np.angle(np.exp(1j * (ax(Rc) - ax(R) + d))), 0, atol=1e-9)


def test_no_drift_reads_none():
    R, mag, _ = _walk(drift_deg_s=0.0)
    d, b = compass.drift_rate(R, mag, RATE, ref_s=20.0)
    assert abs(np.degrees(b[-1])) < 0.01 and np.degrees(np.abs(d)).max() < 1.0


def test_disturbed_field_is_not_read():
    R, mag, _ = _walk(patches=((60, 75), (120, 130)))
    e, w = compass.field_drift(R, mag, 2000)
    t = np.arange(len(w)) / RATE
    assert (w[(t >= 61) & (t < 74)] == 0).all() and (w[(t > 20) & (t < 59)] > 0).all()
    d, b = compass.drift_rate(R, mag, RATE, ref_s=20.0)
    assert np.degrees(b[-1]) == pytest.approx(0.4, abs=0.02)  # a 70-deg door would have moved it


def test_the_rate_is_the_ridge_regression_written_out():
    R, mag, _ = _walk(seconds=60.0, seed=3)
    e, w = compass.field_drift(R, mag, 2000)
    d, b = compass.drift_rate(R, mag, RATE, ref_s=20.0)
    tau = np.arange(len(w)) / RATE - 10.0
    lam = np.median(w[:2000][w[:2000] > 0]) * RATE * compass.PRIOR_S ** 3 / 3
    for k in (500, 3000, len(w) - 1):
        X, y, sw = tau[:k + 1, None], e[:k + 1], np.sqrt(w[:k + 1])
        A = np.vstack([X * sw[:, None], [[np.sqrt(lam)]]])
        rhs = np.concatenate([y * sw, [0.0]])
        assert b[k] == pytest.approx(np.linalg.lstsq(A, rhs, rcond=None)[0][0], rel=1e-6, abs=1e-12)
        assert d[k] == pytest.approx(b[k] * tau[k])


def test_causal_the_past_does_not_read_the_future():
    R, mag, _ = _walk(seconds=90.0)
    d, _ = compass.drift_rate(R, mag, RATE, ref_s=20.0)
    mag2 = mag.copy()
    mag2[6000:] = mag2[6000:, [1, 0, 2]] * 1.1  # another field from 60 s on
    d2, _ = compass.drift_rate(R, mag2, RATE, ref_s=20.0)
    np.testing.assert_array_equal(d[:6000], d2[:6000])
    assert not np.allclose(d[6000:], d2[6000:])


def test_shapes_are_checked():
    with pytest.raises(ValueError, match="need R"):
        compass.field_drift(np.zeros((5, 3, 3)), np.zeros((4, 3)), 2)
