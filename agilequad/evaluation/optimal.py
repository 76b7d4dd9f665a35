"""Time-optimal references: each task's minimum-time manoeuvre of our vehicle, with its full dynamics.

A pilot's time means little without what the vehicle could do. Here that is a nonlinear program:
the rigid body and quaternion of docs/conventions.md ("Dynamics"), four motor thrusts in
[0, F_max] held over each interval, the gyro limit on the body rates, and the task's start and
success set. It is transcribed by direct multiple shooting (RK4 within each interval, the
interval lengths free through one duration per phase) and solved with IPOPT through CasADi
(``pip install 'agilequad[optimal]'``). The slalom is one phase per gate, started from the point
mass's time-optimal flight (:mod:`agilequad.evaluation.lower_bound`), and passes each opening less
the drone's radius. IPOPT finds a local optimum: a time it reports is one the vehicle can fly
(replayed open-loop in the simulator, it follows the solution), and an estimate of the best.

Thrust order and units are the env's: ``[F_FR, F_RL, F_FL, F_RR]`` in newtons.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.dynamics.rigid_body import INTEGRATORS, integrate_inplace
from agilequad.dynamics.symbolic import rk4_step
from agilequad.errors import UserError

OPTIMAL_TASKS = ("hover", "flip", "dive", "slalom")
STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "p", "q", "r")
THRUST_NAMES = ("F_FR", "F_RL", "F_FL", "F_RR")
RK4_SUBSTEPS = 2
"""RK4 steps per shooting interval (intervals are about 25 ms: RK4 at 12 ms is far inside its range)."""


def drone_radius_m(params: VehicleParams) -> float:
    """How far the airframe reaches from its centre: a rotor's distance, L/√2, plus a propeller
    of radius L/2 (adjacent propellers touching), 0.18 m for the default vehicle."""
    return params.rotor_spacing_m * (1.0 / math.sqrt(2.0) + 0.5)


def airframe_options(vehicle: str | None) -> dict[str, Any]:
    """The solvers' keywords for the airframe ``vehicle`` (None: the report's): its rigid body and
    thrust limit, its gyro limit, and its motor lag (the faster of rising and falling, so that the
    time stays a bound; docs/vehicles.md)."""
    from agilequad.dynamics.vehicles import airframe

    flown = airframe(vehicle)
    return {"params": flown.params(), "max_rate": flown.max_body_rate_radps, "motor_tau_s": min(flown.motor_lag())}


def descent_time(height_m: float, thrust_to_weight: float = 3.0, g: float = 9.81, end_speed_mps: float = 0.0) -> float:
    """The 1-D minimum time to descend ``height_m`` from rest, arriving at ``end_speed_mps``
    downwards (at most the free-fall speed): free fall at g, then full thrust, braking at
    (T/W − 1) g. The closed form every full-dynamics dive must not beat."""
    brake = (thrust_to_weight - 1.0) * g
    # v_peak^2 / (2 g) + (v_peak^2 - v_end^2) / (2 brake) = h
    v_peak = math.sqrt((2.0 * height_m + end_speed_mps**2 / brake) / (1.0 / g + 1.0 / brake))
    return v_peak / g + (v_peak - end_speed_mps) / brake


@dataclass
class Solution:
    """A solved manoeuvre: times (K+1,), states (K+1, 13), thrusts (K, 4) held over each interval."""

    task: str
    time_s: float
    """The manoeuvre's minimum time: start to the success set (the slalom: to the last gate)."""
    t: np.ndarray
    states: np.ndarray
    thrusts: np.ndarray
    phase_ends: list[int]
    """Index into ``t`` where each phase ends (the slalom: each gate's passage)."""
    status: str
    solve_s: float
    iterations: int
    details: dict[str, Any] = field(default_factory=dict)
    """Task figures: the point mass's time, the closed form, the flip's time to 360°, the course."""

    @property
    def success(self) -> bool:
        return self.status == "Solve_Succeeded"

    def summary(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "time_s": self.time_s,
            "solver_status": self.status,
            "solve_s": self.solve_s,
            "iterations": self.iterations,
            "intervals": len(self.thrusts),
            "phase_end_times_s": [float(self.t[k]) for k in self.phase_ends],
            **self.details,
        }

    def save(self, out: Path) -> list[Path]:
        """Write ``optimal.npz``, ``optimal.csv`` (one row per node; thrusts held from it) and
        ``optimal.json`` (the summary) into the folder ``out``."""
        out.mkdir(parents=True, exist_ok=True)
        npz = out / "optimal.npz"
        np.savez(npz, t=self.t, states=self.states, thrusts=self.thrusts, phase_ends=np.array(self.phase_ends))
        rows = out / "optimal.csv"
        with rows.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", *STATE_NAMES, *THRUST_NAMES])
            held = np.vstack([self.thrusts, np.full((1, 4), np.nan)])  # the last node holds no thrust
            for k in range(len(self.t)):
                w.writerow([f"{self.t[k]:.6f}", *(f"{v:.9g}" for v in self.states[k]), *(f"{v:.9g}" for v in held[k])])
        summary = out / "optimal.json"
        summary.write_text(json.dumps(self.summary(), indent=1))
        return [npz, rows, summary]


