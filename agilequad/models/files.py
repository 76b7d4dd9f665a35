"""Model files: an SB3 zip with the env config and normalisation statistics inside it.

A saved model is self-contained (``agilequad eval`` needs nothing else), and every write is
atomic: the zip is written to a temporary file in the same folder and then renamed, so a crash
never leaves a half-written model where ``--resume`` would look.
"""

from __future__ import annotations

import importlib
import json
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.errors import ModelFileError
from agilequad.files import atomic_write
from agilequad.models.algorithms import Algorithm, algorithm_of, attribute
from agilequad.models.archive import META_ENTRY, POLICY_CLASSES, SERIALIZED, Archive, open_archive

__all__ = [
    "META_ENTRY",
    "ModelFileError",
    "algorithm_settings",
    "build_policy",
    "load_model",
    "open_archive",
    "policy_spec",
    "restore_training_state",
    "normalisation_state",
    "read_meta",
    "save_model",
]


def normalisation_state(venv) -> dict[str, Any] | None:
    """The VecNormalize statistics of ``venv`` (or None when it does not normalise)."""
    from stable_baselines3.common.vec_env import VecNormalize

    if not isinstance(venv, VecNormalize):
        return None

    def rms(r) -> dict[str, Any]:
        return {"mean": np.asarray(r.mean).tolist(), "var": np.asarray(r.var).tolist(), "count": float(r.count)}

    return {
        "obs_rms": rms(venv.obs_rms),
        "ret_rms": rms(venv.ret_rms),
        "clip_obs": venv.clip_obs,
        "clip_reward": venv.clip_reward,
        "gamma": venv.gamma,
        "epsilon": venv.epsilon,
        "norm_obs": venv.norm_obs,
        "norm_reward": venv.norm_reward,
    }


def restore_normalisation(venv, state: dict[str, Any]) -> None:
    for name in ("obs_rms", "ret_rms"):
        r = getattr(venv, name)
        r.mean = np.array(state[name]["mean"], dtype=np.float64)
        r.var = np.array(state[name]["var"], dtype=np.float64)
        r.count = state[name]["count"]


def save_model(model, path: str | Path, meta: dict[str, Any]) -> Path:
    """Atomically write ``model`` with ``meta`` (env config, normalisation, run info) to ``path``."""

    def write(tmp: str) -> None:
        model.save(tmp)
        with zipfile.ZipFile(tmp, "a", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(META_ENTRY, json.dumps(meta, indent=1, default=_json_default))

    return atomic_write(path, write, suffix=".zip")


def read_meta(path: str | Path) -> dict[str, Any]:
    """The agilequad metadata of a model zip; raises :class:`ModelFileError` with a clear reason
    (missing, truncated, corrupt, a plain SB3 zip). Reads JSON only."""
    return open_archive(path, tensors=False).meta


def read_box(archive: Archive, key: str) -> dict[str, Any] | None:
    """A Box space's ``shape``, ``low`` and ``high`` from the readable fields SB3 writes beside
    the pickled ``observation_space`` / ``action_space`` (None if they are not there)."""
    fields = archive.readable(key)
    if "_shape" not in fields or "Box" not in str(archive.data.get(key, {}).get(":type:", "")):
        return None
    box: dict[str, Any] = {"shape": tuple(int(n) for n in fields["_shape"])}
    for bound in ("low", "high"):
        text = fields.get(bound)
        try:
            values = [float(v) for v in str(text).replace("[", " ").replace("]", " ").split()]
        except ValueError:
            return box  # abbreviated ("...") or not an array: the shape alone
        if len(values) == 1:
            values = values * int(np.prod(box["shape"]))
        box[bound] = np.asarray(values, np.float64)
    return box


_ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "SiLU", "GELU", "Sigmoid", "Softplus")
_OPTIMIZERS = {
    "torch.optim.adam.Adam": "Adam",
    "torch.optim.adamw.AdamW": "AdamW",
    "torch.optim.rmsprop.RMSprop": "RMSprop",
}
_POLICY_KWARGS = {"net_arch", "activation_fn", "ortho_init", "log_std_init", "full_std", "use_expln", "squash_output",
                  "share_features_extractor", "normalize_images", "optimizer_class", "optimizer_kwargs",
                  "mean_grad_floor", "plain_load_warning", "features_extractor_class", "clip_mean", "n_critics",
                  "use_sde"}  # fmt: skip


def _class_name(text: str) -> str:
    """``"torch.nn.modules.activation.ReLU"`` from SB3's readable ``"<class '...ReLU'>"``."""
    text = str(text)
    return text[len("<class '") : -2] if text.startswith("<class '") and text.endswith("'>") else text


