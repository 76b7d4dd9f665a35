"""Scripted teachers: hand-written controllers whose flights a policy imitates before PPO.

A teacher reads the raw observation (the task's layout in docs/conventions.md; entries after it,
action or observation history, are ignored) and returns actions in the env's units. It knows
the *nominal* vehicle only, as a pilot does, not the episode's randomised draw. Teachers are a
starting point for training (``pretrain`` in a profile), not bundled pilots: what ships is the
policy PPO makes of their demonstrations.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from agilequad.control.flip import FlipSequence
from agilequad.errors import ConfigError

Teacher = Callable[[np.ndarray], np.ndarray]
"""Raw observations (N, obs_dim) to actions (N, 4) in env units."""


class CtbrFlip:
    """A flip flown through the ``ctbr`` action mode: the rate-mode flip sequence of
    :mod:`agilequad.control.flip` (climb, spin, level out), recovering with a proportional attitude
    loop to level (``attitude_gain`` 1/s on roll and pitch, 2 1/s on yaw) and a PD altitude loop
    to the target altitude, the collective divided by the tilt's cosine.

    Flies the roll (``axis="roll"``, observed Z-Y-X angles) and the pitch flip (Z-X-Y), either
    direction, one or two turns (the sequence's settings per number of turns were tuned on the
    nominal vehicle, mass ±15 %, 30 ms lag, 20 ms latency, wind and the combined test).
    """

    def __init__(self, sim, climb_mps: float | None = None, lead_rad: float | None = None, pump_g: float | None = None,
                 climb_g: float = 2.8, spin_g: float = 0.3, attitude_gain: float = 8.0,
                 spin_kz: float | None = None, spin_kv: float | None = None) -> None:  # fmt: skip
        if not sim.ctbr:
            raise ConfigError("the ctbr flip teacher flies the ctbr action mode; set env_kwargs action_mode: ctbr")
        self.sequence = FlipSequence(sim, climb_mps, lead_rad, pump_g, climb_g, spin_g, spin_kz, spin_kv)
        self.rate = sim.ctbr_max_rates[self.sequence.axis]
        self.max_collective = 4.0 * sim.max_thrust
        self.k_att = attitude_gain

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        seq = self.sequence
        z, vz = obs[:, 2], obs[:, 5]
        angles = obs[:, 6:9]
        phase = seq.phases(obs)

        # Level hold: drive each observed angle to zero (mod 2 pi), small-angle rates.
        error = -np.angle(np.exp(1j * angles))
        rates = np.empty((len(obs), 3))
        rates[:, 0:2] = self.k_att * error[:, 0:2]
        rates[:, 2] = 2.0 * error[:, 2]
        rates[phase.spinning, seq.axis] = seq.sign * self.rate

        tilt_cos = np.cos(angles[:, 0]) * np.cos(angles[:, 1])
        hold = seq.mass * (seq.g + 6.0 * (seq.target_z - z) - 4.0 * vz) / np.maximum(tilt_cos, 0.3)
        climb = seq.climb_g * (seq.mass * seq.g)
        collective = np.where(phase.climbing, climb, np.where(phase.spinning, phase.spin_collective, hold))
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
