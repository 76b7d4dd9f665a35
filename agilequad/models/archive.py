"""Reading an SB3 model zip without running anything in it.

An SB3 zip holds a JSON ``data`` entry, some of whose values are base64 cloudpickles (the spaces,
the schedules, the last observations), and ``.pth`` entries that are torch pickles. Unpickling
either can run arbitrary code, so nothing here unpickles:

- ``data`` is read as JSON. A pickled value is never loaded: its opcodes are read (``pickletools``)
  to list what it would import, and a value that would import anything outside
  :data:`DATA_GLOBALS` (plain arrays, spaces, SB3's schedules and buffers, the two policy classes)
  makes the file refused, naming the entry and the import. What a loader needs from a pickled
  value (a space's shape and bounds, the policy class's name) is read from the readable fields
  SB3 writes beside the pickle, or from the import itself.
- ``.pth`` entries are read with ``torch.load(weights_only=True)``, which builds tensors and plain
  containers only; anything else is refused, naming the entry.

docs/reliability.md, "Security", says what this guards against and what it does not.
"""

from __future__ import annotations

import base64
import binascii
import io
import json
import pickle
import pickletools
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agilequad.errors import ModelFileError

META_ENTRY = "agilequad.json"
SERIALIZED = ":serialized:"

POLICY_CLASSES = {
    "stable_baselines3.common.policies ActorCriticPolicy": "stable_baselines3.common.policies:ActorCriticPolicy",
    "agilequad.training.policy BoundedMeanPolicy": "agilequad.training.policy:BoundedMeanPolicy",
    "stable_baselines3.sac.policies SACPolicy": "stable_baselines3.sac.policies:SACPolicy",
    "stable_baselines3.td3.policies TD3Policy": "stable_baselines3.td3.policies:TD3Policy",
}
"""The policy classes a model file may name (as a pickle's import), and where each is defined."""

DATA_GLOBALS = frozenset(
    {
        # numpy arrays, scalars and dtypes (numpy 1 and 2 spell the module differently)
        *(f"{m} {n}" for m in ("numpy.core.multiarray", "numpy._core.multiarray") for n in ("_reconstruct", "scalar")),
        *(f"{m} _frombuffer" for m in ("numpy.core.numeric", "numpy._core.numeric")),
        "numpy ndarray",
        "numpy dtype",
        # a space's random generator
        "numpy.random._pickle __generator_ctor",
        "numpy.random._pickle __bit_generator_ctor",
        "numpy.random._pickle __randomstate_ctor",
        "numpy.random._pcg64 PCG64",
        "numpy.random._mt19937 MT19937",
        "numpy.random.bit_generator __pyx_unpickle_SeedSequence",
        "numpy.random.bit_generator SeedSequence",
        *(f"gymnasium.spaces.{m} {n}" for m, n in (("box", "Box"), ("discrete", "Discrete"), ("dict", "Dict"))),
        "collections deque",
        "collections OrderedDict",
        *(f"stable_baselines3.common.utils {n}" for n in ("FloatSchedule", "ConstantSchedule", "LinearSchedule")),
        *(
            f"stable_baselines3.common.buffers {n}"
            for n in ("RolloutBuffer", "DictRolloutBuffer", "ReplayBuffer", "DictReplayBuffer")
        ),
        # an off-policy algorithm's train_freq and TD3's exploration noise
        *(f"stable_baselines3.common.type_aliases {n}" for n in ("TrainFreq", "TrainFrequencyUnit")),
        *(f"stable_baselines3.common.noise {n}" for n in ("NormalActionNoise", "VectorizedActionNoise")),
        "numpy float32",
        "numpy float64",
        *POLICY_CLASSES,
    }
)
"""What a pickled ``data`` value may import for the file to be accepted (it is still not loaded)."""