def load_solution(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an ``optimal.npz`` (a file or the folder holding one)."""
    path = Path(path)
    if path.is_dir():
        path = path / "optimal.npz"
    if not path.is_file():
        raise UserError(f"no optimal solution at {path}; write one with `agilequad optimal TASK --out DIR`")
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def replay(solution: Solution, params: VehicleParams | None = None) -> np.ndarray:
    """The solution's thrusts flown open-loop by the simulator's own integrator (RK4, the same
    substeps per interval): the states (K+1, 13) it reaches, to compare with ``solution.states``."""
    params = VehicleParams.coerce(params)
    packed = np.ascontiguousarray(params.packed()[None])
    states = [solution.states[0].copy()]
    x = solution.states[:1].copy()
    for k in range(len(solution.thrusts)):
        dt = float(solution.t[k + 1] - solution.t[k])
        integrate_inplace(x, np.ascontiguousarray(solution.thrusts[k : k + 1]), packed, dt, RK4_SUBSTEPS,
                          INTEGRATORS["rk4"])  # fmt: skip
        states.append(x[0].copy())
    return np.array(states)


# ------------------------------------------------------------------------------ the program


def _casadi():
    try:
        import casadi
    except ImportError:
        raise UserError("agilequad optimal needs CasADi (IPOPT inside): pip install 'agilequad[optimal]'") from None
    return casadi


@dataclass
class _Phase:
    intervals: int
    guess_s: float
    min_s: float = 0.05
    max_s: float = 30.0


class _Program:
    """Minimum total time over phases of free duration; states X (13, K+1), thrusts U (4, K).

    With ``motor_tau_s`` > 0, X has four more rows, the lagged thrusts, which start at hover."""

    def __init__(self, params: VehicleParams, phases: list[_Phase], max_rate: float, motor_tau_s: float = 0.0) -> None:
        ca = self.ca = _casadi()
        self.params = params
        self.phases = phases
        self.opti = opti = ca.Opti()
        self.K = K = sum(p.intervals for p in phases)
        self.X = opti.variable(17 if motor_tau_s > 0.0 else 13, K + 1)
        self.U = opti.variable(4, K)
        self.T = opti.variable(len(phases))
        step = rk4_step(ca, params, motor_tau_s, RK4_SUBSTEPS)
        if motor_tau_s > 0.0:
            opti.subject_to(self.X[13:17, 0] == params.hover_thrust_n)
            opti.set_initial(self.X[13:17, :], params.hover_thrust_n)
        self.ends: list[int] = []
        j = 0
        for i, phase in enumerate(phases):
            h = self.T[i] / phase.intervals
            for _ in range(phase.intervals):
                opti.subject_to(self.X[:, j + 1] == step(self.X[:, j], self.U[:, j], h))
                j += 1
            self.ends.append(j)
            opti.subject_to(opti.bounded(phase.min_s, self.T[i], phase.max_s))
            opti.set_initial(self.T[i], phase.guess_s)
        opti.subject_to(opti.bounded(0.0, ca.vec(self.U), params.max_thrust_n))
        rates = self.X[10:13, :]
        opti.subject_to(ca.sum1(rates * rates) <= max_rate**2)
        opti.set_initial(self.U, params.hover_thrust_n)
        opti.minimize(ca.sum1(self.T))

    def node_times(self, durations: np.ndarray) -> np.ndarray:
        t = [0.0]
        for phase, d in zip(self.phases, durations):
            t.extend(t[-1] + d / phase.intervals * np.arange(1, phase.intervals + 1))
        return np.array(t)

    def guess_states(self, states: np.ndarray) -> None:
        self.opti.set_initial(self.X[:13, :], states.T)

    def solve(self, task: str, details: dict[str, Any]) -> Solution:
        opti = self.opti
        opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000, "tol": 1e-8})
        start = time.perf_counter()
        try:
            sol = opti.solve()
            values = sol.value
            stats = sol.stats()
        except RuntimeError:  # not converged: report what it reached, marked by its status
            values = opti.debug.value
            stats = opti.stats()
        solve_s = time.perf_counter() - start
        durations = np.atleast_1d(np.asarray(values(self.T), float))
        return Solution(
            task=task,
            time_s=float(durations.sum()),
            t=self.node_times(durations),
            states=np.asarray(values(self.X[:13, :]), float).T.copy(),
            thrusts=np.asarray(values(self.U), float).reshape(4, -1).T.copy(),
            phase_ends=list(self.ends),
            status=str(stats.get("return_status", "unknown")),
            solve_s=solve_s,
            iterations=int(stats.get("iter_count", -1)),
            details=details,
        )


def _level(n: int, p0, p1) -> np.ndarray:
    """n states from p0 to p1 in a straight line, level, at the mean velocity (a first guess)."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    states = np.zeros((n, 13))
    states[:, :3] = (1 - s) * np.asarray(p0, float) + s * np.asarray(p1, float)
    states[:, 6] = 1.0
    return states


# ------------------------------------------------------------------------------- the tasks


def solve_hover(start: np.ndarray, setpoint, params: VehicleParams | None = None, *, tolerance_m: float = 0.1,
                tolerance_speed_mps: float = 0.2, tolerance_tilt_deg: float = 10.0, ground_m: float = 0.1,
                max_rate: float = 35.0, intervals: int = 40, motor_tau_s: float = 0.0) -> Solution:  # fmt: skip
    """From ``start`` (13,) into the hover's tolerance box around ``setpoint``: within
    ``tolerance_m``, slower than ``tolerance_speed_mps``, tilted less than ``tolerance_tilt_deg``."""
    params = VehicleParams.coerce(params)
    prog = _Program(params, [_Phase(intervals, 1.0)], max_rate, motor_tau_s)
    opti, ca, X = prog.opti, prog.ca, prog.X
    sp = np.asarray(setpoint, float)
    opti.subject_to(X[:13, 0] == start)
    end = X[:, -1]
    opti.subject_to(ca.sumsqr(end[0:3] - sp) <= tolerance_m**2)
    opti.subject_to(ca.sumsqr(end[3:6]) <= tolerance_speed_mps**2)
    opti.subject_to(1 - 2 * (end[7] ** 2 + end[8] ** 2) >= math.cos(math.radians(tolerance_tilt_deg)))
    opti.subject_to(X[2, :] >= ground_m)
    guess = _level(intervals + 1, start[:3], sp)
    guess[:, 6:10] = start[6:10]
    prog.guess_states(guess)
    return prog.solve("hover", {"setpoint": sp.tolist(), "start": np.asarray(start).tolist()})


def solve_dive(start_z: float = 20.0, target=(0.0, 0.0, 1.0), params: VehicleParams | None = None, *,
               zone_half_height_m: float = 0.5, zone_radius_m: float = 1.5, max_vertical_speed_mps: float = 1.0,
               ground_m: float = 0.5, max_rate: float = 35.0, intervals: int = 50, start_xy=(0.0, 0.0),
               motor_tau_s: float = 0.0, inverted: bool | None = None) -> Solution:  # fmt: skip
    """From rest, level, at ``(start_xy, start_z)`` into the dive's success set around ``target``.

    IPOPT finds a local optimum near its first guess, and a strong airframe has two: upright
    (free fall, then braking) and inverted (roll over, thrust downwards, roll back, brake), which
    pays at a high thrust-to-weight (the 5-inch racer's 6.3). ``inverted`` True or False starts
    from that guess only; None solves from both and keeps the faster (its ``details`` hold both)."""
    if inverted is None:
        both = [solve_dive(start_z, target, params, zone_half_height_m=zone_half_height_m, zone_radius_m=zone_radius_m,
                           max_vertical_speed_mps=max_vertical_speed_mps, ground_m=ground_m, max_rate=max_rate,
                           intervals=intervals, start_xy=start_xy, motor_tau_s=motor_tau_s, inverted=flag)
                for flag in (False, True)]  # fmt: skip
        solved = [x for x in both if x.success] or both
        best = min(solved, key=lambda x: x.time_s)
        best.details["upright_s"], best.details["inverted_s"] = (x.time_s if x.success else math.nan for x in both)
        best.solve_s = sum(x.solve_s for x in both)
        best.iterations = sum(x.iterations for x in both)
        return best
    params = VehicleParams.coerce(params)
    target = np.asarray(target, float)
    t_w = params.max_thrust_factor
    g = params.gravity_mps2
    closed = descent_time(start_z - target[2], t_w, g)
    into_set = descent_time(start_z - target[2] - zone_half_height_m, t_w, g, max_vertical_speed_mps)
    prog = _Program(params, [_Phase(intervals, closed)], max_rate, motor_tau_s)
    opti, ca, X = prog.opti, prog.ca, prog.X
    start = np.zeros(13)
    start[:2], start[2], start[6] = start_xy, start_z, 1.0
    opti.subject_to(X[:13, 0] == start)
    end = X[:, -1]
    opti.subject_to(opti.bounded(-zone_half_height_m, end[2] - target[2], zone_half_height_m))
    opti.subject_to(ca.sumsqr(end[0:2] - target[:2]) <= zone_radius_m**2)
    opti.subject_to(opti.bounded(-max_vertical_speed_mps, end[5], max_vertical_speed_mps))
    opti.subject_to(X[2, :] >= ground_m)
    guess = _level(intervals + 1, start[:3], [start_xy[0], start_xy[1], target[2]])
    if inverted:  # roll over in the first fifth, inverted to halfway, upright again by seven tenths
        s = np.linspace(0.0, 1.0, intervals + 1)
        roll = np.pi * (np.clip(s / 0.2, 0.0, 1.0) + np.clip((s - 0.5) / 0.2, 0.0, 1.0))
        guess[:, 6], guess[:, 7] = np.cos(roll / 2), np.sin(roll / 2)
    prog.guess_states(guess)
    details = {
        "start_z_m": start_z,
        "closed_form_rest_s": closed,
        "closed_form_into_set_s": into_set,
        "closed_form_note": "1-D: free fall at g, then full thrust (T/W - 1) g, upright; to rest at the target "
        "height, and into the success set (its top edge at the largest allowed vertical speed)",
        "guess": "inverted" if inverted else "upright",
    }
    return prog.solve("dive", details)


def solve_flip(params: VehicleParams | None = None, *, altitude_m: float = 2.0, band=(1.0, 3.0),
               recover_tilt_deg: float = 10.0, recover_rate_radps: float = 1.0, recover_altitude_band_m: float = 0.5,
               max_speed_mps: float = 10.0, max_rate: float = 35.0, intervals: int = 40, direction: int = 1,
               may_spin: bool = False, motor_tau_s: float = 0.0, duration_s: float | None = None) -> Solution:  # fmt: skip
    """One roll of 360° from hover at ``altitude_m``, ending level within the recovery tolerances
    (tilt, body rate, altitude), inside the 1-3 m band throughout; with ``may_spin`` it only has to
    have turned 360° (still rolling, anywhere in the band).

    ``motor_tau_s`` lags the motors (see :func:`agilequad.dynamics.symbolic.rk4_step`). ``duration_s`` fixes the time instead
    of minimising it: with ``intervals`` set to duration / control period, the program asks whether
    a pilot commanding at that period can fly the flip in that time (:func:`held_flip_time`).

    The turn is told apart from no turn by the quaternion's sign: a continuous path from
    (1, 0, 0, 0) that ends with q_w < 0 has turned more than 180°, and with direction × q_x <= 0
    then too it has turned 360° or more.
    """
    params = VehicleParams.coerce(params)
    phase = _Phase(intervals, 0.6) if duration_s is None else _Phase(intervals, duration_s, duration_s, duration_s)
    prog = _Program(params, [phase], max_rate, motor_tau_s)
    opti, ca, X = prog.opti, prog.ca, prog.X
    start = np.zeros(13)
    start[2], start[6] = altitude_m, 1.0
    opti.subject_to(X[:13, 0] == start)
    end = X[:, -1]
    opti.subject_to(end[6] <= 0.0)
    opti.subject_to(direction * end[7] <= 0.0)
    if not may_spin:
        opti.subject_to(1 - 2 * (end[7] ** 2 + end[8] ** 2) >= math.cos(math.radians(recover_tilt_deg)))
        opti.subject_to(ca.sumsqr(end[10:13]) <= recover_rate_radps**2)
        opti.subject_to(opti.bounded(-recover_altitude_band_m, end[2] - altitude_m, recover_altitude_band_m))
    opti.subject_to(opti.bounded(band[0], X[2, :], band[1]))
    opti.subject_to(ca.sum1(X[3:6, :] ** 2) <= max_speed_mps**2)
    # a roll: turned about the body x axis, so q_y and q_z stay small (an airframe of similar
    # inertias and strong yaw torque otherwise "flips" about a tilted axis the quaternion's sign alone accepts)
    opti.subject_to(opti.bounded(-ROLL_AXIS_SLACK, X[8:10, :], ROLL_AXIS_SLACK))
    guess = _level(intervals + 1, start[:3], start[:3])
    angle = direction * np.linspace(0.0, 2 * np.pi, intervals + 1)
    guess[:, 6], guess[:, 7] = np.cos(angle / 2), np.sin(angle / 2)
    guess[:, 10] = direction * 2 * np.pi / phase.guess_s
    prog.guess_states(guess)
    solution = prog.solve("flip", {"may_spin": may_spin, "motor_tau_s": motor_tau_s})
    solution.details["turn_360_s"] = turn_time(solution.t, solution.states)
    return solution


ROLL_AXIS_SLACK = 0.2
"""|q_y|, |q_z| along the flip's path at most this (the axis of the turn within some 12° of body x)."""


def held_flip_time(control_period_s: float = 0.05, params: VehicleParams | None = None, *, first_steps: int = 8,
                   max_steps: int = 40, **flip_options) -> Solution:  # fmt: skip
    """The fastest flip (as :func:`solve_flip`) whose thrusts are held over whole control periods,
    as a pilot's are: the smallest number of periods for which the program is feasible, searched
    upwards from ``first_steps``. Its ``time_s`` is a whole number of periods."""
    for steps in range(first_steps, max_steps + 1):
        solution = solve_flip(params, intervals=steps, duration_s=steps * control_period_s, **flip_options)
        if solution.success:
            solution.details["control_period_s"] = control_period_s
            return solution
    raise UserError(f"no flip within {max_steps} control periods of {control_period_s} s")


def turn_time(t: np.ndarray, states: np.ndarray) -> float:
    """When the roll angle, unwrapped (as the flip task counts φ_cum), first reaches ±360° (linear
    between nodes); NaN if it never does."""
    qw, qx, qy, qz = states[:, 6], states[:, 7], states[:, 8], states[:, 9]
    roll = np.unwrap(np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy)))
    turned = np.abs(roll - roll[0])
    turned[-1] += 1e-9  # a solution that ends exactly at 360° has turned it
    k = int(np.argmax(turned >= 2 * np.pi)) if (turned >= 2 * np.pi).any() else -1
    if k <= 0:
        return float("nan")
    f = (2 * np.pi - turned[k - 1]) / (turned[k] - turned[k - 1])
    return float(t[k - 1] + f * (t[k] - t[k - 1]))


