"""``agilequad import``: a plain SB3 or rl-baselines3-zoo model made into an agilequad model file.

The source zip is read as every model file is (models/archive.py: nothing is unpickled). Its
spaces are checked against the task's env, the action mapping is inferred from its action space
and stated, and the result is the source's own entries plus ``agilequad.json``
(docs/model-files.md), so that SB3 still loads it and every agilequad tool flies it.

Observation normalisation: a zoo run keeps its VecNormalize statistics in ``vecnormalize.pkl``,
a pickle. It is read only with ``trust_pickle`` (``--trust-pickle``), for a file the user made.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.envs.actions import ACTION_MAPPING
from agilequad.envs.factory import make_batch
from agilequad.errors import ModelFileError, UserError
from agilequad.evaluation.pilot import CLIP_MAPPING
from agilequad.files import atomic_write
from agilequad.models.archive import META_ENTRY, open_archive, open_zip
from agilequad.models.files import build_policy, normalisation_state, read_box
from agilequad.tasks.registry import env_id
from agilequad.version import __version__

SB3_ENTRIES = ("data", "policy.pth", "policy.optimizer.pth", "pytorch_variables.pth", "_stable_baselines3_version",
               "system_info.txt")  # fmt: skip
"""The entries of an SB3 zip that an imported model file keeps."""


def vecnormalize_beside(model: Path) -> Path | None:
    """The ``vecnormalize.pkl`` rl-zoo3 or a user's script left beside ``model``, if any (zoo
    saves ``RUN/ENV.zip`` and ``RUN/ENV/vecnormalize.pkl``)."""
    for candidate in (model.with_suffix("") / "vecnormalize.pkl", model.parent / "vecnormalize.pkl"):
        if candidate.is_file():
            return candidate
    return None


def read_vecnormalize(path: Path, trust_pickle: bool) -> dict[str, Any]:
    """The statistics of a VecNormalize pickle, as model files record them (only if trusted)."""
    if not trust_pickle:
        raise UserError(
            f"{path} is a pickle (SB3's VecNormalize.save), and unpickling runs any code inside it; pass "
            "--trust-pickle to read it if you made it yourself"
        )
    import pickle

    from stable_baselines3.common.vec_env import VecNormalize

    try:
        with open(path, "rb") as f:
            venv = pickle.load(f)  # the user vouched for this file (--trust-pickle)
    except Exception as exc:
        raise UserError(f"cannot read {path} as a VecNormalize file: {type(exc).__name__}: {exc}") from None
    if not isinstance(venv, VecNormalize):
        raise UserError(f"{path} holds a {type(venv).__name__}, not SB3's VecNormalize")
    return normalisation_state(venv)


def _same(a, b) -> bool:
    return a is not None and b is not None and np.shape(a) == np.shape(b) and np.allclose(a, b, rtol=1e-6, atol=1e-6)


def action_mapping(box: dict[str, Any], sim) -> tuple[dict[str, Any], str]:
    """The mapping recorded for a policy acting in ``box``, and a sentence saying what it is."""
    low, high = sim.action_low, sim.action_high
    units = "collective thrust (N) and body rates (rad/s)" if sim.ctbr else "thrusts (N)"
    span = f"[{', '.join(f'{v:g}' for v in low)}] .. [{', '.join(f'{v:g}' for v in high)}]"
    base = {"max_thrust_n": sim.max_thrust, "action_mode": sim.action_mode, "low": low.tolist(), "high": high.tolist()}
    if _same(box.get("low"), -np.ones(4)) and _same(box.get("high"), np.ones(4)):
        return {"kind": ACTION_MAPPING, **base}, (
            f"actions in [-1, 1] (normalised), mapped affinely to {units} {span}: a = -1 is the lower bound, "
            "a = +1 the upper (as gym.make(..., normalize_actions=True) and Gymnasium's RescaleAction)"
        )
    if _same(box.get("low"), low) and _same(box.get("high"), high):
        return {"kind": CLIP_MAPPING, **base}, (
            f"actions in the env's own units, {units}, clipped to {span} (as SB3's predict clips them)"
        )
    raise ModelFileError(
        f"its action space {box.get('low')} .. {box.get('high')} is neither [-1, 1] nor the env's {span}; "
        "agilequad cannot tell how its actions map to the env's"
    )


def checked_spaces(archive, source: Path, task: str, env_kwargs: dict[str, Any], sim) -> dict[str, Any]:
    """The source's action Box, once its observation and action shapes are checked against the env."""
    obs_box, act_box = read_box(archive, "observation_space"), read_box(archive, "action_space")
    if obs_box is None or act_box is None:
        raise ModelFileError(f"{source}: its observation and action spaces are not Box spaces SB3 wrote readably")
    if obs_box["shape"] != (sim.obs_dim,):
        raise ModelFileError(
            f"{source} takes observations of shape {obs_box['shape']}, the {task} env with options {env_kwargs} gives "
            f"({sim.obs_dim},); pass the env options it was trained with (--env-kwargs)"
        )
    if act_box["shape"] != (4,):
        raise ModelFileError(f"{source} acts with shape {act_box['shape']}; every agilequad env takes 4 actions")
    return act_box


