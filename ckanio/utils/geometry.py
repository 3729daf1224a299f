"""Rotations as unit quaternions in scalar-first order (w, x, y, z).

Convention everywhere in ckanio: ``q_world_device`` rotates a vector from the device frame
into the world frame, ``v_world = q * [0, v_device] * q^-1`` (Hamilton product). Arrays are
shaped ``(..., 4)`` for quaternions and ``(..., 3)`` for vectors; all functions broadcast.
"""

from __future__ import annotations

import numpy as np

GRAVITY_M_S2 = 9.80665
"""Standard gravity. World frame is z up, so gravity is ``(0, 0, -GRAVITY_M_S2)``."""


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s); raises nothing, zero norms give NaN (callers validate first)."""
    q = np.asarray(q, dtype=np.float64)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def first_unusable_quaternion(q: np.ndarray) -> tuple[int, float] | None:
    """(row, norm) of the first quaternion a reader must refuse (non-finite or norm < 0.5, i.e.
    not a rotation even after normalising), or None. Small norm errors are normalised away."""
    norms = np.linalg.norm(np.asarray(q, dtype=np.float64), axis=-1)
    bad = ~np.isfinite(norms) | (norms < 0.5)
    if not bad.any():
        return None
    i = int(np.argmax(bad))
    return i, float(norms[i])


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate = inverse for unit quaternions."""
    q = np.asarray(q, dtype=np.float64)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply b first, then a)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) wxyz -> (..., 3, 3) rotation matrix R with ``v_world = R @ v_device``."""
    w, x, y, z = np.moveaxis(quat_normalize(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) wxyz with w >= 0 (Shepperd's method)."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cand = np.stack(
        [
            np.stack([1 + tr, R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1),
            np.stack([R[..., 2, 1] - R[..., 1, 2], 1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0]], -1),
            np.stack([R[..., 0, 2] - R[..., 2, 0], R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1]], -1),
            np.stack([R[..., 1, 0] - R[..., 0, 1], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22], -1),
        ],
        axis=-2,
    )  # (..., 4 candidates, 4); candidate i is 4*q*q_i, best conditioned where q_i is largest
    diag = np.stack([tr, m00, m11, m22], -1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = quat_normalize(q)
    return np.where(q[..., :1] < 0, -q, q)


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by quaternions (..., 4): ``q * [0, v] * q^-1``."""
    return np.einsum("...ij,...j->...i", quat_to_matrix(q), np.asarray(v, dtype=np.float64))


def quat_from_rotvec(rv: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle, rad) (..., 3) -> quaternion (..., 4)."""
    rv = np.asarray(rv, dtype=np.float64)
    angle = np.linalg.norm(rv, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle with its Taylor series near zero
    k = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0), 0.5 - angle**2 / 48.0)
    return np.concatenate([np.cos(half), rv * k], axis=-1)


def quat_to_rotvec(q: np.ndarray) -> np.ndarray:
    """Quaternion (..., 4) -> rotation vector (..., 3), angle in [0, pi]."""
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    k = np.where(s > 1e-8, angle / np.where(s > 1e-8, s, 1.0), 2.0)
    return q[..., 1:] * k


def quat_from_yaw(yaw: np.ndarray) -> np.ndarray:
    """Rotation about world z by ``yaw`` rad, (...,) -> (..., 4)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    z = np.zeros_like(yaw)
    return np.stack([np.cos(yaw / 2), z, z, np.sin(yaw / 2)], axis=-1)


def quat_twist_yaw(q: np.ndarray) -> np.ndarray:
    """(..., 4) -> (...,) rad: the angle of q's twist about world z (the swing-twist decomposition q = swing * twist,
    twist a rotation about z): 2 atan2(q_z, q_w). For q = yaw(psi) * R, R any rotation about a horizontal axis by
    less than 180 deg (a phone tilted towards the face, however far), it is psi: unlike the yaw of one device axis
    projected on the horizontal, it stays defined for an upright phone, whose long axis points up."""
    q = np.asarray(q, dtype=np.float64)
    return 2.0 * np.arctan2(q[..., 3], q[..., 0])


def device_heading(q: np.ndarray) -> np.ndarray:
    """(N, 4) q_world_device -> (N, 3) world-frame unit vectors (h_x, h_y, 0): where the top of the phone (device y)
    points by q's twist about z, yaw(psi) applied to y: (-sin psi, cos psi, 0). For a phone held flat it is the
    horizontal direction of its y axis; held upright (y nearly vertical) it is still the way the phone faces."""
    psi = quat_twist_yaw(q)
    return np.stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)], axis=-1)


def quat_slerp(t_query: np.ndarray, t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of a quaternion series ``q`` (N, 4) at times ``t`` (N,)
    onto ``t_query`` (M,). Queries outside [t0, tN] are clamped to the ends."""
    t = np.asarray(t, dtype=np.float64)
    q = quat_normalize(q)
    tq = np.clip(np.asarray(t_query, dtype=np.float64), t[0], t[-1])
    i = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    u = ((tq - t[i]) / (t[i + 1] - t[i]))[:, None]
    q0, q1 = q[i], q[i + 1]
    q1 = np.where(np.sum(q0 * q1, -1, keepdims=True) < 0, -q1, q1)  # shortest arc
    delta = quat_to_rotvec(quat_mul(quat_conj(q0), q1))
    return quat_mul(q0, quat_from_rotvec(delta * u))


def rot_x(a: np.ndarray) -> np.ndarray:
    """(N,) rad -> (N, 3, 3) rotation matrices about x."""
    c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def rot_y(a: np.ndarray) -> np.ndarray:
    """(N,) rad -> (N, 3, 3) rotation matrices about y."""
    c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def turn_xy(x: np.ndarray, angle) -> np.ndarray:
    """Vectors ``x`` (..., D >= 2) turned about z by ``angle`` rad (a scalar or (...,)): x and y rotated, the rest
    kept."""
    x = np.asarray(x, dtype=np.float64)
    out, c, s = x.copy(), np.cos(angle), np.sin(angle)
    out[..., 0], out[..., 1] = c * x[..., 0] - s * x[..., 1], s * x[..., 0] + c * x[..., 1]
    return out


def rot_z(a: np.ndarray) -> np.ndarray:
    """(N,) rad -> (N, 3, 3) rotation matrices about z."""
    c, s, z, o = np.cos(a), np.sin(a), np.zeros_like(a), np.ones_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)
