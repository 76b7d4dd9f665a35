"""Small per-drone numba helpers the task kernels share."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from agilequad.dynamics.rotations import euler_to_quaternion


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


@nb.njit(cache=True)
def zxy_angles(x):
    """Roll, pitch, yaw (rad) of one state row (13,) in intrinsic Z-X-Y order: R = Rz(yaw) Rx(roll) Ry(pitch).

    Here the pitch spans (-180°, 180°] and the roll ±90°: the order for flips about body y, as
    Z-Y-X is for flips about body x.
    """
    w, qx, qy, qz = x[6], x[7], x[8], x[9]
    s = 2.0 * (w * qx + qy * qz)
    s = min(1.0, max(-1.0, s))
    roll = math.asin(s)
    pitch = math.atan2(2.0 * (w * qy - qx * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    yaw = math.atan2(2.0 * (w * qz - qx * qy), 1.0 - 2.0 * (qx * qx + qz * qz))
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


def uniform_hover_start(rngs, centre) -> np.ndarray:
    """Hover at ``centre`` with the conventions' small start perturbations: ±0.1 m, ±0.1 m/s, ±3°, ±0.1 rad/s.

    One state row (M, 13) per generator in ``rngs``; each drone draws only from its own.
    """
    u = np.array([rng.uniform(-1.0, 1.0, 12) for rng in rngs]).reshape(len(rngs), 12)
    states = np.empty((len(rngs), 13))
    states[:, 0:3] = np.asarray(centre, float) + 0.1 * u[:, 0:3]
    states[:, 3:6] = 0.1 * u[:, 3:6]
    states[:, 6:10] = euler_to_quaternion(np.deg2rad(3.0) * u[:, 6:9])
    states[:, 10:13] = 0.1 * u[:, 9:12]
    return states


@nb.njit(cache=True, inline="always")
def thrust_change(s, first, thrusts):
    """‖F − F_prev‖ over the four thrusts (N): the previous ones are ``s[first:first + 4]`` (NaN
    before an episode's first step, which then counts 0), and these become them."""
    change = 0.0
    for j in range(4):
        if s[first + j] == s[first + j]:  # not NaN: a step before this one
            change += (thrusts[j] - s[first + j]) ** 2
        s[first + j] = thrusts[j]
    return math.sqrt(change)