def observation_statistics(source: Path, vecnormalize, trust_pickle: bool, obs_dim: int) -> tuple[dict | None, str]:
    """The normalisation to record (None: raw observations) and the line that says which."""
    if vecnormalize is None:
        beside = vecnormalize_beside(source)
        if beside is not None:
            raise UserError(
                f"{beside} lies beside the model: it was trained on normalised observations; pass --vecnormalize "
                f"{beside} --trust-pickle (it is a pickle), or --vecnormalize none if it does not belong to it"
            )
        return None, "observations: raw (no VecNormalize statistics given)"
    if str(vecnormalize) == "none":
        return None, "observations: raw (--vecnormalize none)"
    normalisation = read_vecnormalize(Path(vecnormalize), trust_pickle)
    shape = np.shape(normalisation["obs_rms"]["mean"])
    if shape != (obs_dim,):
        raise UserError(f"{vecnormalize} normalises observations of shape {shape}, not ({obs_dim},)")
    return normalisation, (f"observations: normalised with the statistics of {vecnormalize} "
                           f"(clip {normalisation['clip_obs']:g}, count {normalisation['obs_rms']['count']:.0f})")  # fmt: skip


def write_imported(source: Path, out: Path, meta: dict[str, Any]) -> Path:
    """``out``: the source's SB3 entries as they were, plus ``agilequad.json`` (written atomically)."""

    def write(tmp: str) -> None:
        with open_zip(source) as old, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as new:
            for name in old.namelist():
                if name in SB3_ENTRIES:
                    new.writestr(name, old.read(name))
            new.writestr(META_ENTRY, json.dumps(meta, indent=1))

    return atomic_write(out, write, suffix=".zip")


def import_model(
    source: str | Path,
    task: str,
    out: str | Path,
    vecnormalize: str | Path | None = None,
    trust_pickle: bool = False,
    env_kwargs: dict[str, Any] | None = None,
) -> tuple[Path, list[str]]:
    """Write an agilequad model file ``out`` from the SB3 zip ``source`` trained on ``task``'s env
    (with ``env_kwargs``); returns the path and the lines that say what was inferred.

    ``vecnormalize``: the VecNormalize statistics the policy was trained with (a pickle, read only
    with ``trust_pickle``), or ``"none"`` to say it was trained on raw observations. Without it, a
    ``vecnormalize.pkl`` beside the model is an error that names it, since a pilot fed raw
    observations it was not trained on flies blind."""
    from gymnasium import spaces

    source, out = Path(source), Path(out)
    archive = open_archive(source, need_meta=False)
    if archive.meta is not None:
        raise ModelFileError(f"{source} is an agilequad model already (it has {META_ENTRY}); use it as it is")
    env_kwargs = dict(env_kwargs or {})
    env_kwargs.pop("normalize_actions", None)  # the action mapping below records it
    train_realism = env_kwargs.pop("realism", None)  # a training condition, not the pilot's env
    sim = make_batch(task, 1, **env_kwargs)
    act_box = checked_spaces(archive, source, task, env_kwargs, sim)
    mapping, said = action_mapping(act_box, sim)
    policy = build_policy(archive, spaces.Box(-np.inf, np.inf, (sim.obs_dim,), np.float32),
                          spaces.Box(-1.0, 1.0, (4,), np.float32))  # fmt: skip
    if policy.squash_output:
        raise ModelFileError(f"{source}: a policy with squash_output (gSDE's tanh) is not one agilequad flies")
    normalisation, observed = observation_statistics(source, vecnormalize, trust_pickle, sim.obs_dim)
    steps = int(archive.data.get("num_timesteps", 0) or 0)
    meta = {
        "agilequad_version": __version__,
        "task": task,
        "env_id": env_id(task),
        "obs_dim": sim.obs_dim,
        "env_kwargs": env_kwargs,
        "action_mapping": mapping,
        "normalisation": normalisation,
        "num_timesteps": steps,
        **({"train_realism": train_realism} if train_realism not in (None, "none") else {}),
        "imported": {
            "source": str(source),
            "sha256": hashlib.sha256(source.read_bytes()).hexdigest(),
            "policy": type(policy).__name__,
            "action_space": {"low": act_box["low"].tolist(), "high": act_box["high"].tolist()},
            "vecnormalize": None if normalisation is None else str(vecnormalize),
        },
    }
    write_imported(source, out, meta)
    return out, [f"action mapping: {said}", observed, f"policy: {type(policy).__name__}, {steps:,} env-steps trained"]
