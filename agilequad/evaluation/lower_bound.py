"""How fast could any quadrotor of this thrust fly a course? Two answers for a point mass.

A quadrotor is a point mass whose acceleration is its thrust (any direction, at most
``thrust_to_weight`` g) plus gravity, with the attitude dynamics on top; so the point mass is at
least as fast, and its time through the gates bounds every pilot's course time from below.

- :func:`distance_bound`: the shortest path from the start through the gate openings, flown from
  rest with the largest acceleration the thrust and gravity can ever give, (T/W + 1) g, and never
  braking: t >= sqrt(2 L / a). Loose, but a proof.
- :func:`time_optimal`: the point mass's time-optimal flight through the openings in order, by
  direct transcription (piecewise-constant thrust, ``nodes`` pieces per leg, leg durations free)
  solved with SLSQP from a straight-line start. It respects the thrust limit and gravity, so it
  is far tighter; it is a local optimum of a non-convex problem, so it is an estimate of the
  point mass's best time, not a proof.

Gate rows are the slalom's packed rows (centre xyz, unit normal xy, half width, half height, frame);
a pass is the point on the gate plane within the opening.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

G = 9.81


def _opening_path(gates: np.ndarray, start: np.ndarray, iterations: int = 200) -> np.ndarray:
    """Points in each gate's opening (N, 3) that make the polyline from ``start`` through them
    shortest (projected gradient on a convex problem: a sum of norms over boxes)."""
    centres = gates[:, :3].copy()
    lateral = np.c_[-gates[:, 4], gates[:, 3], np.zeros(len(gates))]  # in-plane horizontal axis
    offsets = np.zeros((len(gates), 2))  # lateral, vertical
    limits = gates[:, 5:7]
    step = 0.2

    def points():
        return centres + offsets[:, :1] * lateral + np.c_[np.zeros((len(gates), 2)), offsets[:, 1]]

    for _ in range(iterations):
        chain = np.vstack([start, points()])
        seg = np.diff(chain, axis=0)
        unit = seg / np.maximum(np.linalg.norm(seg, axis=1, keepdims=True), 1e-9)
        grad = unit.copy()  # d|p_k - p_{k-1}| / d p_k
        grad[:-1] -= unit[1:]  # d|p_{k+1} - p_k| / d p_k
        offsets[:, 0] -= step * np.einsum("ij,ij->i", grad, lateral)
        offsets[:, 1] -= step * grad[:, 2]
        offsets = np.clip(offsets, -limits, limits)
    return points()


def path_length(gates: np.ndarray, start) -> float:
    """Length of the shortest polyline from ``start`` through every gate opening in order, m."""
    start = np.asarray(start, float)
    chain = np.vstack([start, _opening_path(gates, start)])
    return float(np.linalg.norm(np.diff(chain, axis=0), axis=1).sum())


def distance_bound(gates: np.ndarray, start, thrust_to_weight: float = 3.0) -> float:
    """A proven lower bound on the course time, s: sqrt(2 L / ((T/W + 1) g))."""
    return math.sqrt(2.0 * path_length(gates, start) / ((thrust_to_weight + 1.0) * G))


def time_optimal(gates: np.ndarray, start, thrust_to_weight: float = 3.0, nodes: int = 10) -> dict:
    """The point mass's (locally) time-optimal flight from rest at ``start`` through the gates.

    Returns ``time_s``, the leg durations, the pass points and the solver's status.
    """
    start = np.asarray(start, float)
    n = len(gates)
    a_max = thrust_to_weight * G
    gravity = np.array([0.0, 0.0, -G])
    # Initial guess: the shortest path at the speed a bang-bang straight line would reach.
    points = _opening_path(gates, start)
    legs = np.linalg.norm(np.diff(np.vstack([start, points]), axis=0), axis=1)
    durations0 = np.maximum(legs / max(1.0, math.sqrt(a_max * legs.sum())), 0.05)
    thrust0 = np.tile(-gravity, (n, nodes, 1))

    def unpack(z):
        return z[:n], z[n:].reshape(n, nodes, 3)

    def simulate(z):
        """Positions at the end of each leg (n, 3): exact for piecewise-constant acceleration."""
        durations, thrust = unpack(z)
        h = np.repeat(durations / nodes, nodes)[:, None]  # (n * nodes, 1)
        a = thrust.reshape(-1, 3) + gravity
        v_after = np.cumsum(a * h, axis=0)
        v_before = np.vstack([np.zeros(3), v_after[:-1]])
        p_after = start + np.cumsum(v_before * h + 0.5 * a * h * h, axis=0)
        return p_after[nodes - 1 :: nodes]

    def gate_terms(z):
        ends = simulate(z)
        rel = ends - gates[:, :3]
        along = rel[:, 0] * gates[:, 3] + rel[:, 1] * gates[:, 4]
        across = -rel[:, 0] * gates[:, 4] + rel[:, 1] * gates[:, 3]
        return along, across, rel[:, 2]

    def inside(z):  # half width - |across| and half height - |vertical|, one flight for both
        _, across, vertical = gate_terms(z)
        return np.r_[gates[:, 5] - np.abs(across), gates[:, 6] - np.abs(vertical)]

    constraints = [
        {"type": "eq", "fun": lambda z: gate_terms(z)[0]},
        {"type": "ineq", "fun": inside},
        {"type": "ineq", "fun": lambda z: a_max**2 - (unpack(z)[1] ** 2).sum(axis=2).ravel()},
    ]
    bounds = [(0.01, None)] * n + [(-a_max, a_max)] * (3 * n * nodes)
    z0 = np.r_[durations0, thrust0.ravel()]
    result = minimize(lambda z: z[:n].sum(), z0, method="SLSQP", bounds=bounds, constraints=constraints,
                      options={"maxiter": 500, "ftol": 1e-9})  # fmt: skip
    durations, _ = unpack(result.x)
    along, across, vertical = gate_terms(result.x)
    feasible = (
        np.abs(along).max() < 1e-3
        and (np.abs(across) <= gates[:, 5] + 1e-3).all()
        and (np.abs(vertical) <= gates[:, 6] + 1e-3).all()
    )
    return {
        "time_s": float(durations.sum()),
        "leg_s": durations.tolist(),
        "passes": simulate(result.x).tolist(),
        "feasible": bool(feasible),
        "solver": str(result.message),
    }


__all__ = ["distance_bound", "path_length", "time_optimal"]
