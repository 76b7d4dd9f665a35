"""SAC and TD3 through `agilequad train --algo`: the same run folders, model files, evaluation and resume as PPO."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from agilequad.errors import ConfigError
from agilequad.evaluation.evaluate import evaluate
from agilequad.evaluation.pilot import Pilot
from agilequad.models.files import load_model, open_archive
from agilequad.training.config import load_profile
from agilequad.training.train import train

SMALL = {"n_envs": 8, "learning_starts": 200, "batch_size": 64, "gradient_steps": 1, "eval_freq": 400,
         "eval_episodes": 4, "checkpoint_freq": 400, "buffer_size": 5_000, "policy_kwargs": {"net_arch": [16, 16]}, "curriculum": []}  # fmt: skip


@pytest.fixture(scope="module", params=["sac", pytest.param("td3", marks=pytest.mark.slow)])  # TD3: test-all
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param) / "run"
    train("hover", algo=request.param, overrides=dict(SMALL, n_timesteps=800), seed=3, out=out, progress=False)
    return request.param, out


def test_the_run_folder_records_the_algorithm_and_its_model_flies(run):
    algo, out = run
    assert json.loads((out / "eval.json").read_text())["num_timesteps"] == 800
    meta = open_archive(out / "model.zip").meta
    assert meta["config"]["algo"] == algo
    pilot = Pilot.load(out / "model.zip")
    obs = np.random.default_rng(0).normal(size=(5, pilot.obs_dim)).astype(np.float32)
    actions = pilot(obs)
    assert (
        actions.shape == (5, 4)
        and np.all(actions >= pilot.action_low - 1e-9)
        and np.all(actions <= pilot.action_high + 1e-9)
    )
    assert evaluate("hover", pilot, 3, 0, pilot.env_kwargs).episodes == 3


def test_the_pilot_is_the_actors_deterministic_action(run):
    """Pilot's float64 forward pass equals SB3's own deterministic predict on the normalised observation."""
    algo, out = run
    model, meta = load_model(out / "model.zip")
    pilot = Pilot.load(out / "model.zip")
    obs = np.random.default_rng(1).normal(size=(6, pilot.obs_dim)).astype(np.float32)
    sb3, _ = model.predict(pilot.normalise(obs).astype(np.float32), deterministic=True)
    assert np.allclose(pilot.actions(obs), sb3, atol=1e-5)
    assert type(model).__name__ == algo.upper()


def test_a_resumed_run_keeps_its_networks_and_counts_on(run, tmp_path):
    algo, out = run
    model, _ = load_model(out / "checkpoints" / "latest.zip")
    assert model.num_timesteps == 800
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    copy = tmp_path / "copy"
    copy.mkdir()
    for path in out.rglob("*"):
        if path.is_file() and path.name != ".lock":
            target = copy / path.relative_to(out)
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(path.read_bytes())
    train(resume=copy, extra_timesteps=160, progress=False)
    resumed, _ = load_model(copy / "model.zip")
    assert resumed.num_timesteps == 960
    # the replay buffer starts empty and learning_starts (200) counts from the resume: 160 steps of
    # refill and no update, so the networks are the checkpoint's, restored exactly
    after = resumed.policy.state_dict()
    assert all(np.array_equal(before[k].numpy(), after[k].numpy()) for k in before)


def test_the_model_file_holds_no_pickle_that_would_run(run):
    _, out = run
    with zipfile.ZipFile(out / "model.zip") as z:
        assert {"policy.pth", "actor.optimizer.pth", "critic.optimizer.pth"} <= set(z.namelist())
    open_archive(out / "model.zip")  # refuses any pickled value outside the known plain classes


@pytest.mark.parametrize(
    ("task", "algo", "message"),
    [("flip", "sac", "no SAC profile"), ("hover", "a2c", "unknown algorithm")],
)
def test_a_task_or_algorithm_without_a_profile_is_refused(task, algo, message):
    with pytest.raises(ConfigError, match=message):
        load_profile(task, "default", algo) if algo != "a2c" else train(task, algo=algo)


@pytest.mark.parametrize("algo", ["sac", "td3"])
@pytest.mark.parametrize("task", ["hover", "dive", "track"])
def test_every_off_policy_profile_builds(task, algo, tmp_path):
    from agilequad.training.train import resolve_config

    config = resolve_config(task, "default", overrides={}, seed=0, algo=algo)
    assert config["algo"] == algo and config["hyperparams"]["normalize_reward"] is False


def test_the_leaderboard_has_a_row_per_off_policy_run(tmp_path):
    from agilequad.evaluation.leaderboard import algorithm_rows

    (tmp_path / "docs").mkdir()
    trial = {"seed": 0, "final_success": 0.25, "env_steps": 1000, "wall_seconds": 60.0}
    log = {"hover": {"trials": []}, "hover-sac": {"command": "agilequad train hover --algo sac", "trials": [trial]},
           "dive-td3": {"command": "c", "trials": [trial]}}  # fmt: skip
    (tmp_path / "docs" / "time_to_success.json").write_text(json.dumps(log))
    rows = algorithm_rows("hover", tmp_path)
    assert [(r["method"], r["success"], r["env_steps"]) for r in rows] == [("SAC, seed 0", 0.25, 1000)]
