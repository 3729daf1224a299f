"""A synthetic walk's fingerprint for the "older versions write the same walks" tests: per logged array (gyro, acc,
orientation, ground-truth positions) its projection onto fixed pseudo-random weights, compared within a tolerance.

Not bytes: numpy's vectorised math (sin, exp, ...) rounds differently from one CPU to another, so a walk's bytes
are the same on one machine from commit to commit but not from machine to machine (found 2026-12-24: every stored
sha256 differed on an AVX512 machine while the generator was unchanged). A change of the generator moves
thousands of samples by far more than the last bit, and the fingerprint with them."""

import numpy as np

RTOL, ATOL = 1e-8, 1e-8


def fingerprint(rec) -> list[float]:
    """[gyro, acc, q, p]: each array's sum of w_i a_i / sqrt(size), w ~ N(0, 1) from a fixed seed."""
    out = []
    for a in (rec.gyro_meas, rec.acc_meas, rec.q_game, rec.body.p_world):
        x = np.ascontiguousarray(a, dtype=np.float64).ravel()
        w = np.random.default_rng(0).standard_normal(x.size)
        out.append(float(x @ w / np.sqrt(x.size)))
    return out


def assert_same_walk(rec, stored: list[float]) -> None:
    np.testing.assert_allclose(fingerprint(rec), stored, rtol=RTOL, atol=ATOL)
