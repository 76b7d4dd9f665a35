"""The RL algorithms ``agilequad train --algo`` runs, and what the trainer and the model files
need to know of each.

- ``ppo``: SB3's PPO (trained as ``agilequad.training.learner.FastPPO``, its update's gradients
  in closed form), the algorithm of every bundled pilot;
- ``sac``: SB3's SAC (Haarnoja et al. 2018), off-policy with a replay buffer;
- ``td3``: SB3's TD3 (Fujimoto et al. 2018), off-policy with Gaussian exploration noise.

Each has its profiles in ``hyperparams/<name>.yml``. A model file records its algorithm in its
``config`` (``"algo"``); files without one are PPO's.

A resumed off-policy run restores its networks, optimizers, entropy coefficient and counters, not
its replay buffer (a million transitions of the hover's 37 observations are some 300 MB, too
much to write atomically every checkpoint): it refills ``learning_starts`` transitions with the
restored policy before it updates again (docs/baselines.md, "Other RL algorithms").
"""

from __future__ import annotations

import copy
import importlib
import inspect
from dataclasses import dataclass
from typing import Any

from agilequad.errors import ConfigError

EXCLUDED_ARGS = {"self", "env", "seed", "device", "tensorboard_log", "verbose", "_init_setup_model"}
"""Constructor arguments the trainer sets itself, never a profile."""


@dataclass(frozen=True)
class Algorithm:
    """One algorithm: the SB3 class it is built as, the optimizers and tensors its checkpoints
    hold, and whether it learns from rollouts."""

    name: str
    loader: str
    """``module:Class`` of the SB3 algorithm (the trainer may build a faster subclass)."""
    on_policy: bool
    optimizers: tuple[str, ...]
    """Attribute paths of the optimizers a checkpoint holds (SB3's entry names)."""
    variables: tuple[str, ...] = ()
    """Tensors besides the networks a checkpoint may hold (SB3's ``pytorch_variables``)."""

    def cls(self) -> type:
        module, name = self.loader.split(":")
        return getattr(importlib.import_module(module), name)

    def keys(self) -> set[str]:
        """The constructor arguments a profile may set (SB3 is imported here, not at module load)."""
        return set(inspect.signature(self.cls().__init__).parameters) - EXCLUDED_ARGS

    def rollout(self, hp: dict[str, Any]) -> int:
        """Env-steps SB3 collects between two chances to stop: a whole rollout of PPO, one
        ``train_freq`` of the off-policy algorithms (in steps of the whole batch)."""
        if self.on_policy:
            return hp["n_envs"] * hp.get("n_steps", 2048)
        freq = hp.get("train_freq", 1)
        steps = freq if isinstance(freq, int) else int(freq[0])
        return hp["n_envs"] * steps

    def kwargs(self, hp: dict[str, Any]) -> dict[str, Any]:
        """The constructor's keyword arguments from a profile's settings: ``policy`` written
        ``module:Class`` is imported, TD3's ``action_noise: {sigma: S}`` becomes SB3's Gaussian
        noise of that standard deviation on each of the four actions."""
        keys = self.keys()
        out = {k: copy.deepcopy(v) for k, v in hp.items() if k in keys}  # SB3 adds to policy_kwargs
        policy = out.get("policy")
        if isinstance(policy, str) and ":" in policy:
            module, name = policy.split(":", 1)
            try:
                out["policy"] = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError):
                raise ConfigError(f"cannot import policy {policy!r}") from None
        if isinstance(out.get("train_freq"), list):
            out["train_freq"] = tuple(out["train_freq"])
        noise = out.get("action_noise")
        if noise is not None:
            out["action_noise"] = gaussian_noise(noise)
        return out


def gaussian_noise(spec: Any):
    """SB3's ``NormalActionNoise`` on the four normalised actions from ``{sigma: S}``."""
    import numpy as np
    from stable_baselines3.common.noise import NormalActionNoise

    if not isinstance(spec, dict) or set(spec) != {"sigma"} or not isinstance(spec["sigma"], (int, float)):
        raise ConfigError(f"action_noise must be {{sigma: S}} (Gaussian noise on the normalised actions), got {spec!r}")
    return NormalActionNoise(np.zeros(4), np.full(4, float(spec["sigma"])))


ALGORITHMS = {
    "ppo": Algorithm("ppo", "stable_baselines3:PPO", True, ("policy.optimizer",)),
    "sac": Algorithm("sac", "stable_baselines3:SAC", False, ("actor.optimizer", "critic.optimizer", "ent_coef_optimizer"),
                     ("log_ent_coef", "ent_coef_tensor")),
    "td3": Algorithm("td3", "stable_baselines3:TD3", False, ("actor.optimizer", "critic.optimizer")),
}  # fmt: skip
"""The algorithms by name."""


def algorithm(name: str) -> Algorithm:
    """The algorithm called ``name``; a clear error for any other."""
    try:
        return ALGORITHMS[name]
    except KeyError:
        raise ConfigError(f"unknown algorithm {name!r}; choose one of {', '.join(ALGORITHMS)}") from None


def algorithm_of(meta: dict[str, Any]) -> Algorithm:
    """The algorithm a model file's metadata says trained it (PPO for files without a config)."""
    return algorithm((meta.get("config") or {}).get("algo", "ppo"))


def attribute(obj: Any, path: str) -> Any:
    """``obj.a.b`` for the path ``"a.b"`` (None where a part is missing or None)."""
    for part in path.split("."):
        obj = getattr(obj, part, None)
        if obj is None:
            return None
    return obj
