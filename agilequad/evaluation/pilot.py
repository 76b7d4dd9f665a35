"""A trained pilot: a saved PPO policy that maps raw observations to the env's actions (thrusts in
newtons, or collective thrust and body rates in the ctbr action mode)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.envs.actions import ACTION_MAPPING, normalised_to_action
from agilequad.models.files import ModelFileError, load_model
from agilequad.pilots import bundled_names, pilot_path


def action_bounds(meta: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The (low, high) bounds (4,) a model's normalised actions are mapped to (a = -1, a = +1)."""
    mapping = meta.get("action_mapping")
    if mapping is not None:
        if mapping.get("kind") != ACTION_MAPPING:
            raise ModelFileError(f"unknown action mapping {mapping!r} in model file")
        if "low" in mapping:
            return np.asarray(mapping["low"], np.float64), np.asarray(mapping["high"], np.float64)
        max_thrust = float(mapping["max_thrust_n"])
    else:  # models written before the mapping was recorded: the nominal vehicle of their env options
        max_thrust = VehicleParams.coerce(meta.get("env_kwargs", {}).get("params")).max_thrust_n
    return np.zeros(4), np.full(4, max_thrust)


class Pilot:
    """Deterministic policy of a saved model, with its observation normalisation and action mapping.

    ``pilot(obs)`` takes raw observations (N, obs_dim) as the env gives them and returns the env's
    actions (N, 4): thrusts in newtons, or in the ctbr action mode collective thrust (N) and body
    rates (rad/s); ``pilot.env_kwargs`` are the env options it was trained with.

    The raw observation is taken as float32 (what the policy saw in training); normalisation and
    network run in float64 on a copy of the trained float32 weights, so the result is the
    network's exact value, the reference every export is checked against (a steep network turns
    float32 rounding alone into tens of micronewtons).
    """

    def __init__(self, policy, meta: dict[str, Any], obs_norm: dict[str, Any] | None = None) -> None:
        self.policy = policy
        self.meta = meta
        self.task = meta["task"]
        self.env_kwargs = dict(meta.get("env_kwargs", {}))
        self.obs_dim = int(meta["obs_dim"])
        self.action_low, self.action_high = action_bounds(meta)
        self.action_mode = self.env_kwargs.get("action_mode", "thrust")
        policy.agilequad_managed = True  # normalisation and action mapping are added here
        self._net = None  # float64 copy of the policy, made on first use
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
        """The network's input (N, obs_dim), float64, from raw observations."""
        obs = np.asarray(obs, np.float64)
        if self._norm is None:
            return obs
        mean, std, clip = self._norm
        return np.clip((obs - mean) / std, -clip, clip)

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """The policy's deterministic normalised actions (N, 4) in [-1, 1]."""
        import torch  # a Pilot holds a torch policy already; `agilequad --help` must not import torch

        if self._net is None:
            # Right after an update, SB3 keeps the last minibatch's action distribution (and with
            # gSDE its exploration matrices), whose tensors are in a graph and cannot be
            # deep-copied; the deterministic copy needs none of them.
            dist = getattr(getattr(self.policy, "action_dist", None), "__dict__", {})
            skip = {
                id(v): None
                for v in dist.values()
                if isinstance(v, torch.distributions.Distribution) or (torch.is_tensor(v) and not v.is_leaf)
            }
            self._net = copy.deepcopy(self.policy, memo=skip).double()
            self._net.set_training_mode(False)
        net = self._net
        x = torch.as_tensor(self.normalise(np.asarray(obs, np.float32)))
        with torch.no_grad():  # the Gaussian's mean: what SB3's deterministic predict returns
            mean = net.action_net(net.mlp_extractor.forward_actor(net.pi_features_extractor(x)))
        return np.clip(mean.numpy().reshape(-1, 4), -1.0, 1.0)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The env's actions (N, 4) for raw observations (N, obs_dim)."""
        return normalised_to_action(self.actions(obs), self.action_low, self.action_high)


def load_pilot(name_or_path: str | Path) -> Pilot:
    """A pilot to fly: a bundled one by name (``"flip"``, ``"dive"``, ...) or a model zip.

    ``pilot(obs)`` maps raw observations (N, obs_dim), as the env gives them, to the env's actions
    (N, 4) (thrusts in newtons); ``pilot.env_kwargs`` are the env options it was trained for::

        pilot = agilequad.load_pilot("hover")
        env = gym.make("agilequad/Hover-v0", **pilot.env_kwargs)
        obs, _ = env.reset(seed=0)
        obs, reward, terminated, truncated, info = env.step(pilot(obs[None])[0])
    """
    text = str(name_or_path)
    if text in bundled_names():
        return Pilot.load(pilot_path(text))
    path = Path(name_or_path)
    if not path.exists() and path.suffix != ".zip":
        raise ModelFileError(f"no bundled pilot {text!r} (bundled: {', '.join(bundled_names())}) and no file {path}")
    return Pilot.load(path)
