"""Gymnasium single-drone envs: the report's ``QuadRotor`` base and its three task classes.

A single env is the batched simulation with N = 1, so it shares every line of dynamics and
task logic with the vector envs.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from agilequad.envs.core import OBS_BOUND
from agilequad.envs.factory import make_batch


class QuadRotor(gym.Env):
    """Quadrotor env; actions are the four thrusts ``[F_FR, F_RL, F_FL, F_RR]`` in newtons.

    Keyword arguments: ``reward_variant`` (``"default"`` or ``"report"``), ``params``
    (:class:`~agilequad.dynamics.VehicleParams`), ``integrator`` (``"rk4"``/``"euler"``),
    ``substeps``, ``max_episode_steps``, ``render_mode`` and task options.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array", "human"], "render_fps": 20}
    task_name: ClassVar[str]

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.sim = make_batch(self.task_name, 1, **kwargs)
        self.task = self.sim.task
        self.render_mode = render_mode
        obs_dim = self.task.obs_dim
        self.observation_space = gym.spaces.Box(-OBS_BOUND, OBS_BOUND, (obs_dim,), np.float32)
        self.action_space = gym.spaces.Box(0.0, np.float32(self.sim.max_thrust), (4,), np.float32)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.sim.dt)}
        self._renderer = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.sim.rngs[0] = self.np_random
        self.sim.reset()
        if self._renderer is not None:
            self._renderer.reset_trail()
        return self.sim.obs[0].astype(np.float32), {}

    def step(self, action):
        sim = self.sim
        sim.step(action)
        terminated = bool(sim.terminated[0])
        truncated = bool(sim.truncated[0])
        info = {"reward_terms": self.task.named_terms(sim.terms[0]), "is_success": bool(sim.success[0])}
        if terminated or truncated:
            info["episode_metrics"] = sim.episode_metrics(0)
        return sim.obs[0].astype(np.float32), float(sim.reward[0]), terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self._renderer is None:
            from agilequad.visualisation.render import SceneRenderer

            self._renderer = SceneRenderer(self.task, gui=self.render_mode == "human")
        frame = self._renderer.draw(self.sim.states[0], self.sim.thrusts[0])
        return frame if self.render_mode == "rgb_array" else None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class QuadRotorFlip(QuadRotor):
    """Roll flip (report §4.1); ``recover=True`` also requires levelling out and holding 2 m."""

    task_name = "flip"


class QuadRotorDive(QuadRotor):
    """Dive from about 20 m to the zone at (0, 0, 1) m (report §4.2)."""

    task_name = "dive"


class QuadRotorSlalom(QuadRotor):
    """Slalom through five gates along world +y (report §4.3)."""

    task_name = "slalom"
