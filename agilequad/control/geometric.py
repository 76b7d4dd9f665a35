"""The geometric tracking controller on SE(3) of Lee, Leok and McClamroch (CDC 2010), flown as
per-motor thrusts at 100 Hz.

For the task's reference x_d, v_d, a_d (agilequad.control.references) and the start's heading:

- e_x = x − x_d, e_v = v − v_d;
- the thrust vector F = −k_x e_x − k_v e_v − k_i ∫e_x dt + m g e_3 + m a_d (the paper's eq. 15
  with z up, and the integral term of Goodarzi, Lee and Leok (2013) against a wrong mass or a
  steady wind, summed only within ``integral_radius_m`` of the reference and clamped), and the collective f = F · R e_3;
- R_d: b_3d = F / ‖F‖, b_2d = b_3d × b_1c / ‖·‖, b_1d = b_2d × b_3d (eq. 12 ff.);
- e_R = ½ vee(R_dᵀ R − Rᵀ R_d), e_Ω = Ω (the desired body rate's feed-forward, Ω_d and its
  derivative, left out: the references are slow next to the attitude loop);
- the moment M = J (−k_R e_R − k_Ω e_Ω) + Ω × J Ω, with the nominal inertia J (gains per unit
  inertia, so that one set suits every axis);
- f and M mixed to the four motors through the inverse of the torque equations, saturated with
  attitude first (agilequad.dynamics.rate_control.mix_wrench, the rate loop's own mixer).

The flip is the rate-mode sequence of agilequad.control.flip, its body rates tracked with
M = J k_Ω (ω_sp − Ω) + Ω × J Ω; after the spin this controller recovers on SO(3), which
holds for any attitude error short of a half turn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agilequad.control.base import Controller, attitude_error, desired_rotation, gain, limit_tilt, read_state
from agilequad.control.references import ReferenceGains
from agilequad.dynamics.rate_control import mix_wrenches, pack_controller


@dataclass(frozen=True)
class GeometricGains(ReferenceGains):
    k_x: float = gain(4.0, "N/m per kg of mass: position")
    k_v: float = gain(3.5, "N s/m per kg: velocity")
    k_i: float = gain(2.0, "N/(m s) per kg: position error integral")
    integral_limit: float = gain(1.0, "m s, each axis of the integral")
    integral_radius_m: float = gain(0.5, "m, the integral sums only this near the reference")
    k_R: float = gain(144.0, "1/s^2: attitude, per unit inertia")
    k_omega: float = gain(21.0, "1/s: body rate, per unit inertia")
    max_tilt_deg: float = gain(45.0, "deg, the thrust vector's tilt at most (for saturation's sake)")
    flip_rate: float = gain(15.0, "rad/s, the spin's body-rate setpoint")


TASK_GAINS = {
    "slalom": {"max_tilt_deg": 55.0, "k_x": 8.0, "k_v": 5.0},
    "hover": {"k_x": 8.0, "k_v": 5.0, "k_i": 6.0},
    "track": {"k_x": 12.0, "k_v": 7.0},
}


def thrust_and_moment(force, R, R_d, omega, J, k_R, k_omega, max_error: float | None = None) -> np.ndarray:
    """The wrench (N, 4), collective f = F · R e_3 and moment M = J (−k_R e_R − k_Ω Ω) + Ω × J Ω,
    for thrust vectors ``force`` (N, 3), attitudes ``R`` towards ``R_d`` (N, 3, 3), body rates
    ``omega`` and inertias ``J`` (N, 3) or (3,); the gains per unit inertia, scalars or (N, 1).
    ``max_error``: e_R scaled down to this norm at most (a large error asks no more torque than
    this one does)."""
    wrench = np.empty((len(force), 4))
    wrench[:, 0] = np.einsum("ni,ni->n", force, R[:, :, 2])
    e_R = attitude_error(R, R_d)
    if max_error is not None:
        norm = np.linalg.norm(e_R, axis=1, keepdims=True)
        e_R *= np.minimum(1.0, max_error / np.maximum(norm, 1e-12))
    wrench[:, 1:] = J * (-k_R * e_R - k_omega * omega) + np.cross(omega, J * omega)
    return wrench


class Geometric(Controller):
    name = "geometric"
    summary = "SE(3) geometric tracking controller (Lee, Leok, McClamroch 2010), per-motor thrusts at 100 Hz"

    @classmethod
    def default_gains(cls, task: str) -> GeometricGains:
        return GeometricGains(**TASK_GAINS.get(task, {}))

    @classmethod
    def env_kwargs(cls, task: str) -> dict:
        out = {"control_rate_hz": 100}
        return {**out, "recover": True} if task == "flip" else out

    def __init__(self, sim, task: str, gains: GeometricGains) -> None:
        super().__init__(sim, task, gains)
        self.J = np.array([self.params.ixx, self.params.iyy, self.params.izz])
        self.controls = np.tile(pack_controller(self.params), (sim.n, 1))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        g = self.gains
        m, grav = self.params.mass_kg, self.params.gravity_mps2
        x, v, R, omega = read_state(self.task, obs, self.pitch)
        x_d, v_d, a_d = self.reference.at(self.steps * self.dt)
        self.steps += 1
        e_x = x - x_d
        phase = None if self.flip is None else self.flip.phases(obs)
        self.sum_integral(e_x, np.linalg.norm(e_x, axis=1), phase)
        force = m * (-g.k_x * e_x - g.k_v * (v - v_d) - g.k_i * self.integral + a_d + np.array([0.0, 0.0, grav]))
        limit_tilt(force, g.max_tilt_deg, 0.1 * m * grav)
        wrench = thrust_and_moment(force, R, desired_rotation(force, self.yaw), omega, self.J, g.k_R, g.k_omega)
        if phase is not None:
            self._fly_flip(phase, R, omega, wrench)
        thrusts = np.empty((len(obs), 4))
        mix_wrenches(wrench, self.controls[: len(obs)], thrusts)
        return thrusts

    def _fly_flip(self, phase, R, omega, wrench) -> None:
        """Climb level, then spin: the sequence's phases override the tracking controller."""
        seq, g = self.flip, self.gains
        e_R = attitude_error(R, self.level[: len(R)])
        hold = self.J * (-g.k_R * e_R - g.k_omega * omega) + np.cross(omega, self.J * omega)
        climb = phase.climbing
        wrench[climb, 0] = seq.climb_g * seq.mass * seq.g
        wrench[climb, 1:] = hold[climb]
        spin = phase.spinning
        target = np.zeros((spin.sum(), 3))
        target[:, seq.axis] = seq.sign * g.flip_rate
        w = omega[spin]
        wrench[spin, 0] = phase.spin_collective[spin]
        wrench[spin, 1:] = self.J * g.k_omega * (target - w) + np.cross(w, self.J * w)
