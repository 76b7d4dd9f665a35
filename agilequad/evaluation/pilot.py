"""A trained pilot: a saved PPO policy that maps observations to thrusts in newtons."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.training.checkpoint import ModelFileError, load_model


class Pilot:
    """Deterministic policy of a saved model, with its observation normalisation."""

    def __init__(self, policy, meta: dict[str, Any], obs_norm: dict[str, Any] | None = None) -> None:
        self.policy = policy
        self.meta = meta
        self.task = meta["task"]
        self.env_kwargs = dict(meta.get("env_kwargs", {}))
        self.obs_dim = int(meta["obs_dim"])
        self.max_thrust = VehicleParams(**self.env_kwargs.get("params", {})).max_thrust_n
        self._norm = None
        if obs_norm is not None and obs_norm.get("norm_obs", True):
            mean = np.asarray(obs_norm["obs_rms"]["mean"], np.float64)
            std = np.sqrt(np.asarray(obs_norm["obs_rms"]["var"], np.float64) + obs_norm["epsilon"])
            self._norm = (mean, std, float(obs_norm["clip_obs"]))

    @classmethod
    def load(cls, path: str | Path, expect_task: str | None = None) -> Pilot:
        model, meta = load_model(path)
        if expect_task is not None and meta.get("task") != expect_task:
            raise ModelFileError(
                f"{path} was trained for task {meta.get('task')!r}, not {expect_task!r}; pass a {expect_task} model"
            )
        space = model.observation_space
        if space.shape != (int(meta["obs_dim"]),) or model.action_space.shape != (4,):
            raise ModelFileError(
                f"{path} has observation shape {space.shape} and action shape {model.action_space.shape}, "
                f"which do not match the {meta['task']} env"
            )
        return cls(model.policy, meta, meta.get("normalisation"))

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        if self._norm is None:
            return obs.astype(np.float32)
        mean, std, clip = self._norm
        return np.clip((obs - mean) / std, -clip, clip).astype(np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Thrusts (N, 4) in newtons for observations (N, obs_dim)."""
        actions, _ = self.policy.predict(self.normalise(np.asarray(obs, np.float32)), deterministic=True)
        actions = np.clip(actions, -1.0, 1.0)
        return (actions.astype(np.float64) + 1.0) * (0.5 * self.max_thrust)
