"""The cascade controller of the PX4 and Crazyflie stacks: position -> velocity -> attitude ->
body rate -> mixer.

Each step (50 Hz, ``action_mode="ctbr"``), for the task's reference p_d, v_d, a_d
(agilequad.control.references):

1. **position** (P): v_sp = v_d + K_p (p_d − p), horizontal and vertical gains apart;
2. **velocity** (PI): a_sp = a_d + K_v (v_sp − v) + K_i ∫(v_sp − v) dt, the integral summed only
   within ``integral_radius_m`` of the reference (no wind-up on the way there) and clamped;
3. **thrust vector**: F = m (a_sp + g e_z), its tilt limited to ``max_tilt_deg`` by shortening the
   horizontal part (altitude first, as PX4 does); the collective is F projected on the current
   body z axis;
4. **attitude** (P on the quaternion error, PX4's): R_d points body z along F at the start's
   heading; q_e = q⁻¹ q_d and ω_sp = 2 sign(w_e) (K_att, K_att, K_yaw) ∘ vec(q_e);
5. **body rate and mixer**: the env's on-board rate loop at 500 Hz (docs/conventions.md, ctbr),
   as a flight controller's.

The flip is the rate-mode sequence of agilequad.control.flip, then this cascade recovers to the
start's x, y at the target altitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agilequad.control.base import Controller, desired_rotation, gain, limit_tilt, read_state, vee
from agilequad.control.references import ReferenceGains


@dataclass(frozen=True)
class CascadeGains(ReferenceGains):
    kp_xy: float = gain(1.0, "1/s, position -> velocity")
    kp_z: float = gain(1.5, "1/s, height -> vertical velocity")
    kv_xy: float = gain(3.0, "1/s, velocity -> acceleration")
    kv_z: float = gain(4.0, "1/s, vertical velocity -> acceleration")
    ki_v: float = gain(2.0, "1/s^2, velocity error integral")
    integral_limit: float = gain(2.0, "m/s, each axis of the integral")
    integral_radius_m: float = gain(0.5, "m, the integral sums only this near the reference")
    max_tilt_deg: float = gain(40.0, "deg, the thrust vector's tilt at most")
    k_att: float = gain(8.0, "1/s, attitude error -> roll and pitch rate")
    k_yaw: float = gain(3.0, "1/s, heading error -> yaw rate")


TASK_GAINS = {
    "slalom": {"max_tilt_deg": 55.0, "kp_xy": 2.0, "kv_xy": 4.0},
    "dive": {"kp_xy": 1.5},
    "hover": {"kp_xy": 1.5, "kp_z": 2.0},
    "track": {"kp_xy": 2.5, "kp_z": 2.5, "kv_xy": 5.0, "kv_z": 5.0},
}


def attitude_rates(R: np.ndarray, R_d: np.ndarray, k_att: float, k_yaw: float) -> np.ndarray:
    """Body-rate setpoints (N, 3) from the quaternion of R^T R_d, PX4's attitude P loop."""
    E = np.transpose(R, (0, 2, 1)) @ R_d
    w = 0.5 * np.sqrt(np.maximum(1.0 + np.trace(E, axis1=1, axis2=2), 1e-12))
    vec = vee(E - np.transpose(E, (0, 2, 1))) / (4.0 * w[:, None])  # the quaternion's vector part
    gains = np.array([k_att, k_att, k_yaw])
    return 2.0 * gains * vec  # w > 0 here: the shorter way round


class Cascade(Controller):
    name = "cascade"
    summary = "PX4/Crazyflie cascade: position P, velocity PI, attitude P (quaternion), the env's rate loop"

    @classmethod
    def default_gains(cls, task: str) -> CascadeGains:
        return CascadeGains(**TASK_GAINS.get(task, {}))

    @classmethod
    def env_kwargs(cls, task: str) -> dict:
        out = {"action_mode": "ctbr", "control_rate_hz": 50}
        return {**out, "recover": True} if task == "flip" else out

    def __init__(self, sim, task: str, gains: CascadeGains) -> None:
        super().__init__(sim, task, gains)
        self.max_rates = np.asarray(sim.ctbr_max_rates, np.float64)
        self.max_collective = 4.0 * sim.max_thrust

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        g = self.gains
        m, grav = self.params.mass_kg, self.params.gravity_mps2
        p, v, R, _ = read_state(self.task, obs, self.pitch)
        p_d, v_d, a_d = self.reference.at(self.steps * self.dt)
        self.steps += 1
        kp = np.array([g.kp_xy, g.kp_xy, g.kp_z])
        kv = np.array([g.kv_xy, g.kv_xy, g.kv_z])
        error_v = v_d + kp * (p_d - p) - v
        phase = None if self.flip is None else self.flip.phases(obs)
        self.sum_integral(error_v, np.linalg.norm(p_d - p, axis=1), phase)
        force = m * (a_d + kv * error_v + g.ki_v * self.integral + np.array([0.0, 0.0, grav]))
        limit_tilt(force, g.max_tilt_deg, 0.1 * m * grav)
        R_d = desired_rotation(force, self.yaw)
        out = np.empty((len(obs), 4))
        out[:, 0] = np.einsum("ni,ni->n", force, R[:, :, 2])
        out[:, 1:] = attitude_rates(R, R_d, g.k_att, g.k_yaw)
        if phase is not None:
            self._fly_flip(phase, R, out)
        out[:, 0] = np.clip(out[:, 0], 0.0, self.max_collective)
        out[:, 1:] = np.clip(out[:, 1:], -self.max_rates, self.max_rates)
        return out

    def _fly_flip(self, phase, R: np.ndarray, out: np.ndarray) -> None:
        """Climb level, then spin at the full rate: the sequence's phases override the cascade."""
        seq = self.flip
        hold = attitude_rates(R, self.level[: len(R)], self.gains.k_att, self.gains.k_yaw)
        climb = phase.climbing
        out[climb, 0] = seq.climb_g * seq.mass * seq.g
        out[climb, 1:] = hold[climb]
        spin = phase.spinning
        out[spin, 0] = phase.spin_collective[spin]
        out[spin, 1:] = hold[spin]
        out[spin, 1 + seq.axis] = seq.sign * self.max_rates[seq.axis]
