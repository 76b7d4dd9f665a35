"""Model files cannot run code: a payload in any pickled ``data`` entry or any ``.pth`` entry is
refused, in one line naming it, and never runs (docs/reliability.md, "Security")."""

import base64
import io
import json
import os
import zipfile

import pytest
import torch
from helpers import run_cli

from agilequad.errors import ModelFileError
from agilequad.evaluation.pilot import Pilot
from agilequad.models import load_model, open_archive
from agilequad.models.archive import pickle_imports
from agilequad.pilots import bundled_names, pilot_path


class Payload:
    """Unpickling this runs a shell command that creates ``marker``."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def rewrite(source, target, replace):
    """Copy the zip ``source`` to ``target`` with ``replace[name]`` (bytes) as some entries."""
    with zipfile.ZipFile(source) as old, zipfile.ZipFile(target, "w") as new:
        for name in old.namelist():
            new.writestr(name, replace.get(name, old.read(name)))


def serialized_keys(path):
    data = json.loads(zipfile.ZipFile(path).read("data"))
    return [k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v]


def data_with_payload(path, key, marker):
    import pickle

    data = json.loads(zipfile.ZipFile(path).read("data"))
    data[key][":serialized:"] = base64.b64encode(pickle.dumps(Payload(marker))).decode()
    return json.dumps(data).encode()


def test_the_payload_is_real_sb3_runs_it(tmp_path):
    """The check below can fail: SB3's own loader runs the payload of a tampered lr_schedule."""
    from stable_baselines3 import PPO

    marker, evil = tmp_path / "ran", tmp_path / "evil.zip"
    rewrite(pilot_path("hover"), evil, {"data": data_with_payload(pilot_path("hover"), "lr_schedule", marker)})
    try:
        PPO.load(evil, device="cpu")
    except Exception:
        pass
    assert marker.exists()


@pytest.mark.parametrize("key", serialized_keys(pilot_path("hover")))
def test_a_payload_in_any_pickled_data_entry_is_refused_and_never_runs(tmp_path, key):
    marker, evil = tmp_path / "ran", tmp_path / "evil.zip"
    rewrite(pilot_path("hover"), evil, {"data": data_with_payload(pilot_path("hover"), key, marker)})
    for load in (Pilot.load, load_model, open_archive):
        with pytest.raises(ModelFileError, match=f"data entry '{key}' is a pickle that would import posix system"):
            load(evil)
    assert not marker.exists()


@pytest.mark.parametrize("entry", ["policy.pth", "policy.optimizer.pth", "pytorch_variables.pth"])
def test_a_payload_in_any_pth_entry_is_refused_and_never_runs(tmp_path, entry):
    marker, evil = tmp_path / "ran", tmp_path / "evil.zip"
    buffer = io.BytesIO()
    torch.save({"weights": Payload(marker)}, buffer)
    rewrite(pilot_path("hover"), evil, {entry: buffer.getvalue()})
    for load in (Pilot.load, load_model):
        with pytest.raises(ModelFileError, match=f"entry '{entry}' holds more than tensors"):
            load(evil)
    assert not marker.exists()


def test_the_cli_refuses_a_tampered_pilot_in_one_line(tmp_path):
    marker, evil = tmp_path / "ran", tmp_path / "evil.zip"
    rewrite(pilot_path("dive"), evil, {"data": data_with_payload(pilot_path("dive"), "lr_schedule", marker)})
    for args in (["eval", "dive", "--model", evil, "--episodes", 2], ["train", "dive", "--init-from", evil, "--out",
                 tmp_path / "run", "--timesteps", 256], ["train", "--resume", evil, "--out", tmp_path / "r2"]):  # fmt: skip
        proc = run_cli(*args)
        assert proc.returncode != 0 and "refused" in proc.stderr, proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not marker.exists()


@pytest.mark.parametrize("name", bundled_names())
def test_bundled_pilots_import_only_plain_data(name):
    archive = open_archive(pilot_path(name))  # raises if any entry would import code
    assert "policy" in archive.tensors and archive.meta["task"]


def test_imports_are_read_from_the_opcodes_of_every_protocol():
    import pickle

    for protocol in range(pickle.HIGHEST_PROTOCOL + 1):
        assert "posix system" in pickle_imports(pickle.dumps(Payload("x"), protocol=protocol))
    assert pickle_imports(pickle.dumps({"a": [1, 2.0, "s"]})) == []
    assert pickle_imports(b"not a pickle") == ["?"]


def test_a_truncated_model_is_reported_as_truncated(tmp_path):
    data = pilot_path("hover").read_bytes()
    for cut in (len(data) // 2, len(data) - 10, 100):
        path = tmp_path / "model.zip"
        path.write_bytes(data[:cut])
        with pytest.raises(ModelFileError, match="truncated or corrupt"):
            Pilot.load(path)


def test_a_pickled_value_that_is_not_base64_is_refused(tmp_path):
    data = json.loads(zipfile.ZipFile(pilot_path("hover")).read("data"))
    data["lr_schedule"][":serialized:"] = "not base64 at all!"
    evil = tmp_path / "evil.zip"
    rewrite(pilot_path("hover"), evil, {"data": json.dumps(data).encode()})
    with pytest.raises(ModelFileError, match="data entry 'lr_schedule' is a pickle that cannot be checked"):
        Pilot.load(evil)
