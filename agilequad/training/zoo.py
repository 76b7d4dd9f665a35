"""Our training profiles in rl-baselines3-zoo's own hyperparameter format.

``python -m rl_zoo3.train --algo ppo --env agilequad/Dive-v0 --gym-packages agilequad -conf FILE``
then trains with our settings. Zoo builds its envs one Gymnasium env per drone, so:

- the batched drones become zoo's ``n_envs`` separate envs (same numbers, slower than our
  batch: zoo steps them one by one in a DummyVecEnv);
- the envs take actions in [-1, 1] (``normalize_actions: true`` in ``env_kwargs``: the map
  ``agilequad.envs.normalised_to_action`` of docs/conventions.md), which the bounded-mean policy needs;
- the policy is told it runs inside zoo's normalised env (``policy_kwargs: {plain_load_warning:
  false}``), so that ``rl_zoo3.enjoy`` prints no warning meant for a model loaded without its
  normalisation;
- the realism, reward variant and task options of the profile's *last* stage go to ``env_kwargs``.
  A curriculum (the flip's roll stage, the slalom's ideal-vehicle stages) has no zoo equivalent and
  is dropped, with a comment saying so: from scratch such a task's last stage alone may not learn
  (docs/notebook/results.md).
"""

from __future__ import annotations

from typing import Any

import yaml

from agilequad.errors import ConfigError
from agilequad.tasks.registry import env_id
from agilequad.training.config import algorithm_keys, load_profile, stages


def zoo_entry(task: str, profile: str = "default") -> tuple[dict[str, Any], list[str]]:
    """Zoo's hyperparameters for ``task`` under ``profile``, and notes on what did not carry over."""
    hp = load_profile(task, profile)
    last = stages(hp)[-1]
    keys = algorithm_keys("ppo")
    entry: dict[str, Any] = {"n_timesteps": int(hp["n_timesteps"]), "n_envs": int(hp.get("n_envs", 1))}
    for key, value in hp.items():
        if key in keys and key != "policy":
            entry[key] = value
    entry["learning_rate"] = last["learning_rate"]
    policy = hp.get("policy", "MlpPolicy")
    entry["policy"] = policy.replace(":", ".")  # zoo imports "module.Class"
    entry["normalize"] = bool(hp.get("normalize", False))
    env_kwargs = dict(last["env_kwargs"])
    env_kwargs["reward_variant"] = last["reward_variant"]
    if last.get("realism") not in (None, "none"):
        env_kwargs["realism"] = last["realism"]
    entry["env_kwargs"] = env_kwargs
    if policy != "MlpPolicy":  # our policies bound their mean to [-1, 1]: the env must take that box
        env_kwargs["normalize_actions"] = True
        entry["policy_kwargs"] = {**entry.get("policy_kwargs", {}), "plain_load_warning": False}
    notes = []
    if hp.get("curriculum"):
        dropped = ", ".join(f"until {s['until']:,}" for s in hp["curriculum"])
        notes.append(f"curriculum stages dropped ({dropped}): zoo trains the last stage from the start")
    return entry, notes


def zoo_tasks(profile: str = "default") -> list[str]:
    """The tasks that have ``profile``."""
    from agilequad.tasks import TASKS

    out = []
    for task in TASKS:
        try:
            load_profile(task, profile)
        except ConfigError:
            continue
        out.append(task)
    return out


def zoo_config(tasks: list[str], profile: str = "default") -> str:
    """A zoo hyperparameter YAML for ``tasks`` (each keyed by its env id)."""
    lines = [
        f"# agilequad's '{profile}' training profiles in rl-baselines3-zoo's format (agilequad zoo-config).",
        "# python -m rl_zoo3.train --algo ppo --env agilequad/Dive-v0 --gym-packages agilequad -conf THIS_FILE",
        "",
    ]
    for task in tasks:
        entry, notes = zoo_entry(task, profile)
        lines += [f"# {task}: {note}" for note in notes]
        lines.append(yaml.safe_dump({env_id(task): entry}, sort_keys=False, default_flow_style=None).rstrip())
        lines.append("")
    return "\n".join(lines)


__all__ = ["zoo_config", "zoo_entry", "zoo_tasks"]
