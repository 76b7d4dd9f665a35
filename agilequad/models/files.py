"""Model files: an SB3 zip with the env config and normalisation statistics inside it.

A saved model is self-contained (``agilequad eval`` needs nothing else), and every write is
atomic: the zip is written to a temporary file in the same folder and then renamed, so a crash
never leaves a half-written model where ``--resume`` would look.
"""

from __future__ import annotations

import json
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.errors import ModelFileError

META_ENTRY = "agilequad.json"

__all__ = [
    "META_ENTRY",
    "ModelFileError",
    "atomic_write",
    "atomic_write_bytes",
    "load_model",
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


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable[[str], None], suffix: str = ".tmp") -> Path:
    """Write ``path`` atomically: ``write(tmp)`` fills a hidden temporary file in the same folder,
    which is fsynced, given the permissions the user's umask gives new files (not mkstemp's
    0600) and renamed over ``path``. A failed write raises ``OSError`` naming ``path`` and leaves
    any older file there intact; a kill leaves at most the hidden temporary file."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=suffix, prefix=f".{path.stem}-", dir=path.parent)
        os.close(fd)
        write(tmp)
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: Path(tmp).write_bytes(data))


def save_model(model, path: str | Path, meta: dict[str, Any]) -> Path:
    """Atomically write ``model`` with ``meta`` (env config, normalisation, run info) to ``path``."""

    def write(tmp: str) -> None:
        model.save(tmp)
        with zipfile.ZipFile(tmp, "a", compression=zipfile.ZIP_DEFLATED) as archive:
            archive.writestr(META_ENTRY, json.dumps(meta, indent=1, default=_json_default))

    return atomic_write(path, write, suffix=".zip")


def read_meta(path: str | Path) -> dict[str, Any]:
    """The agilequad metadata of a model zip; raises :class:`ModelFileError` with a clear reason."""
    path = Path(path)
    if not path.exists():
        raise ModelFileError(f"model file not found: {path}")
    if path.is_dir():
        raise ModelFileError(f"{path} is a folder; pass the model .zip inside it (e.g. {path / 'model.zip'})")
    try:
        with zipfile.ZipFile(path) as archive:
            if META_ENTRY not in archive.namelist():
                raise ModelFileError(f"{path} is not an agilequad model (no {META_ENTRY} inside)")
            return json.loads(archive.read(META_ENTRY))
    except (zipfile.BadZipFile, OSError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"cannot read model {path}: file is corrupt or not a model zip ({exc})") from None


def load_model(path: str | Path, env=None, device: str = "cpu", algorithm=None, **changes: Any):
    """Load a model zip as (PPO model, metadata); ``changes`` replace saved PPO settings (e.g.
    ``n_epochs``) before set-up. ``algorithm``: the class to load it as (SB3's ``PPO`` or a
    subclass, such as the trainer's ``FastPPO``); SB3's ``PPO`` by default."""
    from stable_baselines3 import PPO

    meta = read_meta(path)
    try:
        model = (algorithm or PPO).load(str(path), env=env, device=device, **changes)
    except Exception as exc:  # SB3 raises many kinds for corrupt payloads
        raise ModelFileError(f"cannot load model {path}: {type(exc).__name__}: {exc}") from None
    return model, meta


def _json_default(value: Any):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
