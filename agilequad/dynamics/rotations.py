"""Batched rotation helpers named as in the report (§4). Leading axes broadcast.

Quaternions are [w, x, y, z], Hamilton convention, rotating body vectors into the world frame.
Euler angles are [roll φ, pitch θ, yaw ψ] in radians, intrinsic Z-Y-X: R = Rz(ψ) Ry(θ) Rx(φ).
"""

from __future__ import annotations

import numpy as np


def quaternion_multiply(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Hamilton product q1 ⊗ q2; inputs (..., 4), output (..., 4)."""
    w1, x1, y1, z1 = np.moveaxis(np.asarray(q1, float), -1, 0)
    w2, x2, y2, z2 = np.moveaxis(np.asarray(q2, float), -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def quaternion_to_rotation_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) from unit quaternions (..., 4)."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def _get_rotation_matrix(euler: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) body -> world from Z-Y-X Euler angles (..., 3) rad."""
    phi, theta, psi = np.moveaxis(np.asarray(euler, float), -1, 0)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.stack(
        [
            np.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf], -1),
            np.stack([sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf], -1),
            np.stack([-st, ct * sf, ct * cf], -1),
        ],
        axis=-2,
    )


def _euler_rates_matrix(euler: np.ndarray) -> np.ndarray:
    """W (..., 3, 3) with body_rates = W @ [φ̇, θ̇, ψ̇] for Z-Y-X angles."""
    phi, theta, _ = np.moveaxis(np.asarray(euler, float), -1, 0)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    one, zero = np.ones_like(phi), np.zeros_like(phi)
    return np.stack(
        [
            np.stack([one, zero, -st], -1),
            np.stack([zero, cf, sf * ct], -1),
            np.stack([zero, -sf, cf * ct], -1),
        ],
        axis=-2,
    )


def _euler_rates_to_body_rates(euler: np.ndarray, euler_rates: np.ndarray) -> np.ndarray:
    """Body rates [p, q, r] (..., 3) from Z-Y-X angles and their time derivatives (..., 3)."""
    return np.einsum("...ij,...j->...i", _euler_rates_matrix(euler), euler_rates)


def _body_rates_to_euler_rates(euler: np.ndarray, body_rates: np.ndarray) -> np.ndarray:
    """[φ̇, θ̇, ψ̇] (..., 3) from body rates; singular at pitch ±90° (gimbal lock)."""
    phi, theta, _ = np.moveaxis(np.asarray(euler, float), -1, 0)
    p, q, r = np.moveaxis(np.asarray(body_rates, float), -1, 0)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, tt = np.cos(theta), np.tan(theta)
    return np.stack([p + (q * sf + r * cf) * tt, q * cf - r * sf, (q * sf + r * cf) / ct], -1)


def euler_to_quaternion(euler: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) from Z-Y-X Euler angles (..., 3) rad."""
    phi, theta, psi = np.moveaxis(np.asarray(euler, float) / 2.0, -1, 0)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    return np.stack(
        [
            cf * ct * cp + sf * st * sp,
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
        ],
        axis=-1,
    )


def quaternion_to_euler(q: np.ndarray) -> np.ndarray:
    """Z-Y-X Euler angles [roll, pitch, yaw] (..., 3) rad; roll in (-π, π]."""
    w, x, y, z = np.moveaxis(np.asarray(q, float), -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], -1)


# Public aliases without the report's leading underscore.
get_rotation_matrix = _get_rotation_matrix
euler_rates_to_body_rates = _euler_rates_to_body_rates
body_rates_to_euler_rates = _body_rates_to_euler_rates
