"""Small per-drone numba helpers the task kernels share."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def zyx_angles(x):
    """Roll, pitch, yaw (rad, intrinsic Z-Y-X) of one state row (13,)."""
    w, qx, qy, qz = x[6], x[7], x[8], x[9]
    roll = math.atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (w * qy - qz * qx)
    s = min(1.0, max(-1.0, s))
    pitch = math.asin(s)
    yaw = math.atan2(2.0 * (w * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@nb.njit(cache=True, inline="always")
def cos_tilt(x):
    """cos of the angle between body z and world z."""
    return 1.0 - 2.0 * (x[7] * x[7] + x[8] * x[8])


@nb.njit(cache=True, inline="always")
def norm3(a, b, c):
    return math.sqrt(a * a + b * b + c * c)


@nb.njit(cache=True, inline="always")
def weighted_sum(terms_row, weights):
    total = 0.0
    for j in range(weights.shape[0]):
        terms_row[j] *= weights[j]
        total += terms_row[j]
    return total


@nb.njit(cache=True, inline="always")
def wrap_angle(a):
    """Wrap to (-π, π]."""
    while a > math.pi:
        a -= 2.0 * math.pi
    while a <= -math.pi:
        a += 2.0 * math.pi
    return a


def uniform_hover_start(rng: np.random.Generator, centre) -> np.ndarray:
    """Hover at ``centre`` with SPEC's small perturbations: ±0.1 m, ±0.1 m/s, ±3°, ±0.1 rad/s."""
    from agilequad.dynamics.rotations import euler_to_quaternion

    state = np.empty(13)
    state[0:3] = np.asarray(centre, float) + rng.uniform(-0.1, 0.1, 3)
    state[3:6] = rng.uniform(-0.1, 0.1, 3)
    state[6:10] = euler_to_quaternion(np.deg2rad(rng.uniform(-3.0, 3.0, 3)))
    state[10:13] = rng.uniform(-0.1, 0.1, 3)
    return state
