"""Scripted teachers: hand-written controllers whose flights a policy imitates before PPO.

A teacher reads the raw observation (the task's layout in docs/conventions.md; entries after it,
action or observation history, are ignored) and returns actions in the env's units. It knows
the *nominal* vehicle only, as a pilot does, not the episode's randomised draw. Teachers are a
starting point for training (``pretrain`` in a profile), not bundled pilots: what ships is the
policy PPO makes of their demonstrations.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from agilequad.errors import ConfigError

Teacher = Callable[[np.ndarray], np.ndarray]
"""Raw observations (N, obs_dim) to actions (N, 4) in env units."""


class CtbrFlip:
    """A flip flown through the ``ctbr`` action mode: climb, spin, level out.

    1. **Climb** level at ``climb_g`` x weight until the drone rises at ``climb_mps``.
    2. **Spin** at the full rate setpoint about the flip axis, in the flip's direction, with a
       collective of (``spin_g`` + k ``pump_g`` max(0, cos angle)) x weight: thrust while the
       thrust axis points up, little while it points down (over a turn, max(0, cos) cos averages
       1/4, so ``pump_g`` 4 holds the weight). k = clip(1 + ``spin_kz`` (z_target - z) -
       ``spin_kv`` v_z, 0, 2) is the spin's altitude feedback. The rate loop keeps its attitude
       torque first, so while the spin is still speeding up the collective is what is left.
    3. **Recover** ``lead_rad`` before the goal: a proportional attitude loop to level
       (``attitude_gain`` 1/s on roll and pitch, 2 1/s on yaw) and a PD altitude loop to the
       target altitude, the collective divided by the tilt's cosine.

    Flies the roll (``axis="roll"``, observed Z-Y-X angles) and the pitch flip (Z-X-Y), either
    direction, one or two turns. Observation entries used: position z [2], velocity v_z [5],
    the three angles [6:9], and φ_cum [16].
    """

    # climb_mps, lead_rad, pump_g, spin_kz, spin_kv by number of turns: two turns need more height,
    # more thrust while upright and the spin's altitude feedback (tuned on the nominal vehicle, mass
    # ±15 %, 30 ms lag, 20 ms latency, wind and the combined test).
    PER_TURNS = {1: (1.0, 1.0, 1.0, 0.0, 0.0), 2: (1.25, 1.6, 4.0, 1.0, 0.5)}

    def __init__(self, sim, climb_mps: float | None = None, lead_rad: float | None = None, pump_g: float | None = None,
                 climb_g: float = 2.8, spin_g: float = 0.3, attitude_gain: float = 8.0,
                 spin_kz: float | None = None, spin_kv: float | None = None) -> None:  # fmt: skip
        if not sim.ctbr:
            raise ConfigError("the ctbr flip teacher flies the ctbr action mode; set env_kwargs action_mode: ctbr")
        opts = sim.task.options
        given = (climb_mps, lead_rad, pump_g, spin_kz, spin_kv)
        climb_mps, lead_rad, pump_g, spin_kz, spin_kv = (
            default if value is None else value for value, default in zip(given, self.PER_TURNS[opts.turns])
        )
        self.spin = 0 if opts.axis == "roll" else 1  # which observed angle (and rate) turns
        self.sign = float(opts.direction)
        self.goal = 2.0 * math.pi * opts.turns
        self.target_z = opts.target_altitude_m
        self.mass, self.g = sim.params.mass_kg, sim.params.gravity_mps2
        self.rate = sim.ctbr_max_rates[self.spin]
        self.max_collective = 4.0 * sim.max_thrust
        self.climb_mps, self.lead, self.pump = climb_mps, lead_rad, pump_g
        self.climb_g, self.spin_g, self.k_att = climb_g, spin_g, attitude_gain
        self.spin_kz, self.spin_kv = spin_kz, spin_kv

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        z, vz = obs[:, 2], obs[:, 5]
        angles = obs[:, 6:9]
        turned = self.sign * obs[:, 16]
        weight = self.mass * self.g
        spin_angle = angles[:, self.spin]
        climbing = (turned < 0.3) & (vz < self.climb_mps)
        spinning = ~climbing & (turned < self.goal - self.lead)

        # Level hold: drive each observed angle to zero (mod 2 pi), small-angle rates.
        error = -np.angle(np.exp(1j * angles))
        rates = np.empty((len(obs), 3))
        rates[:, 0:2] = self.k_att * error[:, 0:2]
        rates[:, 2] = 2.0 * error[:, 2]
        rates[spinning, self.spin] = self.sign * self.rate

        tilt_cos = np.cos(angles[:, 0]) * np.cos(angles[:, 1])
        hold = self.mass * (self.g + 6.0 * (self.target_z - z) - 4.0 * vz) / np.maximum(tilt_cos, 0.3)
        pump = self.pump * np.clip(1.0 + self.spin_kz * (self.target_z - z) - self.spin_kv * vz, 0.0, 2.0)
        spin_collective = weight * (self.spin_g + pump * np.maximum(np.cos(spin_angle), 0.0))
        collective = np.where(climbing, self.climb_g * weight, np.where(spinning, spin_collective, hold))
        out = np.empty((len(obs), 4))
        out[:, 0] = np.clip(collective, 0.0, self.max_collective)
        out[:, 1:] = rates
        return out


TEACHERS: dict[str, type] = {"ctbr-flip": CtbrFlip}
"""Teachers by name, as a profile's ``pretrain: {teacher: NAME}`` gives them."""


def make_teacher(name: str, sim, **kwargs) -> Teacher:
    """The teacher ``name`` for the batch ``sim`` (a :class:`~agilequad.envs.core.QuadBatch`)."""
    if name not in TEACHERS:
        raise ConfigError(f"unknown teacher {name!r}; choose one of {', '.join(TEACHERS)}")
    try:
        return TEACHERS[name](sim, **kwargs)
    except TypeError as exc:
        raise ConfigError(f"teacher {name!r}: {exc}") from None


__all__ = ["TEACHERS", "CtbrFlip", "Teacher", "make_teacher"]
