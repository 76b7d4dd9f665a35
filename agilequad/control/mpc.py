"""A nonlinear model-predictive controller with the vehicle's full model, per-motor thrusts at 50 Hz.

Every control step, for each drone, it solves over a horizon of ``horizon_steps`` intervals of
``interval_s``:

    minimise  Σ_k w_k (w_p ‖p_k − p_ref(t + k h)‖² + w_v ‖v_k − v_ref(t + k h)‖² + w_ω ‖ω_k‖²)
              + Σ_k w_F ‖F_k − F_hover‖²
    subject to x_0 = the observed state, x_{k+1} = RK4(x_k, F_k, h), 0 ≤ F_k ≤ F_max,

with w_k = 1 and ``w_terminal`` at the last node. x is the 13-state rigid body of
docs/conventions.md ("Dynamics"), the same equations as the simulator and the time-optimal
references (agilequad.dynamics.symbolic), with the nominal vehicle's mass, inertia, arm and
thrust limit. It tracks the references the other controllers fly (agilequad.control.references:
the setpoint, the dive's minimum-time descent, the minimum-snap path through the gates, the
track's own curve), but sees them over the whole horizon, as a preview.

It is solved as a real-time iteration (Diehl, Bock and Schlöder 2005): one step of CasADi's SQP
method (its ``qrqp`` QP solver, the exact Hessian) from the last solution moved on by a control
step (a drone's first step takes five). Its first move is flown. (Compiling the program's
functions with gcc, CasADi's ``jit``, halved the iteration's time but took over two minutes per
program: not worth it for an evaluation.) Integral action, as the other two have, moves the
reference against the position error's integral (``k_shift`` times the geometric controller's
integral, summed only near the reference), so that a steady wind or a wrong mass leaves no
offset. The flip's climb and spin are the rate-mode
sequence of agilequad.control.flip, flown as the geometric controller flies it; the MPC takes
over for the recovery.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agilequad.control.base import ControllerError, gain, read_state
from agilequad.control.geometric import TASK_GAINS, Geometric, GeometricGains
from agilequad.dynamics.params import VehicleParams
from agilequad.dynamics.symbolic import rk4_step


@dataclass(frozen=True)
class MPCGains(GeometricGains):
    horizon_steps: float = gain(10, "intervals of the prediction horizon")
    interval_s: float = gain(0.07, "s, each interval of the horizon")
    w_position: float = gain(100.0, "1/m²: position error")
    w_velocity: float = gain(10.0, "s²/m²: velocity error")
    w_rate: float = gain(1.0, "s²: body rates")
    w_thrust: float = gain(0.1, "1/N²: each thrust's distance from hover")
    w_terminal: float = gain(10.0, "the last node's weight, times the others'")
    k_shift: float = gain(0.5, "1/s: the reference moved against the position error's integral")


MPC_TASK_GAINS = {"track": {"w_position": 200.0}}
FIRST_ITERATIONS = 5
"""SQP iterations of a drone's first step, from a guess of its start held still (one after)."""
_PROGRAMS: dict[tuple, object] = {}


def _casadi():
    try:
        import casadi
    except ImportError:
        raise ControllerError("the mpc controller needs CasADi: pip install 'agilequad[optimal]'") from None
    return casadi


def program(params: VehicleParams, weights: tuple, steps: int, h: float):
    """The CasADi function (x0 (13), ref (6, N+1), X guess (13, N+1), F guess (4, N)) ->
    (X, F) of one real-time iteration; built (and compiled) once per vehicle and gains."""
    key = (tuple(params.packed()), weights, steps, h)
    if key not in _PROGRAMS:
        _PROGRAMS[key] = _build(params, weights, steps, h)
    return _PROGRAMS[key]


