"""Batched rigid-body quadrotor dynamics (report §2, with the sign fixes in docs/conventions.md).

State layout, one row per drone, shape (N, 13):
    [0:3]   position in world frame, m
    [3:6]   velocity in world frame, m/s
    [6:10]  attitude quaternion [w, x, y, z] (Hamilton, body -> world)
    [10:13] body angular velocity [p, q, r], rad/s

Every kernel is written once, for one drone, and looped over the batch axis; the same code
serves a single env (N = 1) and a batch of thousands.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from agilequad.dynamics.params import (
    FL,
    FR,
    P_ARM,
    P_GRAVITY,
    P_IXX,
    P_IYY,
    P_IZZ,
    P_MASS,
    P_TORQUE_RATIO,
    RL,
    RR,
    VehicleParams,
)
from agilequad.kernels import BatchedKernel

STATE_DIM = 13
POS, VEL, QUAT, RATES = slice(0, 3), slice(3, 6), slice(6, 10), slice(10, 13)

INTEGRATORS = {"euler": 0, "rk4": 1}
"""Integrator names and the ids the kernels dispatch on."""

# Per-drone outcome of an integration step (the ``status`` array).
FLYING, OVER_RATE, NON_FINITE = 0, 1, 2
"""``OVER_RATE``: the body-rate norm passed the gyro limit; ``NON_FINITE``: the state blew up
(integration of that drone stops; the rest of the batch carries on)."""
DIVERGENCE_REASONS = {OVER_RATE: "body rate above the gyro limit", NON_FINITE: "non-finite state"}


def hover_state(num_drones: int = 1, position=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(N, 13) states at rest, level, at ``position``."""
    state = np.zeros((num_drones, STATE_DIM))
    state[:, POS] = position
    state[:, 6] = 1.0
    return state


@nb.njit(cache=True, fastmath=False, inline="always")
def body_torques(f, p):
    """Body torques (tau_x, tau_y, tau_z) in N m from thrusts ``f`` (4,) in action order."""
    half_l = 0.5 * p[P_ARM]
    tx = half_l * (f[RL] + f[FL] - f[FR] - f[RR])
    ty = half_l * (f[RL] + f[RR] - f[FR] - f[FL])
    tz = p[P_TORQUE_RATIO] * (f[FL] + f[RR] - f[FR] - f[RL])
    return tx, ty, tz


@nb.njit(cache=True, inline="always")
def derivative(x, f, p, dx):
    """Write dx/dt of one drone's state ``x`` (13,) under thrusts ``f`` (4,) N into ``dx``."""
    thrust = f[0] + f[1] + f[2] + f[3]
    tx, ty, tz = body_torques(f, p)
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    wp, wq, wr = x[10], x[11], x[12]
    ixx, iyy, izz = p[P_IXX], p[P_IYY], p[P_IZZ]
    a = thrust / p[P_MASS]
    # Third column of R(q): the body z axis in world coordinates.
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    dx[3] = a * 2.0 * (qx * qz + qw * qy)
    dx[4] = a * 2.0 * (qy * qz - qw * qx)
    dx[5] = a * (1.0 - 2.0 * (qx * qx + qy * qy)) - p[P_GRAVITY]
    # q_dot = 1/2 q (x) (0, omega)
    dx[6] = 0.5 * (-qx * wp - qy * wq - qz * wr)
    dx[7] = 0.5 * (qw * wp + qy * wr - qz * wq)
    dx[8] = 0.5 * (qw * wq + qz * wp - qx * wr)
    dx[9] = 0.5 * (qw * wr + qx * wq - qy * wp)
    # Euler's equations: I w_dot = tau - w x (I w)
    dx[10] = (tx - (izz - iyy) * wq * wr) / ixx
    dx[11] = (ty - (ixx - izz) * wr * wp) / iyy
    dx[12] = (tz - (iyy - ixx) * wp * wq) / izz


@nb.njit(cache=True)
def normalise_quaternion(x) -> bool:
    """Renormalise in place; False (and nothing divided) when the state is no longer finite."""
    n = np.sqrt(x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9])
    total = 0.0
    for j in range(13):
        total += x[j]
    if not (n > 0.0 and np.isfinite(n) and np.isfinite(total)):
        return False
    for j in range(6, 10):
        x[j] /= n
    return True


