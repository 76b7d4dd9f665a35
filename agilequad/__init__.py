"""agilequad: a batched 3D quadrotor simulator and RL pilots for flips, dives and slaloms."""

from __future__ import annotations

import gymnasium as gym

__version__ = "0.1.0"


def _register() -> None:
    for name, cls, task in (
        ("Flip", "QuadRotorFlip", "flip"),
        ("Dive", "QuadRotorDive", "dive"),
        ("Slalom", "QuadRotorSlalom", "slalom"),
    ):
        env_id = f"agilequad/{name}-v0"
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=f"agilequad.envs.single:{cls}",
            vector_entry_point=f"agilequad.envs.vector:make_{task}_vector",
        )


_register()
