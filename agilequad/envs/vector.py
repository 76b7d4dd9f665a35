"""Native batched Gymnasium ``VectorEnv`` over the shared simulation, with masked autoreset."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from agilequad.envs.actions import action_space, check_flag, to_sim_actions
from agilequad.envs.core import OBS_BOUND
from agilequad.envs.factory import make_batch


class QuadRotorVectorEnv(VectorEnv):
    """N drones as one Gymnasium vector env; actions (N, 4) are thrusts in newtons (in [-1, 1]
    with ``normalize_actions=True``, as for :class:`~agilequad.envs.QuadRotor`).

    Autoreset is *same-step* (Gymnasium's ``AutoresetMode.SAME_STEP``): a drone that ends an
    episode is reset within the same ``step``, whose observation is already the new episode's
    first. Its last observation is in ``info["final_obs"]`` (an object array, ``None`` for drones
    still flying; mask ``info["_final_obs"]``) and its last info in ``info["final_info"]``
    (``is_success`` and ``episode_metrics`` per drone, NaN where a drone did not finish).
    Gymnasium's Sync/AsyncVectorEnv default to *next-step* autoreset instead: there the step after
    the end returns the reset observation. Keyword arguments are those of
    :class:`~agilequad.envs.QuadRotor`.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, task: str, num_envs: int = 1, normalize_actions: bool = False, **kwargs: Any) -> None:
        self.sim = make_batch(task, num_envs, **kwargs)
        self.task = self.sim.task
        self.num_envs = self.sim.n
        self.normalize_actions = check_flag(normalize_actions, "normalize_actions")
        self.single_observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (self.sim.obs_dim,), np.float32)
        self.single_action_space = action_space(self.sim, self.normalize_actions)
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
        sim.step(to_sim_actions(sim, actions, self.normalize_actions))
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
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in idx:
                final_obs[i] = sim.obs[i].astype(np.float32)
            metrics = {
                m: np.where(done, sim.task_state[:, j], np.nan) for m, j in zip(task.metric_names, task.metric_idx)
            }
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"] = {
                "is_success": sim.success & done,
                "_is_success": done.copy(),
                "diverged": sim.divergence > 0,
                "_diverged": done.copy(),
                "episode_metrics": metrics,
                "_episode_metrics": done.copy(),
            }
            info["_final_info"] = done.copy()
            info["episode_metrics"] = metrics
            sim.reset(idx)
        return sim.obs.astype(np.float32), reward, terminated, truncated, info
