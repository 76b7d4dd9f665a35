"""The one mapping from a policy's normalised actions to the env's action units.

Policies (SB3's, exported ones) act in the box [-1, 1]^4; the simulator takes per-motor thrusts
in newtons in [0, max_thrust_n] (action mode ``thrust``) or a collective thrust in newtons and
body rates in rad/s within their bounds (action mode ``ctbr``). Either way the map is affine per
component, from ``low`` (a = -1) to ``high`` (a = +1). Training, evaluation, the bundled pilots
and the exports all go through these functions, and a model file records the bounds it was
trained with.
"""

from __future__ import annotations

import numpy as np

ACTION_MAPPING = "normalised"
"""Name recorded in model files for this mapping: a = -1 is ``low``, a = +1 is ``high``."""


def normalised_to_action(actions, low, high) -> np.ndarray:
    """Actions (N, 4) in env units from normalised actions (N, 4) in [-1, 1] (clipped first)."""
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    low = np.asarray(low, dtype=np.float64)
    return (a + 1.0) * (0.5 * (np.asarray(high, dtype=np.float64) - low)) + low


def action_to_normalised(actions, low, high) -> np.ndarray:
    """The inverse: normalised actions from actions in env units."""
    low = np.asarray(low, dtype=np.float64)
    return (np.asarray(actions, dtype=np.float64) - low) / (0.5 * (np.asarray(high, dtype=np.float64) - low)) - 1.0


def normalised_to_newtons(actions, max_thrust_n) -> np.ndarray:
    """Thrusts (N, 4) in newtons from normalised actions in [-1, 1]: the ``thrust`` mode's map."""
    return normalised_to_action(actions, 0.0, max_thrust_n)


def newtons_to_normalised(thrusts, max_thrust_n) -> np.ndarray:
    """The inverse of :func:`normalised_to_newtons`."""
    return action_to_normalised(thrusts, 0.0, max_thrust_n)


def check_flag(value, name: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        from agilequad.errors import OptionError

        raise OptionError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def action_space(sim, normalize_actions: bool):
    """One drone's action space: [-1, 1]^4 with ``normalize_actions``, else the sim's own bounds."""
    import gymnasium as gym

    if normalize_actions:
        return gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
    return gym.spaces.Box(sim.action_low.astype(np.float32), sim.action_high.astype(np.float32), (4,), np.float32)


def to_sim_actions(sim, actions, normalize_actions: bool) -> np.ndarray:
    """The simulator's actions (N, 4) from an env's (normalised ones mapped, others as given)."""
    if normalize_actions:
        return normalised_to_action(actions, sim.action_low, sim.action_high)
    return np.asarray(actions, dtype=np.float64)