def policy_spec(archive: Archive) -> tuple[type, dict[str, Any]]:
    """The policy class and constructor keywords of a model zip, read without unpickling: the
    class from what ``policy_class``'s pickle imports (one of :data:`POLICY_CLASSES`), the keywords
    from ``policy_kwargs`` (plain JSON, or the readable fields beside its pickle, where a class
    such as ``activation_fn`` is accepted only from a short list of torch's own)."""
    from torch import nn, optim

    imports = archive.imports_of("policy_class")
    known = [POLICY_CLASSES[g] for g in imports if g in POLICY_CLASSES]
    if not known:
        named = ", ".join(imports) or "none"
        raise ModelFileError(f"{archive.path}: policy class {named} is not one agilequad can build "
                             f"(known: {', '.join(sorted(POLICY_CLASSES.values()))})")  # fmt: skip
    module, name = known[0].split(":")
    cls = getattr(importlib.import_module(module), name)
    raw = archive.data.get("policy_kwargs") or {}
    kwargs = archive.readable("policy_kwargs") if SERIALIZED in raw else dict(raw)
    for key in set(kwargs) - _POLICY_KWARGS:
        raise ModelFileError(f"{archive.path}: policy_kwargs {key!r} is not one agilequad can read without unpickling")
    if "activation_fn" in kwargs:
        qualified = _class_name(kwargs["activation_fn"])
        activation = qualified.rsplit(".", 1)[-1]
        if activation not in _ACTIVATIONS or not qualified.startswith("torch.nn."):
            raise ModelFileError(f"{archive.path}: activation_fn {kwargs['activation_fn']} is not one of torch.nn's "
                                 f"{', '.join(_ACTIVATIONS)}")  # fmt: skip
        kwargs["activation_fn"] = getattr(nn, activation)
    if "optimizer_class" in kwargs:
        optimizer = _OPTIMIZERS.get(_class_name(kwargs["optimizer_class"]))
        if optimizer is None:
            raise ModelFileError(f"{archive.path}: optimizer_class {kwargs['optimizer_class']} is not one of "
                                 f"{', '.join(_OPTIMIZERS)}")  # fmt: skip
        kwargs["optimizer_class"] = getattr(optim, optimizer)
    if "features_extractor_class" in kwargs:
        if not _class_name(kwargs["features_extractor_class"]).endswith("FlattenExtractor"):
            raise ModelFileError(f"{archive.path}: features_extractor_class {kwargs['features_extractor_class']} "
                                 "is not FlattenExtractor, the one agilequad builds")  # fmt: skip
        del kwargs["features_extractor_class"]
    for key in ("optimizer_kwargs", "net_arch"):
        if isinstance(kwargs.get(key), str):
            raise ModelFileError(f"{archive.path}: policy_kwargs {key!r} is a pickled object, not plain values")
    if archive.data.get("use_sde"):
        kwargs["use_sde"] = True
    return cls, kwargs


