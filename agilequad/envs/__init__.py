"""Env views over the one batched simulation: single Gymnasium env, Gymnasium VectorEnv, SB3 VecEnv."""

from agilequad.envs.core import DEFAULT_INTEGRATOR, DEFAULT_SUBSTEPS, DT_S, QuadBatch
from agilequad.envs.factory import make_batch
from agilequad.envs.single import QuadRotor, QuadRotorDive, QuadRotorFlip, QuadRotorSlalom
from agilequad.envs.vector import QuadRotorVectorEnv

ENV_IDS = {"flip": "agilequad/Flip-v0", "dive": "agilequad/Dive-v0", "slalom": "agilequad/Slalom-v0"}
"""Task name -> registered Gymnasium id."""

__all__ = [
    "DEFAULT_INTEGRATOR",
    "DEFAULT_SUBSTEPS",
    "DT_S",
    "ENV_IDS",
    "QuadBatch",
    "QuadRotor",
    "QuadRotorDive",
    "QuadRotorFlip",
    "QuadRotorSlalom",
    "QuadRotorVectorEnv",
    "make_batch",
]