@nb.njit(cache=True)
def _step_one(x, f, p, h, substeps, method, max_rate, k1, k2, k3, k4, tmp):
    """Advance one drone by ``substeps`` steps of ``h`` seconds, in place; returns its status."""
    status = FLYING
    for _ in range(substeps):
        if method == 0:  # explicit Euler, the report's single step
            derivative(x, f, p, k1)
            for j in range(13):
                x[j] += h * k1[j]
        else:  # classical RK4
            derivative(x, f, p, k1)
            for j in range(13):
                tmp[j] = x[j] + 0.5 * h * k1[j]
            derivative(tmp, f, p, k2)
            for j in range(13):
                tmp[j] = x[j] + 0.5 * h * k2[j]
            derivative(tmp, f, p, k3)
            for j in range(13):
                tmp[j] = x[j] + h * k3[j]
            derivative(tmp, f, p, k4)
            for j in range(13):
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if not normalise_quaternion(x):
            return NON_FINITE
        if x[10] * x[10] + x[11] * x[11] + x[12] * x[12] > max_rate * max_rate:
            status = OVER_RATE
    return status


def _integrate(states, thrusts, params, dt, substeps, method, max_rate, status):
    h = dt / substeps
    for i in nb.prange(states.shape[0]):
        k1 = np.empty(13)
        k2 = np.empty(13)
        k3 = np.empty(13)
        k4 = np.empty(13)
        tmp = np.empty(13)
        status[i] = _step_one(states[i], thrusts[i], params[i], h, substeps, method, max_rate, k1, k2, k3, k4, tmp)


_integrate_kernel = BatchedKernel(_integrate)


def integrate_inplace(
    states: np.ndarray,
    thrusts: np.ndarray,
    params: np.ndarray,
    dt: float,
    substeps: int = 1,
    method: int = INTEGRATORS["rk4"],
    max_rate: float = np.inf,
    status: np.ndarray | None = None,
) -> np.ndarray:
    """Advance (N, 13) ``states`` by one control step ``dt`` s, thrusts (N, 4) N held constant.

    ``params`` is (N, N_PARAMS) from :meth:`VehicleParams.packed`; all arrays float64, C-contiguous.
    Returns ``status`` (N,) int8, per drone :data:`FLYING`, :data:`OVER_RATE` (‖ω‖ > ``max_rate``
    rad/s at some substep) or :data:`NON_FINITE` (the state blew up; that drone stops there).
    Nothing raises on numerical blow-up.
    """
    if status is None:
        status = np.zeros(states.shape[0], dtype=np.int8)
    _integrate_kernel(states.shape[0], states, thrusts, params, dt, substeps, method, max_rate, status)
    return status


def step(
    states: np.ndarray,
    thrusts: np.ndarray,
    params: VehicleParams,
    dt: float,
    substeps: int = 1,
    integrator: str = "rk4",
) -> np.ndarray:
    """Pure version: returns the states (N, 13) after one control step of ``dt`` s."""
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; choose one of {sorted(INTEGRATORS)}")
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
    out = np.array(np.atleast_2d(states), dtype=np.float64, order="C", copy=True)
    f = np.ascontiguousarray(np.broadcast_to(thrusts, (out.shape[0], 4)), dtype=np.float64)
    p = np.ascontiguousarray(np.broadcast_to(params.packed(), (out.shape[0], params.packed().size)))
    integrate_inplace(out, f, p, float(dt), int(substeps), INTEGRATORS[integrator])
    return out


def state_derivative(state: np.ndarray, thrusts: np.ndarray, params: VehicleParams) -> np.ndarray:
    """dx/dt (13,) of one drone; for reference integrators and tests."""
    dx = np.empty(STATE_DIM)
    derivative(np.asarray(state, float), np.asarray(thrusts, float), params.packed(), dx)
    return dx


def torques(thrusts: np.ndarray, params: VehicleParams) -> np.ndarray:
    """Body torques (3,) N m for thrusts (4,) N in action order."""
    return np.array(body_torques(np.asarray(thrusts, float), params.packed()))
