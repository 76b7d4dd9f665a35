"""Env views over the one batched simulation: single Gymnasium env, Gymnasium VectorEnv, SB3 VecEnv.

The SB3 VecEnv (:mod:`agilequad.envs.sb3`) imports stable_baselines3 and is loaded on first use.
"""

from agilequad.envs.actions import (
    action_to_normalised,
    newtons_to_normalised,
    normalised_to_action,
    normalised_to_newtons,
)
from agilequad.envs.core import QuadBatch
from agilequad.envs.factory import make_batch
from agilequad.envs.options import ACTION_MODES, DEFAULT_INTEGRATOR, DEFAULT_SUBSTEPS, DT_S, SimOptions
from agilequad.envs.registration import register_envs
from agilequad.envs.single import QuadRotor, QuadRotorDive, QuadRotorFlip, QuadRotorSlalom
from agilequad.envs.vector import QuadRotorVectorEnv

__all__ = [
    "ACTION_MODES",
    "action_to_normalised",
    "normalised_to_action",
    "DEFAULT_INTEGRATOR",
    "DEFAULT_SUBSTEPS",
    "DT_S",
    "QuadBatch",
    "QuadRotor",
    "QuadRotorDive",
    "QuadRotorFlip",
    "QuadRotorSB3VecEnv",
    "QuadRotorSlalom",
    "QuadRotorVectorEnv",
    "SimOptions",
    "make_batch",
    "newtons_to_normalised",
    "normalised_to_newtons",
    "register_envs",
]


def __getattr__(name: str):
    if name == "QuadRotorSB3VecEnv":  # pulls in stable_baselines3 (and torch): only when asked for
        from agilequad.envs.sb3 import QuadRotorSB3VecEnv

        return QuadRotorSB3VecEnv
    raise AttributeError(f"module 'agilequad.envs' has no attribute {name!r}")
