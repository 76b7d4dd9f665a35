"""Stable-Baselines3 ``VecEnv`` over the shared batched simulation.

Actions are rescaled from [-1, 1] to [0, 3 F_hover] newtons (SB3 expects a symmetric,
normalised Box). Ended episodes carry ``terminal_observation`` and ``TimeLimit.truncated`` so
PPO bootstraps on time-outs and not on crashes.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from agilequad.envs.core import OBS_BOUND
from agilequad.envs.factory import make_batch


class QuadRotorSB3VecEnv(VecEnv):
    """``num_envs`` drones flying ``task`` as one SB3 VecEnv."""

    def __init__(self, task: str, num_envs: int = 1, normalize_actions: bool = True, **kwargs: Any) -> None:
        self.sim = make_batch(task, num_envs, **kwargs)
        self.task = self.sim.task
        self.render_mode = None
        self.normalize_actions = normalize_actions
        obs_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (self.task.obs_dim,), np.float32)
        if normalize_actions:
            act_space = gym.spaces.Box(-1.0, 1.0, (4,), np.float32)
        else:
            act_space = gym.spaces.Box(0.0, np.float32(self.sim.max_thrust), (4,), np.float32)
        super().__init__(self.sim.n, obs_space, act_space)
        self._actions = None
        self._started = False

    def to_thrusts(self, actions: np.ndarray) -> np.ndarray:
        """Newtons (N, 4) from this env's action units."""
        a = np.asarray(actions, dtype=np.float64)
        if self.normalize_actions:
            return (a + 1.0) * (0.5 * self.sim.max_thrust)
        return a

    def reset(self):
        self.sim.seed(self._seeds)
        self._reset_seeds()
        self._reset_options()
        self.sim.reset()
        self._started = True
        return self.sim.obs.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        sim = self.sim
        sim.step(self.to_thrusts(self._actions))
        done = sim.terminated | sim.truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if done.any():
            idx = np.flatnonzero(done)
            for i in idx:
                infos[i] = {
                    "terminal_observation": sim.obs[i].astype(np.float32),
                    "TimeLimit.truncated": bool(sim.truncated[i]),
                    "is_success": bool(sim.success[i]),
                    "episode_metrics": sim.episode_metrics(i),
                }
            sim.reset(idx)
        return sim.obs.astype(np.float32), sim.reward.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self, method_name)(*args, **kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int):
            return [indices]
        return list(indices)
