"""Native batched Gymnasium ``VectorEnv`` over the shared simulation, with masked autoreset."""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from agilequad.envs.core import OBS_BOUND
from agilequad.envs.factory import make_batch


class QuadRotorVectorEnv(VectorEnv):
    """N drones as one Gymnasium vector env. Autoreset is same-step: a drone that ends an
    episode is reset at once; its last observation is in ``info["final_obs"]`` (mask
    ``info["_final_obs"]``) and its task metrics in ``info["episode_metrics"]``.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, task: str, num_envs: int = 1, **kwargs: Any) -> None:
        self.sim = make_batch(task, num_envs, **kwargs)
        self.task = self.sim.task
        self.num_envs = self.sim.n
        self.single_observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (self.task.obs_dim,), np.float32)
        self.single_action_space = gym.spaces.Box(0.0, np.float32(self.sim.max_thrust), (4,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        super().reset(seed=seed if isinstance(seed, int) else None)
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"need {self.num_envs} seeds, got {len(seeds)}")
            self.sim.seed(seeds)
        mask = None if options is None else options.get("reset_mask")
        idx = None if mask is None else np.flatnonzero(mask)
        self.sim.reset(idx)
        return self.sim.obs.astype(np.float32), {}

    def step(self, actions):
        sim = self.sim
        sim.step(actions)
        terminated = sim.terminated.copy()
        truncated = sim.truncated.copy()
        task = self.task
        info: dict[str, Any] = {
            "reward_terms": {n: sim.terms[:, j].copy() for n, j in zip(task.active_terms, task.active_columns)},
            "is_success": sim.success.copy(),
        }
        done = terminated | truncated
        reward = sim.reward.astype(np.float32)
        if done.any():
            idx = np.flatnonzero(done)
            final_obs = np.zeros_like(sim.obs, dtype=np.float32)
            final_obs[idx] = sim.obs[idx]
            info["final_obs"] = final_obs
            info["_final_obs"] = done
            info["episode_metrics"] = {
                m: np.where(done, sim.task_state[:, j], np.nan)
                for m, j in zip(self.task.metric_names, self.task.metric_idx)
            }
            sim.reset(idx)
        return sim.obs.astype(np.float32), reward, terminated, truncated, info


def _vector_entry(task: str, num_envs: int = 1, **kwargs: Any) -> QuadRotorVectorEnv:
    return QuadRotorVectorEnv(task, num_envs, **kwargs)


make_flip_vector = partial(_vector_entry, "flip")
make_dive_vector = partial(_vector_entry, "dive")
make_slalom_vector = partial(_vector_entry, "slalom")