_STRING_OPS = {"SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "UNICODE", "SHORT_BINSTRING", "BINSTRING", "STRING"}
_PUT_OPS = {"PUT", "BINPUT", "LONG_BINPUT"}
_GET_OPS = {"GET", "BINGET", "LONG_BINGET"}


def pickle_imports(payload: bytes) -> list[str]:
    """What unpickling ``payload`` would import, as ``"module name"``, read from its opcodes
    without running it. An import whose name is not a literal string is listed as ``"?"``, and
    so is the extension registry (``EXT1``..``EXT4``) and a payload that does not parse."""
    found: list[str] = []
    last: list[Any] = []  # the values the latest opcodes pushed (strings, or None for others)
    memo: dict[int, Any] = {}
    try:
        for op, arg, _ in pickletools.genops(payload):
            name = op.name
            if name in ("GLOBAL", "INST"):
                found.append(str(arg))
                last.append(None)
            elif name == "STACK_GLOBAL":
                module, attr = (last[-2], last[-1]) if len(last) >= 2 else (None, None)
                ok = isinstance(module, str) and isinstance(attr, str)
                found.append(f"{module} {attr}" if ok else "?")
                last.append(None)
            elif name.startswith("EXT"):
                found.append("?")
                last.append(None)
            elif name == "MEMOIZE":
                memo[len(memo)] = last[-1] if last else None
            elif name in _PUT_OPS:
                memo[int(arg)] = last[-1] if last else None
            elif name in _GET_OPS:
                last.append(memo.get(int(arg)))
            elif name in _STRING_OPS:
                last.append(arg if isinstance(arg, str) else None)
            else:
                last.append(None)
            del last[:-2]
    except Exception:  # a payload pickletools cannot parse is one nobody can check
        found.append("?")
    return found


@dataclass
class Archive:
    """The parts of a model zip, read without unpickling: ``meta`` (agilequad.json, or None),
    ``data`` (SB3's JSON, pickled values left as they are) and ``tensors`` (each ``.pth`` entry's
    state dict, by name without the suffix)."""

    path: Path
    meta: dict[str, Any] | None
    data: dict[str, Any]
    tensors: dict[str, Any] = field(default_factory=dict)

    def imports_of(self, key: str) -> list[str]:
        """What the pickled ``data`` value ``key`` would import (empty if it is plain JSON)."""
        value = self.data.get(key)
        if not (isinstance(value, dict) and SERIALIZED in value):
            return []
        try:
            payload = base64.b64decode(str(value[SERIALIZED]), validate=True)
        except (binascii.Error, ValueError):
            return ["?"]  # not base64: nothing anyone could check
        return pickle_imports(payload)

    def readable(self, key: str) -> dict[str, Any]:
        """The readable fields SB3 writes beside a pickled value (its attributes, as JSON or str)."""
        value = self.data.get(key)
        if not isinstance(value, dict):
            return {}
        return {k: v for k, v in value.items() if not k.startswith(":")}


def check_whole(path: Path) -> None:
    """Refuse a zip whose end is missing: a truncated SB3 zip still opens, as the torch zip
    nested inside it, and would otherwise be reported as the wrong kind of file."""
    size = path.stat().st_size
    with open(path, "rb") as f:
        f.seek(max(0, size - 65_557))
        tail = f.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or at + 22 > len(tail):
        raise ModelFileError(f"{path} is truncated or corrupt: it has no end record of a zip file")
    comment = int.from_bytes(tail[at + 20 : at + 22], "little")
    if at + 22 + comment != len(tail):
        raise ModelFileError(f"{path} is truncated or corrupt: its last zip record is not at its end")


def open_zip(path: str | Path) -> zipfile.ZipFile:
    """The zip at ``path``, with a one-line reason when it is missing, a folder, truncated or corrupt."""
    path = Path(path)
    if not path.exists():
        raise ModelFileError(f"model file not found: {path}")
    if path.is_dir():
        raise ModelFileError(f"{path} is a folder; pass the model .zip inside it (e.g. {path / 'model.zip'})")
    try:
        check_whole(path)
        return zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise ModelFileError(f"{path} is truncated or corrupt: not a readable zip file ({exc})") from None


def _read(archive: zipfile.ZipFile, path: Path, entry: str) -> bytes:
    try:
        return archive.read(entry)
    except Exception as exc:  # BadZipFile (a CRC), zlib.error, EOFError, OSError: all mean a damaged file
        raise ModelFileError(f"{path} is truncated or corrupt: its entry {entry!r} cannot be read ({exc})") from None


def read_json_entry(archive: zipfile.ZipFile, path: Path, entry: str) -> Any:
    try:
        return json.loads(_read(archive, path, entry))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{path}: its entry {entry!r} is not valid JSON ({exc})") from None


def open_archive(path: str | Path, *, need_meta: bool = True, tensors: bool = True) -> Archive:
    """Read the model zip at ``path`` without unpickling anything (module docstring).

    ``need_meta``: refuse a zip without agilequad's metadata (a plain SB3 zip, which
    ``agilequad import`` turns into a model file). ``tensors``: also read the ``.pth`` entries.
    Raises :class:`ModelFileError`, in one line naming the entry, for a file that would run code
    when loaded by SB3, or that is truncated, corrupt or not a model."""
    path = Path(path)
    with open_zip(path) as archive:
        names = archive.namelist()
        if need_meta and META_ENTRY not in names:
            hint = " (a plain SB3 zip? `agilequad import` makes a model file of it)" if "data" in names else ""
            raise ModelFileError(f"{path} is not an agilequad model (no {META_ENTRY} inside){hint}")
        if "data" not in names:
            raise ModelFileError(f"{path} is not an SB3 model zip (no 'data' entry inside)")
        meta = read_json_entry(archive, path, META_ENTRY) if META_ENTRY in names else None
        data = read_json_entry(archive, path, "data")
        if not isinstance(data, dict) or (meta is not None and not isinstance(meta, dict)):
            raise ModelFileError(f"{path} is not a model zip: its 'data' or {META_ENTRY} is not a JSON object")
        result = Archive(path, meta, data)
        for key in data:
            bad = [g for g in result.imports_of(key) if g not in DATA_GLOBALS]
            if bad:
                what = (
                    f"would import {bad[0]} when loaded" if bad[0] != "?" else "cannot be checked (not a plain pickle)"
                )
                raise ModelFileError(
                    f"{path} refused: its data entry {key!r} is a pickle that {what}; "
                    "agilequad never unpickles model files (docs/reliability.md, 'Security')"
                )
        for name in names:
            if name.endswith((".pkl", ".pickle")):
                raise ModelFileError(f"{path} refused: its entry {name!r} is a pickle; agilequad never unpickles one")
        if tensors:
            for name in names:
                if name.endswith(".pth"):
                    result.tensors[name[: -len(".pth")]] = _load_tensors(_read(archive, path, name), path, name)
    return result


def _load_tensors(payload: bytes, path: Path, entry: str) -> Any:
    import torch

    try:
        return torch.load(io.BytesIO(payload), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        reason = str(exc).strip().splitlines()
        detail = next(
            (line.strip() for line in reason if "GLOBAL" in line or "global" in line), reason[0] if reason else ""
        )
        raise ModelFileError(
            f"{path} refused: its entry {entry!r} holds more than tensors ({detail[:160]}); "
            "agilequad never unpickles model files (docs/reliability.md, 'Security')"
        ) from None
    except (RuntimeError, EOFError, ValueError, zipfile.BadZipFile, binascii.Error) as exc:
        raise ModelFileError(f"{path} is truncated or corrupt: its entry {entry!r} cannot be read ({exc})") from None