def _build(params: VehicleParams, weights: tuple, steps: int, h: float):
    ca = _casadi()
    w_p, w_v, w_w, w_f, w_end = weights
    step = rk4_step(ca, params, 0.0, 1)
    opti = ca.Opti()
    X, F = [], []
    for _ in range(steps):  # the stage order x_0, F_0, x_1, F_1, ... the solver's sparsity follows
        X.append(opti.variable(13))
        F.append(opti.variable(4))
    X.append(opti.variable(13))
    x0, ref = opti.parameter(13), opti.parameter(6, steps + 1)
    hover = params.hover_thrust_n
    cost = 0
    for k in range(steps + 1):
        w = w_end if k == steps else 1.0
        cost += w * (w_p * ca.sumsqr(X[k][0:3] - ref[0:3, k]) + w_v * ca.sumsqr(X[k][3:6] - ref[3:6, k])
                     + w_w * ca.sumsqr(X[k][10:13]))  # fmt: skip
        if k < steps:
            cost += w_f * ca.sumsqr(F[k] - hover)
    opti.minimize(cost)
    opti.subject_to(X[0] == x0)
    for k in range(steps):
        opti.subject_to(X[k + 1] == step(X[k], F[k], h))
        opti.subject_to(opti.bounded(0.0, F[k], params.max_thrust_n))
    options = {"expand": True, "qpsol": "qrqp", "max_iter": 1, "print_time": False, "print_header": False, "show_eval_warnings": False,
               "print_iteration": False, "print_status": False, "error_on_fail": False,
               "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}}  # fmt: skip
    opti.solver("sqpmethod", options)
    return opti.to_function("mpc", [x0, ref, ca.horzcat(*X), ca.horzcat(*F)], [ca.horzcat(*X), ca.horzcat(*F)])


def quaternions(R: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) [w, x, y, z] of rotation matrices (N, 3, 3), w ≥ 0 (Shepperd's method)."""
    out = np.empty((len(R), 4))
    for i, m in enumerate(R):
        trace = m[0, 0] + m[1, 1] + m[2, 2]
        j = int(np.argmax([trace, m[0, 0], m[1, 1], m[2, 2]]))
        if j == 0:
            s = 2.0 * np.sqrt(1.0 + trace)
            q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
        elif j == 1:
            s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
            q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
        elif j == 2:
            s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
            q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
            q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
        out[i] = q if q[0] >= 0 else np.negative(q)
    return out


class MPC(Geometric):
    name = "mpc"
    summary = "nonlinear MPC with the full model (CasADi, one SQP iteration per step), per-motor thrusts at 50 Hz"

    @classmethod
    def default_gains(cls, task: str) -> MPCGains:
        return MPCGains(**TASK_GAINS.get(task, {}), **MPC_TASK_GAINS.get(task, {}))

    @classmethod
    def env_kwargs(cls, task: str) -> dict:
        out = {"control_rate_hz": 50}
        return {**out, "recover": True} if task == "flip" else out

    def __init__(self, sim, task: str, gains: MPCGains) -> None:
        super().__init__(sim, task, gains)
        self.horizon = int(gains.horizon_steps)
        if self.horizon < 1 or gains.interval_s <= 0:
            raise ControllerError("mpc: horizon_steps must be at least 1 and interval_s positive")
        weights = (gains.w_position, gains.w_velocity, gains.w_rate, gains.w_thrust, gains.w_terminal)
        self.solve = program(self.params, weights, self.horizon, float(gains.interval_s))
        self.X = None  # each drone's last solution (n, 13, N+1) and thrusts (n, 4, N): the next start
        self.F = np.full((sim.n, 4, self.horizon), self.params.hover_thrust_n)
        self.solved = np.zeros(sim.n, bool)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        t = self.steps * self.dt
        with np.errstate(invalid="ignore", divide="ignore"):  # an ended drone's zeroed quaternion
            thrusts = super().__call__(obs)  # the flip's sequence (and the step count)
        fly = np.ones(len(obs), bool)
        if self.flip is not None:
            phase = self.flip.phases(obs)
            fly &= ~(phase.climbing | phase.spinning)
        with np.errstate(invalid="ignore", divide="ignore"):
            x, v, R, omega = read_state(self.task, obs, self.pitch)
            state = np.concatenate([x, v, quaternions(R), omega], axis=1)
        # A drone whose state diverged has ended (the env zeroed its observation): hover thrust, no program.
        ended = ~np.isfinite(state).all(axis=1) | ~np.isfinite(thrusts).all(axis=1)
        thrusts[ended] = self.params.hover_thrust_n
        fly &= ~ended
        if not fly.any():
            return thrusts
        h = float(self.gains.interval_s)
        ref = np.empty((len(obs), 6, self.horizon + 1))
        shift = self.gains.k_shift * self.integral[: len(obs)]  # integral action: no offset under a steady force
        for k in range(self.horizon + 1):
            p_ref, v_ref, _ = self.reference.at(t + k * h)
            ref[:, 0:3, k], ref[:, 3:6, k] = p_ref[: len(obs)] - shift, v_ref[: len(obs)]
        if self.X is None:
            self.X = np.repeat(state[:, :, None], self.horizon + 1, axis=2)
        for i in np.flatnonzero(fly):
            X, F = self.X[i], self.F[i]
            X[:, 0] = state[i]
            try:
                for _ in range(1 if self.solved[i] else FIRST_ITERATIONS):
                    X, F = (np.asarray(a) for a in self.solve(state[i], ref[i], X, F))
            except RuntimeError:  # the iteration diverged (an infinite state): start again from the state
                X = F = np.full(1, np.nan)
            if np.all(np.isfinite(F)) and np.all(np.isfinite(X)):
                thrusts[i] = np.clip(F[:, 0], 0.0, self.params.max_thrust_n)
                self.X[i], self.F[i] = advance(X, self.dt / h), advance(F, self.dt / h)
                self.solved[i] = True
            else:  # this step the geometric controller's thrusts; the next starts afresh
                self.X[i] = np.repeat(state[i][:, None], self.horizon + 1, axis=1)
                self.F[i] = self.params.hover_thrust_n
                self.solved[i] = False
        return thrusts


def advance(trajectory: np.ndarray, fraction: float) -> np.ndarray:
    """A solution's nodes (rows, K) moved ``fraction`` of an interval later (linear between nodes,
    the last held): the guess of the next control step."""
    later = np.concatenate([trajectory[:, 1:], trajectory[:, -1:]], axis=1)
    return (1.0 - fraction) * trajectory + fraction * later
