"""Gymnasium ids for every registered task: ``agilequad/<Name>-v0`` with a batched vector entry point."""

from __future__ import annotations

import gymnasium as gym

from agilequad.tasks.registry import TASKS, env_id


def register_envs() -> None:
    """Register (once) a Gymnasium id for each task in the registry."""
    for name in TASKS:
        spec_id = env_id(name)
        if spec_id in gym.registry:
            continue
        gym.register(
            id=spec_id,
            entry_point="agilequad.envs.single:QuadRotor",
            vector_entry_point="agilequad.envs.vector:QuadRotorVectorEnv",
            kwargs={"task": name},
        )
