"""Teachers: controllers whose flights a policy imitates before PPO (a profile's ``pretrain``).

A teacher reads the raw observation (docs/conventions.md) and returns actions in the env's units.

- ``ctbr-flip``, scripted: reads the task's layout (entries after it, action or observation
  history, are ignored) and knows the *nominal* vehicle only, as a pilot does.
- ``pilot``, privileged: a trained pilot that was shown the airframe (``airframe_observation``),
  flying the student's env with the airframe's features put into its observation. The student
  sees only its history and learns to infer what the teacher was told (teacher-student
  distillation, as RAPTOR's foundation policy was made).

Teachers are a starting point for training, not bundled pilots: what ships is the policy made of
their demonstrations.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from agilequad.control.flip import FlipSequence
from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES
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


class PilotTeacher:
    """A pilot trained with ``airframe_observation`` (``path``: its model zip) flying a student
    env that has the same options but that one: each step the airframe's features of this episode
    are put where the teacher's observation has them, before the dial's entry."""

    def __init__(self, sim, path: str) -> None:
        from agilequad.evaluation.pilot import load_pilot  # the evaluation layer loads model files

        self.pilot = load_pilot(path)
        self.sim = sim
        told = self.pilot.env_kwargs.get("airframe_observation", False)
        if not told or sim.airframe_observation:
            raise ConfigError(
                f"teacher {path}: a pilot trained with airframe_observation teaches a student env without it"
            )
        if self.pilot.obs_dim != sim.obs_dim + N_AIRFRAME_FEATURES or self.pilot.action_mode != sim.action_mode:
            raise ConfigError(
                f"teacher {path}: its observation ({self.pilot.obs_dim}) and action mode ({self.pilot.action_mode}) "
                f"do not fit the student env's ({sim.obs_dim} + {N_AIRFRAME_FEATURES} airframe features, "
                f"{sim.action_mode}); give the student the teacher's env options but airframe_observation"
            )

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        sim = self.sim
        cut = sim._past_end
        told = np.concatenate([obs[:, :cut], sim._airframe_features(sim._all[: len(obs)]), obs[:, cut:]], axis=1)
        return self.pilot(told)


TEACHERS: dict[str, type] = {"ctbr-flip": CtbrFlip, "pilot": PilotTeacher}
"""Teachers by name, as a profile's ``pretrain: {teacher: NAME}`` gives them."""


def make_teacher(name: str, sim, **kwargs) -> Teacher:
    """The teacher ``name`` for the batch ``sim`` (a :class:`~agilequad.envs.core.QuadBatch`)."""
    if name not in TEACHERS:
        raise ConfigError(f"unknown teacher {name!r}; choose one of {', '.join(TEACHERS)}")
    try:
        return TEACHERS[name](sim, **kwargs)
    except TypeError as exc:
        raise ConfigError(f"teacher {name!r}: {exc}") from None


__all__ = ["TEACHERS", "CtbrFlip", "PilotTeacher", "Teacher", "make_teacher"]
