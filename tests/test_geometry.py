"""Quaternion helpers against independent constructions."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ckanio.utils.geometry import (
    matrix_to_quat,
    quat_conj,
    quat_from_rotvec,
    quat_from_yaw,
    quat_mul,
    quat_rotate,
    quat_slerp,
    quat_to_matrix,
    quat_to_rotvec,
)

finite = st.floats(-3.0, 3.0, allow_nan=False)


def rodrigues(rv):
    """Rotation matrix from a rotation vector, written independently (Rodrigues' formula)."""
    theta = np.linalg.norm(rv)
    if theta < 1e-12:
        return np.eye(3)
    k = rv / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, 3, elements=finite), arrays(np.float64, 3, elements=finite))
def test_rotation_matches_rodrigues(rv, v):
    q = quat_from_rotvec(rv)
    np.testing.assert_allclose(quat_to_matrix(q), rodrigues(rv), atol=1e-9)
    np.testing.assert_allclose(quat_rotate(q, v), rodrigues(rv) @ v, atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, 3, elements=finite), arrays(np.float64, 3, elements=finite))
def test_product_composes_rotations(a, b):
    qa, qb = quat_from_rotvec(a), quat_from_rotvec(b)
    np.testing.assert_allclose(quat_to_matrix(quat_mul(qa, qb)), rodrigues(a) @ rodrigues(b), atol=1e-9)
    np.testing.assert_allclose(quat_mul(qa, quat_conj(qa)), [1, 0, 0, 0], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, 3, elements=st.floats(-3.1, 3.1)))
def test_matrix_and_rotvec_round_trips(rv):
    q = quat_from_rotvec(rv)
    q2 = matrix_to_quat(quat_to_matrix(q))
    assert min(np.abs(q - q2).max(), np.abs(q + q2).max()) < 1e-9
    np.testing.assert_allclose(quat_to_matrix(quat_from_rotvec(quat_to_rotvec(q))), quat_to_matrix(q), atol=1e-9)


def test_yaw_and_slerp():
    q = quat_from_yaw(np.array([0.0, np.pi / 2]))
    np.testing.assert_allclose(quat_rotate(q[1], [1.0, 0, 0]), [0, 1.0, 0], atol=1e-12)
    mid = quat_slerp(np.array([0.5]), np.array([0.0, 1.0]), q)
    np.testing.assert_allclose(mid[0], quat_from_yaw(np.pi / 4), atol=1e-12)