def _gate_constraints(opti, position, velocity, gate: np.ndarray, inner: np.ndarray) -> None:
    """The pass of one gate: on its plane, inside the opening less the margin, crossing along its normal."""
    c, n = gate[:3], gate[3:5]
    rel = position - c
    opti.subject_to(rel[0] * n[0] + rel[1] * n[1] == 0)
    opti.subject_to(opti.bounded(-inner[5], -rel[0] * n[1] + rel[1] * n[0], inner[5]))
    opti.subject_to(opti.bounded(-inner[6], rel[2], inner[6]))
    opti.subject_to(velocity[0] * n[0] + velocity[1] * n[1] >= 0.0)


def solve_point_mass(gates: np.ndarray, start, thrust_to_weight: float = 3.0, g: float = 9.81, *,
                     ground_m: float = 0.2, intervals_per_gate: int = 20, margin_m: float = 0.0) -> dict[str, Any]:  # fmt: skip
    """The point mass's time-optimal flight from rest at ``start`` through the openings (less
    ``margin_m``): acceleration = thrust (any direction, at most T/W g) + gravity, piecewise
    constant. Returns ``time_s``, ``leg_s``, node times ``t``, positions and velocities
    ``states`` (K+1, 6), thrust accelerations ``accel`` (K, 3), ``status``."""
    ca = _casadi()
    gates = np.asarray(gates, float)
    start = np.asarray(start, float)
    inner = gates.copy()
    inner[:, 5:7] = np.maximum(gates[:, 5:7] - margin_m, 0.0)
    n_legs, m = len(gates), intervals_per_gate
    opti = ca.Opti()
    X = opti.variable(6, n_legs * m + 1)
    A = opti.variable(3, n_legs * m)
    T = opti.variable(n_legs)
    gravity = np.array([0.0, 0.0, -g])
    chain = np.vstack([start, gates[:, :3]])
    legs = np.linalg.norm(np.diff(chain, axis=0), axis=1)
    speed = math.sqrt(thrust_to_weight * g * legs.sum())  # about what a straight flat-out line reaches
    for k in range(n_legs):
        h = T[k] / m
        for j in range(k * m, (k + 1) * m):
            acc = A[:, j] + gravity
            opti.subject_to(X[0:3, j + 1] == X[0:3, j] + h * X[3:6, j] + 0.5 * h * h * acc)
            opti.subject_to(X[3:6, j + 1] == X[3:6, j] + h * acc)
        _gate_constraints(opti, X[0:3, (k + 1) * m], X[3:6, (k + 1) * m], gates[k], inner[k])
        opti.subject_to(opti.bounded(0.05, T[k], 20.0))
        opti.set_initial(T[k], max(legs[k] / speed, 0.2))
    opti.subject_to(X[:, 0] == np.r_[start, np.zeros(3)])
    opti.subject_to(ca.sum1(A * A) <= (thrust_to_weight * g) ** 2)
    opti.subject_to(X[2, :] >= ground_m)
    s = np.linspace(0, 1, m + 1)[1:, None]
    guess = [np.r_[start, np.zeros(3)]]
    for k in range(n_legs):
        direction = (chain[k + 1] - chain[k]) / max(legs[k], 1e-9)
        guess.extend(np.c_[chain[k] + s * (chain[k + 1] - chain[k]), np.tile(direction * speed, (m, 1))])
    opti.set_initial(X, np.array(guess).T)
    opti.set_initial(A, np.tile(-gravity, (n_legs * m, 1)).T)
    opti.minimize(ca.sum1(T))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": 3000, "tol": 1e-8})
    try:
        sol = opti.solve()
        value, status = sol.value, str(sol.stats().get("return_status"))
    except RuntimeError:
        value, status = opti.debug.value, str(opti.stats().get("return_status"))
    durations = np.atleast_1d(np.asarray(value(T), float))
    t = [0.0]
    for d in durations:
        t.extend(t[-1] + d / m * np.arange(1, m + 1))
    return {
        "time_s": float(durations.sum()),
        "leg_s": durations.tolist(),
        "t": np.array(t),
        "states": np.asarray(value(X), float).T.copy(),
        "accel": np.asarray(value(A), float).reshape(3, -1).T.copy(),
        "status": status,
    }


