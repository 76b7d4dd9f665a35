"""Stable-Baselines3 ``VecEnv`` over the shared batched simulation.

Actions are normalised to [-1, 1] (SB3 expects a symmetric Box) and mapped to the env's units
(newtons, or collective thrust and body rates in the ctbr mode) by
:func:`agilequad.envs.actions.normalised_to_action`. Ended episodes carry
``terminal_observation`` and ``TimeLimit.truncated`` so PPO bootstraps on time-outs and not on
crashes, and ``episode_reward_terms``: the episode's sum of every active reward term.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from agilequad.envs.actions import action_space, to_sim_actions
from agilequad.envs.core import OBS_BOUND
from agilequad.envs.factory import make_batch


class QuadRotorSB3VecEnv(VecEnv):
    """``num_envs`` drones flying ``task`` as one SB3 VecEnv (keyword arguments as for
    :class:`~agilequad.envs.QuadRotor`). With ``normalize_actions=False`` actions are in the env's
    units (newtons; collective thrust and body rates in the ctbr mode).

    The drones share one simulation, so ``get_attr``, ``set_attr`` and ``env_method`` act on
    the whole batch: they accept ``indices`` that cover every drone and raise otherwise, except
    ``env_method("reset", indices=...)``, which resets just those drones.
    """

    def __init__(self, task: str, num_envs: int = 1, normalize_actions: bool = True, **kwargs: Any) -> None:
        self.sim = make_batch(task, num_envs, **kwargs)
        self.task = self.sim.task
        self.render_mode = None
        self.normalize_actions = normalize_actions
        obs_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (self.sim.obs_dim,), np.float32)
        super().__init__(self.sim.n, obs_space, action_space(self.sim, normalize_actions))
        self._actions = None
        self._term_sums = np.zeros((self.sim.n, len(self.task.active_columns)))

    def to_thrusts(self, actions: np.ndarray) -> np.ndarray:
        """The simulator's actions (N, 4) (newtons, or ctbr) from this env's action units."""
        return to_sim_actions(self.sim, actions, self.normalize_actions)

    def reset(self):
        self.sim.seed(self._seeds)
        self._reset_seeds()
        self._reset_options()
        self.sim.reset()
        self._term_sums[:] = 0.0
        return self.sim.obs.astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        sim = self.sim
        sim.step(self.to_thrusts(self._actions))
        self._term_sums += sim.terms[:, self.task.active_columns]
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
                    "episode_reward_terms": dict(zip(self.task.active_terms, self._term_sums[i].tolist())),
                }
                if sim.divergence[i]:
                    infos[i]["diverged"] = sim.divergence_reason(i)
            self._term_sums[idx] = 0.0
            sim.reset(idx)
        return sim.obs.astype(np.float32), sim.reward.astype(np.float32), done, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        self._require_all(indices, f"set_attr({attr_name!r})")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        idx = self._indices(indices)
        if method_name == "reset":
            self.sim.reset(np.asarray(idx, dtype=np.int64))
            self._term_sums[idx] = 0.0
            return [self.sim.obs[i].astype(np.float32) for i in idx]
        self._require_all(indices, f"env_method({method_name!r})")
        result = getattr(self, method_name)(*args, **kwargs)
        return [result] * len(idx)

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, (int, np.integer)):
            return [int(indices)]
        return [int(i) for i in indices]

    def _require_all(self, indices, what: str) -> None:
        if sorted(set(self._indices(indices))) != list(range(self.num_envs)):
            raise NotImplementedError(
                f"{what} with indices {indices!r}: the {self.num_envs} drones share one simulation, "
                "so this applies to all of them (pass indices=None)"
            )


class BatchVecNormalize(VecNormalize):
    """SB3's ``VecNormalize`` (array observations) with the terminal observations of the episodes
    that ended in a step normalised as one array, not one ``deepcopy`` and clip per drone: the same
    numbers (tests/test_learner.py), what ``agilequad train`` wraps its drones in."""

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self.old_obs, self.old_reward = obs, rewards
        if self.training and self.norm_obs:
            self.obs_rms.update(obs)
        obs = self.normalize_obs(obs)
        if self.training:
            self._update_reward(rewards)
        rewards = self.normalize_reward(rewards)
        ended = [i for i in np.flatnonzero(dones) if "terminal_observation" in infos[i]]
        if ended:
            terminal = self.normalize_obs(np.stack([infos[i]["terminal_observation"] for i in ended]))
            for i, row in zip(ended, terminal):
                infos[i]["terminal_observation"] = row
        self.returns[dones] = 0
        return obs, rewards, dones, infos
