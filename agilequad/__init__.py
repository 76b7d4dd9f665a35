"""agilequad: a batched 3D quadrotor simulator and RL pilots for flips, dives, slaloms and hover.

``import agilequad`` registers a Gymnasium id ``agilequad/<Task>-v0`` for every task
(``agilequad.TASKS``). Heavier parts (SB3, torch) load only when used.
"""

from __future__ import annotations

from agilequad.dynamics import VehicleParams
from agilequad.envs import QuadBatch, QuadRotor, QuadRotorVectorEnv, SimOptions, make_batch, register_envs
from agilequad.tasks import TASKS, Gate, env_id
from agilequad.version import __version__

register_envs()

__all__ = [
    "TASKS",
    "Gate",
    "Pilot",
    "QuadBatch",
    "QuadRotor",
    "QuadRotorSB3VecEnv",
    "QuadRotorVectorEnv",
    "SimOptions",
    "VehicleParams",
    "__version__",
    "env_id",
    "load_pilot",
    "make_batch",
]


def __getattr__(name: str):
    if name == "QuadRotorSB3VecEnv":
        from agilequad.envs.sb3 import QuadRotorSB3VecEnv

        return QuadRotorSB3VecEnv
    if name in ("load_pilot", "Pilot"):
        from agilequad.evaluation import pilot

        return getattr(pilot, name)
    raise AttributeError(f"module 'agilequad' has no attribute {name!r}")
