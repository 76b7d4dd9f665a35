"""``agilequad import``: plain SB3 models become agilequad model files that fly as SB3 flies them."""

import json
import pickle

import numpy as np
import pytest
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecNormalize

from agilequad.errors import ModelFileError, UserError
from agilequad.evaluation.pilot import Pilot, load_pilot
from agilequad.pilots import pilot_path
from agilequad.training.imported import import_model
from tests.helpers import run_cli


def tiny_model(path, normalize_actions, vecnormalize=False):
    venv = make_vec_env("agilequad/Hover-v0", n_envs=2, env_kwargs={"normalize_actions": normalize_actions}, seed=0)
    if vecnormalize:
        venv = VecNormalize(venv)
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(64)
    model.save(path)
    if vecnormalize:
        venv.save(str(path.parent / "vecnormalize.pkl"))
    return model, venv


def observations(n=32, dim=16):
    return np.random.default_rng(0).normal(size=(n, dim)).astype(np.float32)


@pytest.mark.parametrize("normalize_actions", [True, False])
def test_an_imported_model_flies_as_sb3_predicts(tmp_path, normalize_actions):
    model, _ = tiny_model(tmp_path / "m.zip", normalize_actions)
    out, lines = import_model(tmp_path / "m.zip", "hover", tmp_path / "pilot.zip")
    pilot = load_pilot(out)
    obs = observations()
    expected = model.predict(obs, deterministic=True)[0]
    if normalize_actions:
        assert "actions in [-1, 1] (normalised)" in lines[0]
        expected = (np.clip(expected, -1, 1) + 1) * (pilot.action_high / 2)
    else:
        assert "actions in the env's own units, thrusts (N), clipped" in lines[0]
    np.testing.assert_allclose(pilot(obs), expected, rtol=1e-5, atol=1e-5)
    assert PPO.load(out, device="cpu").num_timesteps == model.num_timesteps  # still an SB3 zip


def test_vecnormalize_statistics_are_read_only_with_trust_pickle(tmp_path):
    model, venv = tiny_model(tmp_path / "m.zip", True, vecnormalize=True)
    with pytest.raises(UserError, match="lies beside the model.*--trust-pickle"):
        import_model(tmp_path / "m.zip", "hover", tmp_path / "p.zip")
    with pytest.raises(UserError, match="is a pickle.*pass --trust-pickle"):
        import_model(tmp_path / "m.zip", "hover", tmp_path / "p.zip", vecnormalize=tmp_path / "vecnormalize.pkl")
    out, lines = import_model(tmp_path / "m.zip", "hover", tmp_path / "p.zip", tmp_path / "vecnormalize.pkl", True)
    pilot = Pilot.load(out)
    obs = observations()
    expected = model.predict(venv.normalize_obs(obs), deterministic=True)[0]
    np.testing.assert_allclose(pilot.actions(obs), np.clip(expected, -1, 1), rtol=1e-5, atol=1e-5)
    assert "normalised with the statistics of" in lines[1]


def test_bad_imports_are_refused_in_one_line(tmp_path):
    tiny_model(tmp_path / "m.zip", True)
    with pytest.raises(ModelFileError, match=r"takes observations of shape \(16,\), the flip env"):
        import_model(tmp_path / "m.zip", "flip", tmp_path / "p.zip")
    with pytest.raises(ModelFileError, match="is an agilequad model already"):
        import_model(pilot_path("hover"), "hover", tmp_path / "p.zip")
    with pytest.raises(ModelFileError, match="not an agilequad model .*agilequad import"):
        load_pilot(tmp_path / "m.zip")
    (tmp_path / "other.pkl").write_bytes(pickle.dumps({"not": "a VecNormalize"}))
    with pytest.raises(UserError, match="holds a dict, not SB3's VecNormalize"):
        import_model(tmp_path / "m.zip", "hover", tmp_path / "p.zip", tmp_path / "other.pkl", True)


@pytest.mark.slow  # an SB3 training, imported and flown: `make test-all`
def test_the_cli_imports_evaluates_and_refuses_to_resume_an_import(tmp_path):
    tiny_model(tmp_path / "m.zip", True)
    done = run_cli("import", tmp_path / "m.zip", "--task", "hover", "--out", tmp_path / "p.zip", check=True)
    assert "action mapping: actions in [-1, 1]" in done.stdout and "agilequad eval hover --model" in done.stdout
    meta = json.loads(__import__("zipfile").ZipFile(tmp_path / "p.zip").read("agilequad.json"))
    assert meta["task"] == "hover" and meta["action_mapping"]["kind"] == "normalised" and meta["imported"]["sha256"]
    assert "success rate" in run_cli("eval", "hover", "--model", tmp_path / "p.zip", "--episodes", 4, check=True).stdout
    resumed = run_cli("train", "--resume", tmp_path / "p.zip", "--out", tmp_path / "run")
    assert resumed.returncode == 2 and "was imported" in resumed.stderr and "--init-from" in resumed.stderr
    bad = run_cli("import", tmp_path / "m.zip", "--task", "hover", "--env-kwargs", "[1]", "--out", tmp_path / "q.zip")
    assert bad.returncode == 2 and "--env-kwargs must be a JSON object" in bad.stderr
