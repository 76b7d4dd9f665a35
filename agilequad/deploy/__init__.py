"""A pilot without torch: numpy only, from an ``.npz`` written by ``agilequad export --format npz``.

    from agilequad.deploy import NumpyPilot
    pilot = NumpyPilot.load("dive.npz")
    thrusts = pilot(observations)          # (N, obs_dim) raw observations -> (N, 4) newtons (or ctbr)

Importing this module imports neither torch nor stable_baselines3 (tested in a fresh interpreter).
The computation is the package pilot's: normalise the observation with the stored statistics and
clip, an MLP with tanh activations, a tanh on the mean, then the affine map [-1, 1] -> [low, high]
of the env's actions (motor thrusts in newtons, or collective thrust and body rates for a ctbr pilot).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["NumpyPilot"]


class NumpyPilot:
    """Deterministic policy from exported weights, computed in float64 as the package pilot is
    (the raw observation taken as float32, the result returned as float32)."""

    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self.obs_mean = np.asarray(arrays["obs_mean"], np.float64)
        self.obs_std = np.asarray(arrays["obs_std"], np.float64)
        self.clip_obs = np.float64(arrays["clip_obs"])
        if "action_low" in arrays:
            self.action_low = np.asarray(arrays["action_low"], np.float64)
            self.action_scale = np.asarray(arrays["action_scale"], np.float64)
        else:  # files of the first export version: per-motor thrusts in [0, max_thrust_n]
            self.action_low = np.zeros(4)
            self.action_scale = np.full(4, 0.5 * float(arrays["max_thrust_n"]))
        n_layers = int(arrays["n_layers"])
        self.weights = [np.asarray(arrays[f"w{k}"], np.float64) for k in range(n_layers)]
        self.biases = [np.asarray(arrays[f"b{k}"], np.float64) for k in range(n_layers)]
        self.meta = json.loads(str(arrays["meta"])) if "meta" in arrays else {}
        self.obs_dim = self.obs_mean.shape[0]

    @classmethod
    def load(cls, path: str | Path) -> NumpyPilot:
        with np.load(path, allow_pickle=False) as data:
            return cls({k: data[k] for k in data.files})

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Actions (N, 4) for raw observations (N, obs_dim): thrusts in newtons, action order
        [F_FR, F_RL, F_FL, F_RR], or for a ctbr pilot [collective N, p, q, r rad/s]."""
        x = np.asarray(obs, np.float32)
        if x.ndim != 2 or x.shape[1] != self.obs_dim:
            raise ValueError(f"observations must have shape (N, {self.obs_dim}), got {x.shape}")
        x = np.clip((x - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs)
        for w, b in zip(self.weights, self.biases):
            x = np.tanh(x @ w.T + b)  # hidden layers and the bounded mean all end in tanh
        return ((np.clip(x, -1.0, 1.0) + 1.0) * self.action_scale + self.action_low).astype(np.float32)
