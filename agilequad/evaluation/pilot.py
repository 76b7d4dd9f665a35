"""A trained pilot: a saved policy (PPO, SAC or TD3) that maps raw observations to the env's actions (thrusts in
newtons, or collective thrust and body rates in the ctbr action mode)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.envs.actions import ACTION_MAPPING, action_to_normalised, normalised_to_action
from agilequad.envs.options import DEFAULT_ACTION_MODE
from agilequad.models.files import ModelFileError, build_policy, open_archive, read_box
from agilequad.pilots import bundled_names, pilot_path

CLIP_MAPPING = "clip"
"""Name recorded in model files whose policy acts in the env's own units (a model trained by plain
SB3 on the env's action box): the env's action is the policy's, clipped to ``low``..``high``, as
SB3's ``predict`` does."""

DIAL_DEFAULT = 0.0
"""The setting a dial pilot flies at unless told otherwise: the safe end (docs/agility.md)."""


def action_bounds(meta: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The (low, high) bounds (4,) of a model's actions: what its normalised actions are mapped
    to (a = -1, a = +1), or for the ``clip`` mapping the box its actions are clipped to."""
    mapping = meta.get("action_mapping")
    if mapping is not None:
        if mapping.get("kind") not in (ACTION_MAPPING, CLIP_MAPPING):
            raise ModelFileError(f"unknown action mapping {mapping!r} in model file")
        if "low" in mapping:
            return np.asarray(mapping["low"], np.float64), np.asarray(mapping["high"], np.float64)
        max_thrust = float(mapping["max_thrust_n"])
    else:  # models written before the mapping was recorded: the nominal vehicle of their env options
        max_thrust = VehicleParams.coerce(meta.get("env_kwargs", {}).get("params")).max_thrust_n
    return np.zeros(4), np.full(4, max_thrust)


TRAINING_AIDS = frozenset({"dial_narrows_realism"})
"""Env options a pilot was trained with that its evaluations do not fly: it meets the realism it is given whole."""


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
        self.env_kwargs = {k: v for k, v in meta.get("env_kwargs", {}).items() if k not in TRAINING_AIDS}
        self.dial = "aggressiveness" in self.env_kwargs
        """True for a dial pilot (trained with the speed-safety dial as its last observation entry)."""
        if self.dial and not isinstance(self.env_kwargs["aggressiveness"], (int, float)):
            self.env_kwargs["aggressiveness"] = DIAL_DEFAULT  # trained on a spread of settings: fly the safe end
        self.obs_dim = int(meta["obs_dim"])
        self.action_low, self.action_high = action_bounds(meta)
        self.clips = (meta.get("action_mapping") or {}).get("kind") == CLIP_MAPPING
        """True for a policy that acts in the env's units (its actions are clipped, not mapped)."""
        self.action_mode = self.env_kwargs.get("action_mode", DEFAULT_ACTION_MODE)
        policy.agilequad_managed = True  # normalisation and action mapping are added here
        self._net = None  # float64 copy of the policy, made on first use
        self._norm = None
        if obs_norm is not None and obs_norm.get("norm_obs", True):
            mean = np.asarray(obs_norm["obs_rms"]["mean"], np.float64)
            std = np.sqrt(np.asarray(obs_norm["obs_rms"]["var"], np.float64) + obs_norm["epsilon"])
            self._norm = (mean, std, float(obs_norm["clip_obs"]))

    @classmethod
    def load(cls, path: str | Path, expect_task: str | None = None) -> Pilot:
        """The pilot of a model zip, read without unpickling anything (docs/reliability.md, "Security")."""
        from gymnasium import spaces

        archive = open_archive(path)
        meta = archive.meta
        if expect_task is not None and meta.get("task") != expect_task:
            raise ModelFileError(
                f"{path} was trained for task {meta.get('task')!r}, not {expect_task!r}; pass a {expect_task} model"
            )
        obs_dim = int(meta["obs_dim"])
        saved_obs, saved_act = read_box(archive, "observation_space"), read_box(archive, "action_space")
        obs_shape = saved_obs["shape"] if saved_obs else (obs_dim,)
        act_shape = saved_act["shape"] if saved_act else (4,)
        if obs_shape != (obs_dim,) or act_shape != (4,):
            raise ModelFileError(
                f"{path} has observation shape {obs_shape} and action shape {act_shape}, "
                f"which do not match the {meta['task']} env"
            )
        observation_space = spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        policy = build_policy(archive, observation_space, spaces.Box(-1.0, 1.0, (4,), np.float32))
        return cls(policy, meta, meta.get("normalisation"))

    def normalise(self, obs: np.ndarray) -> np.ndarray:
        """The network's input (N, obs_dim), float64, from raw observations."""
        obs = np.asarray(obs, np.float64)
        if self._norm is None:
            return obs
        mean, std, clip = self._norm
        return np.clip((obs - mean) / std, -clip, clip)

    def actions(self, obs: np.ndarray) -> np.ndarray:
        """The policy's deterministic normalised actions (N, 4) in [-1, 1]."""
        if self.clips:
            return action_to_normalised(self(obs), self.action_low, self.action_high)
        return np.clip(self._mean(obs), -1.0, 1.0)

    def _mean(self, obs: np.ndarray) -> np.ndarray:
        """The policy's Gaussian mean (N, 4): what SB3's deterministic predict returns, unclipped."""
        import torch  # a Pilot holds a torch policy already; `agilequad --help` must not import torch

        if self._net is None:
            # Right after an update, SB3 keeps the last minibatch's action distribution (and with
            # gSDE its exploration matrices), whose tensors are in a graph and cannot be
            # deep-copied; the deterministic copy needs none of them.
            acting = getattr(self.policy, "actor", self.policy)  # SAC's and TD3's actor; PPO's whole policy
            dist = getattr(getattr(acting, "action_dist", None), "__dict__", {})
            skip = {
                id(v): None
                for v in dist.values()
                if isinstance(v, torch.distributions.Distribution) or (torch.is_tensor(v) and not v.is_leaf)
            }
            self._net = copy.deepcopy(acting, memo=skip).double()
            self._net.set_training_mode(False)
        net = self._net
        x = torch.as_tensor(self.normalise(np.asarray(obs, np.float32)))
        with torch.no_grad():  # what SB3's deterministic predict returns (its layers, not its float32 preprocessing)
            if hasattr(net, "mlp_extractor"):  # PPO's Gaussian mean
                mean = net.action_net(net.mlp_extractor.forward_actor(net.pi_features_extractor(x)))
            elif hasattr(net, "latent_pi"):  # SAC's squashed Gaussian: its tanh'd mean
                mean = torch.tanh(net.mu(net.latent_pi(net.features_extractor(x))))
            else:  # TD3's actor, tanh its last layer
                mean = net.mu(net.features_extractor(x))
        return mean.numpy().reshape(-1, 4)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The env's actions (N, 4) for raw observations (N, obs_dim)."""
        if self.clips:
            return np.clip(self._mean(obs), self.action_low, self.action_high)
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