def _attitude_along(thrust: np.ndarray) -> np.ndarray:
    """Unit quaternions (K, 4) turning body z onto each thrust direction (K, 3) by the shortest arc."""
    d = thrust / np.maximum(np.linalg.norm(thrust, axis=1, keepdims=True), 1e-9)
    q = np.c_[1.0 + d[:, 2], -d[:, 1], d[:, 0], np.zeros(len(d))]  # z x d = (-d_y, d_x, 0)
    return q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-9)


def solve_course(gates: np.ndarray, start, params: VehicleParams | None = None, *, ground_m: float = 0.2,
                 max_rate: float = 35.0, intervals_per_gate: int = 20, margin_m: float | None = None,
                 motor_tau_s: float = 0.0) -> Solution:  # fmt: skip
    """From hover at ``start`` through each gate's opening in order (less the drone's radius,
    ``margin_m``), crossing each plane along its normal; ``gates`` are the slalom's packed rows
    (centre xyz, unit normal xy, half width, half height, frame). Started from the point mass's
    solution (:func:`solve_point_mass`), its attitude along the point mass's thrust."""
    params = VehicleParams.coerce(params)
    margin = drone_radius_m(params) if margin_m is None else margin_m
    gates = np.asarray(gates, float)
    start = np.asarray(start, float)
    inner = gates.copy()
    inner[:, 5:7] = np.maximum(gates[:, 5:7] - margin, 0.0)
    point_mass = solve_point_mass(gates, start, params.max_thrust_factor, params.gravity_mps2, ground_m=ground_m,
                                  intervals_per_gate=intervals_per_gate, margin_m=margin)  # fmt: skip
    legs = np.asarray(point_mass["leg_s"])
    prog = _Program(params, [_Phase(intervals_per_gate, d, max_s=20.0) for d in legs], max_rate, motor_tau_s)
    opti, X = prog.opti, prog.X
    x0 = np.zeros(13)
    x0[:3], x0[6] = start, 1.0
    opti.subject_to(X[:13, 0] == x0)
    opti.subject_to(X[2, :] >= ground_m)
    for k, j in enumerate(prog.ends):
        _gate_constraints(opti, X[0:3, j], X[3:6, j], gates[k], inner[k])
    guess = np.zeros((prog.K + 1, 13))
    guess[:, :6] = point_mass["states"]
    accel = point_mass["accel"]
    guess[:, 6:10] = _attitude_along(np.vstack([accel, accel[-1:]]))
    prog.guess_states(guess)
    thrust = np.linalg.norm(accel, axis=1) * params.mass_kg / 4.0
    opti.set_initial(prog.U, np.tile(np.minimum(thrust, params.max_thrust_n), (4, 1)))
    details = {
        "point_mass_s": point_mass["time_s"],
        "point_mass_status": point_mass["status"],
        "margin_m": margin,
        "gates": gates.tolist(),
        "start": start.tolist(),
    }
    return prog.solve("slalom", details)


def course_of(course: Any = None, seed: int = 0, vehicle: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The packed gates (G, 8) and start (3,) the slalom flies with ``course`` (None: the report's;
    ``"random"``: the course the slalom draws for episode ``seed``; a file or gate list), scaled
    to ``vehicle`` as the env scales it (docs/vehicles.md)."""
    from agilequad.envs.factory import make_batch

    sim = make_batch("slalom", 1, course=course, vehicle=vehicle)
    sim.seed([seed])
    sim.reset()
    n = int(sim.episode["n_gates"][0]) if "n_gates" in sim.episode else len(sim.episode["gates"][0])
    return sim.episode["gates"][0, :n].copy(), np.array(sim.task.start, float)


__all__ = [
    "OPTIMAL_TASKS",
    "Solution",
    "airframe_options",
    "course_of",
    "descent_time",
    "drone_radius_m",
    "load_solution",
    "replay",
    "solve_course",
    "solve_dive",
    "solve_flip",
    "solve_hover",
    "solve_point_mass",
    "turn_time",
]