def build_policy(archive: Archive, observation_space, action_space):
    """The SB3 policy of a model zip, built from :func:`policy_spec` for the given spaces, with
    the weights of its ``policy.pth`` (read with ``weights_only``)."""
    cls, kwargs = policy_spec(archive)
    if "policy" not in archive.tensors:
        raise ModelFileError(f"{archive.path} has no policy.pth: it holds no network weights")
    try:
        policy = cls(observation_space, action_space, lambda _: 0.0, **kwargs)
        policy.load_state_dict(archive.tensors["policy"])
    except (RuntimeError, TypeError, ValueError, KeyError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelFileError(f"{archive.path}: its weights do not fit a {cls.__name__} for observations "
                             f"{observation_space.shape} and actions {action_space.shape} ({first})") from None  # fmt: skip
    policy.set_training_mode(False)
    return policy


def _schedule_value(archive: Archive, key: str, fallback: str) -> float | None:
    """A constant setting SB3 saves as a pickled schedule (``clip_range``), from its readable
    ``"ConstantSchedule(val=0.2)"``, or else the plain ``fallback`` entry (``learning_rate``)."""
    text = str(archive.readable(key).get("value_schedule", ""))
    match = re.fullmatch(r"ConstantSchedule\(val=([-+0-9.eE]+)\)", text)
    if match:
        return float(match.group(1))
    value = archive.data.get(fallback)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


_NOT_SETTINGS = {"policy", "policy_kwargs", "learning_rate", "clip_range"}
"""Constructor arguments not read from ``data``'s plain values (the last two are schedules)."""


def algorithm_settings(archive: Archive, algo: Algorithm | None = None) -> dict[str, Any]:
    """The settings of ``algo`` (default: the one the file names) a model zip saved, from its
    plain JSON values (schedules as their constant; what SB3 pickled, such as an off-policy
    ``train_freq``, from the run's configuration where the file has one, else the default)."""
    algo = algo or algorithm_of(archive.meta or {})
    keys = algo.keys() - _NOT_SETTINGS
    settings = {k: v for k, v in archive.data.items() if k in keys and not isinstance(v, dict)}
    if not algo.on_policy:
        hp = ((archive.meta or {}).get("config") or {}).get("hyperparams", {})
        settings.update(algo.kwargs({k: v for k, v in hp.items() if k in keys}))
    for key, fallback in (("learning_rate", "learning_rate"), ("clip_range", "clip_range")):
        if key not in algo.keys():
            continue
        value = _schedule_value(archive, "lr_schedule" if key == "learning_rate" else key, fallback)
        if value is not None:
            settings[key] = value
    return settings


def load_model(path: str | Path, env=None, device: str = "cpu", algorithm=None, **changes: Any):
    """Load a model zip as (SB3 model, metadata) without unpickling anything: the algorithm (PPO,
    SAC or TD3, as its configuration says) is built anew from the file's plain settings and policy
    (:func:`policy_spec`), then given its weights, optimizer state and step counters. ``changes``
    replace saved settings (e.g. ``n_epochs``); ``algorithm``: the class to build (SB3's own or a
    subclass such as the trainer's ``FastPPO``); ``env``: the env to train it on (optional)."""
    from gymnasium import spaces

    archive = open_archive(path)
    algo = algorithm_of(archive.meta)
    policy, policy_kwargs = policy_spec(archive)
    kwargs = {**algorithm_settings(archive, algo), **changes}
    kwargs.update(device=device, seed=archive.data.get("seed"), policy_kwargs=policy_kwargs)
    if not kwargs.get("use_sde"):
        kwargs.pop("use_sde", None)
    policy_kwargs.pop("use_sde", None)  # the algorithm's setting, passed on to the policy
    cls = algorithm or algo.cls()
    try:
        if env is not None:
            model = cls(policy, env, **kwargs)
        else:
            model = cls(policy, None, _init_setup_model=False, **kwargs)
            boxes = [read_box(archive, key) for key in ("observation_space", "action_space")]
            if any(box is None or "low" not in box for box in boxes):
                raise ModelFileError(
                    f"{path}: its spaces cannot be read without unpickling; pass the env to load it on"
                )
            model.observation_space, model.action_space = (
                spaces.Box(
                    *(box[b].reshape(box["shape"]).astype(np.float32) for b in ("low", "high")), dtype=np.float32
                )
                for box in boxes
            )
            model.n_envs = int(archive.data.get("n_envs", 1))
            model._setup_model()
    except (TypeError, ValueError, AssertionError) as exc:
        if isinstance(exc, ModelFileError):
            raise
        raise ModelFileError(f"cannot load model {path}: {type(exc).__name__}: {exc}") from None
    restore_training_state(model, archive, algo)
    return model, archive.meta


def restore_training_state(model, archive: Archive, algo: Algorithm | None = None) -> None:
    """Put a saved run's weights, optimizer states, entropy coefficient and counters into
    ``model``, a new algorithm built with the run's settings (what SB3's ``load`` restores, read
    without unpickling; the last observations are not restored: the resumed run resets its new
    envs, and an off-policy run's replay buffer starts empty)."""
    algo = algo or algorithm_of(archive.meta or {})
    try:
        model.policy.load_state_dict(archive.tensors["policy"])
        for name in algo.optimizers:
            optimizer = attribute(model, name)
            if name in archive.tensors and optimizer is not None:
                optimizer.load_state_dict(archive.tensors[name])
        saved = archive.tensors.get("pytorch_variables") or {}
        for name in algo.variables:
            tensor = getattr(model, name, None)
            if name in saved and tensor is not None:
                tensor.data.copy_(saved[name])
    except (KeyError, RuntimeError, ValueError) as exc:
        raise ModelFileError(f"{archive.path}: its weights do not fit this run's network ({exc})") from None
    for key in ("num_timesteps", "_n_updates", "_episode_num"):
        if isinstance(archive.data.get(key), int):
            setattr(model, key, archive.data[key])


def _json_default(value: Any):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
