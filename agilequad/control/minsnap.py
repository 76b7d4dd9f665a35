"""Minimum-snap piecewise polynomials through waypoints (Mellinger and Kumar, ICRA 2011).

Each axis is a piecewise polynomial of degree 7, one piece per leg, with fixed leg durations, in
each piece's own normalised time τ = t / T ∈ [0, 1] (the system stays well conditioned). The
pieces pass through the waypoints with the velocities given there, are continuous in
acceleration, jerk and snap at the inner waypoints, start with no acceleration or jerk and end
with no acceleration. Among all such curves the one minimising the integral of the squared snap
(fourth derivative) is the solution of one linear system (the KKT system of the
equality-constrained quadratic program), solved for all axes at once.

Fixing the velocities matters: with positions alone the minimum-snap curve is a spline of degree
7, continuous to the sixth derivative, and one short or slow leg sets it swinging back and forth
over the whole course (tested).
"""

from __future__ import annotations

import math

import numpy as np

DEGREE = 7
N_COEF = DEGREE + 1


def _derivative_row(tau: float, order: int, T: float) -> np.ndarray:
    """Coefficients c with c @ a = d^order/dt^order of sum_k a_k (t/T)^k at t = tau T."""
    row = np.zeros(N_COEF)
    for k in range(order, N_COEF):
        row[k] = math.factorial(k) / math.factorial(k - order) * tau ** (k - order)
    return row / T**order


def _snap_cost(T: float) -> np.ndarray:
    """Q with a^T Q a = integral_0^T (d^4/dt^4 p)^2 dt for one piece."""
    Q = np.zeros((N_COEF, N_COEF))
    for i in range(4, N_COEF):
        for j in range(4, N_COEF):
            ci = math.factorial(i) / math.factorial(i - 4)
            cj = math.factorial(j) / math.factorial(j - 4)
            Q[i, j] = ci * cj / (i + j - 7)
    return Q / T**7


class MinimumSnap:
    """A minimum-snap curve through ``waypoints`` (M+1, D) at ``velocities`` (M+1, D), with leg
    durations ``durations`` (M,).

    ``sample(t)`` returns position, velocity and acceleration (each (D,)) at time t from the start;
    before 0 and after the end it holds the first and last waypoint at rest.
    """

    def __init__(self, waypoints: np.ndarray, velocities: np.ndarray, durations: np.ndarray) -> None:
        waypoints = np.asarray(waypoints, np.float64)
        velocities = np.asarray(velocities, np.float64)
        durations = np.asarray(durations, np.float64)
        m = len(durations)
        if waypoints.shape[0] != m + 1 or m < 1 or (durations <= 0).any():
            raise ValueError("need M+1 waypoints and M positive leg durations")
        n = m * N_COEF
        Q = np.zeros((n, n))
        rows, rhs = [], []

        def constraint(piece, tau, order, value):
            row = np.zeros(n)
            row[piece * N_COEF : (piece + 1) * N_COEF] = _derivative_row(tau, order, durations[piece])
            rows.append(row)
            rhs.append(value)

        for i, T in enumerate(durations):
            Q[i * N_COEF : (i + 1) * N_COEF, i * N_COEF : (i + 1) * N_COEF] = _snap_cost(T)
            constraint(i, 0.0, 0, waypoints[i])
            constraint(i, 1.0, 0, waypoints[i + 1])
            constraint(i, 0.0, 1, velocities[i])
            constraint(i, 1.0, 1, velocities[i + 1])
        zero = np.zeros(waypoints.shape[1])
        for order in (2, 3):
            constraint(0, 0.0, order, zero)
        constraint(m - 1, 1.0, 2, zero)
        for i in range(m - 1):  # acceleration, jerk and snap continuous at each inner waypoint
            for order in (2, 3, 4):
                row = np.zeros(n)
                row[i * N_COEF : (i + 1) * N_COEF] = _derivative_row(1.0, order, durations[i])
                row[(i + 1) * N_COEF : (i + 2) * N_COEF] = -_derivative_row(0.0, order, durations[i + 1])
                rows.append(row)
                rhs.append(zero)
        A, b = np.array(rows), np.array(rhs)
        kkt = np.block([[2.0 * Q, A.T], [A, np.zeros((len(A), len(A)))]])
        solution = np.linalg.lstsq(kkt, np.vstack([np.zeros((n, b.shape[1])), b]), rcond=None)[0]
        self.coefficients = solution[:n].reshape(m, N_COEF, -1)  # (M, 8, D)
        self.durations = durations
        self.starts = np.concatenate([[0.0], np.cumsum(durations)])
        self.duration = float(self.starts[-1])
        self.waypoints = waypoints
        self.velocities = velocities

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t <= 0.0:
            return self.waypoints[0].copy(), np.zeros_like(self.waypoints[0]), np.zeros_like(self.waypoints[0])
        if t >= self.duration:  # on along the last velocity
            v = self.velocities[-1]
            return self.waypoints[-1] + (t - self.duration) * v, v.copy(), np.zeros_like(v)
        i = min(int(np.searchsorted(self.starts, t, side="right")) - 1, len(self.durations) - 1)
        T = self.durations[i]
        tau = (t - self.starts[i]) / T
        a = self.coefficients[i]
        return tuple(_derivative_row(tau, order, T) @ a for order in (0, 1, 2))
