"""Rotation helpers against each other and against scipy's Rotation."""

import numpy as np
from scipy.spatial.transform import Rotation

from agilequad.dynamics import (
    _body_rates_to_euler_rates,
    _euler_rates_to_body_rates,
    _get_rotation_matrix,
    euler_to_quaternion,
    quaternion_multiply,
    quaternion_to_euler,
    quaternion_to_rotation_matrix,
)

RNG = np.random.default_rng(0)


def random_quats(n):
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def random_euler(n):
    return np.column_stack([RNG.uniform(-np.pi, np.pi, n), RNG.uniform(-1.4, 1.4, n), RNG.uniform(-np.pi, np.pi, n)])


def to_scipy(q):  # scipy orders quaternions [x, y, z, w]
    return Rotation.from_quat(np.roll(q, -1, axis=-1))


def test_quaternion_to_rotation_matrix_matches_scipy():
    q = random_quats(200)
    assert np.allclose(quaternion_to_rotation_matrix(q), to_scipy(q).as_matrix(), atol=1e-12)


def test_quaternion_multiply_matches_scipy_composition():
    a, b = random_quats(200), random_quats(200)
    expected = (to_scipy(a) * to_scipy(b)).as_matrix()
    assert np.allclose(quaternion_to_rotation_matrix(quaternion_multiply(a, b)), expected, atol=1e-12)


def test_euler_rotation_matrix_is_intrinsic_zyx_and_matches_quaternion():
    e = random_euler(200)
    expected = Rotation.from_euler("ZYX", e[:, ::-1]).as_matrix()
    assert np.allclose(_get_rotation_matrix(e), expected, atol=1e-12)
    assert np.allclose(quaternion_to_rotation_matrix(euler_to_quaternion(e)), expected, atol=1e-12)


def test_euler_quaternion_round_trip():
    e = random_euler(200)
    assert np.allclose(quaternion_to_euler(euler_to_quaternion(e)), e, atol=1e-10)


def test_roll_passes_through_180_degrees_without_singularity():
    roll = np.linspace(-np.pi + 1e-6, np.pi, 361)
    q = np.column_stack([np.cos(roll / 2), np.sin(roll / 2), np.zeros_like(roll), np.zeros_like(roll)])
    e = quaternion_to_euler(q)
    assert np.allclose(e[:, 0], roll, atol=1e-9)
    assert np.allclose(e[:, 1:], 0.0, atol=1e-9)


def test_euler_rate_conversions_round_trip_and_match_finite_differences():
    e = random_euler(100)
    rates = RNG.normal(size=(100, 3))
    body = _euler_rates_to_body_rates(e, rates)
    assert np.allclose(_body_rates_to_euler_rates(e, body), rates, atol=1e-10)
    # Body rates from the derivative of R: skew(omega) = R^T dR/dt.
    h = 1e-6
    r0, r1 = _get_rotation_matrix(e - h * rates), _get_rotation_matrix(e + h * rates)
    skew = np.einsum("nji,njk->nik", _get_rotation_matrix(e), (r1 - r0) / (2 * h))
    omega = np.column_stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]])
    assert np.allclose(omega, body, atol=1e-6)


def test_helpers_broadcast_over_leading_axes():
    q = random_quats(24).reshape(2, 3, 4, 4)
    assert quaternion_to_rotation_matrix(q).shape == (2, 3, 4, 3, 3)
    assert quaternion_multiply(q, q).shape == q.shape
