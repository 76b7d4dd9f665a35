"""rl-baselines3-zoo trains and replays our envs with our settings (``agilequad zoo-config``)."""

import json
import subprocess
import sys

import pytest
import yaml

from agilequad.tasks import TASKS
from agilequad.training.config import algorithm_keys
from tests.helpers import run_cli

ZOO_KEYS = {"n_timesteps", "n_envs", "normalize", "env_kwargs", "env_wrapper", "policy"}
"""Keys zoo's ExpManager consumes itself; the rest go to the PPO constructor."""


def test_every_task_has_a_zoo_entry_with_only_keys_zoo_knows(tmp_path):
    out = tmp_path / "zoo.yml"
    run_cli("zoo-config", "--out", out, check=True)
    table = yaml.safe_load(out.read_text())
    assert set(table) == {f"agilequad/{name}-v0" for name in (TASKS[t].env_name for t in TASKS)}
    for entry in table.values():
        assert set(entry) - ZOO_KEYS <= algorithm_keys("ppo")
        assert entry["policy"] == "agilequad.training.policy.BoundedMeanPolicy"
    assert "curriculum stages dropped" in out.read_text()  # the flip's and slalom's, said in a comment
    assert table["agilequad/Dive-v0"]["env_kwargs"]["realism"] == "realistic"


def test_zoo_config_refuses_bad_input_in_one_line(tmp_path):
    for args, message in (
        (["zoo-config", "--out", tmp_path / "x.json"], "unsupported file type .json"),
        (["zoo-config", "slalom", "--profile", "ctbr"], "slalom has no 'ctbr' profile"),
    ):
        proc = run_cli(*args)
        assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1 and message in proc.stderr


@pytest.mark.slow  # rl-zoo3 trains and enjoys: `make test-all`
def test_rl_zoo3_trains_and_enjoys_the_dive_with_our_settings(tmp_path):
    pytest.importorskip("rl_zoo3", reason="rl_zoo3 is not installed (pip install 'agilequad[zoo]')")
    conf = tmp_path / "dive.yml"
    run_cli("zoo-config", "dive", "--out", conf, check=True)
    common = ["--algo", "ppo", "--env", "agilequad/Dive-v0", "--gym-packages", "agilequad", "-f", str(tmp_path / "logs"),
              "--device", "cpu"]  # fmt: skip
    train = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.train", *common, "-conf", str(conf), "-n", "1024", "--seed", "0",
         "--eval-freq", "-1", "--hyperparams", "n_envs:4", "n_steps:64", "batch_size:128", "n_epochs:1"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert train.returncode == 0, train.stderr[-2000:]
    run = tmp_path / "logs" / "ppo" / "agilequad-Dive-v0_1"
    saved = dict(yaml.unsafe_load((run / "agilequad-Dive-v0" / "config.yml").read_text()))
    assert saved["gamma"] == 0.99 and saved["gae_lambda"] == 0.95 and saved["normalize"] is True
    assert (run / "agilequad-Dive-v0.zip").exists() and (run / "agilequad-Dive-v0" / "vecnormalize.pkl").exists()
    enjoy = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.enjoy", *common, "--exp-id", "1", "-n", "200", "--no-render", "--deterministic"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert enjoy.returncode == 0, enjoy.stderr[-2000:]
    assert "Success rate:" in enjoy.stdout and "Mean reward:" in enjoy.stdout
    for words in ("agilequad: this policy expects", "precision lowered"):  # no warning of ours, none from our config
        assert words not in enjoy.stdout + enjoy.stderr + train.stderr, words
    # The zoo route ends in agilequad's own tools: import the model, then eval it.
    model, stats = run / "agilequad-Dive-v0.zip", run / "agilequad-Dive-v0" / "vecnormalize.pkl"
    env_kwargs = json.dumps({k: v for k, v in saved["env_kwargs"].items() if k != "normalize_actions"})
    refused = run_cli("import", model, "--task", "dive", "--env-kwargs", env_kwargs, "--out", tmp_path / "pilot.zip")
    assert refused.returncode == 2 and "--trust-pickle" in refused.stderr and str(stats) in refused.stderr
    done = run_cli("import", model, "--task", "dive", "--vecnormalize", stats, "--trust-pickle",
                   "--env-kwargs", env_kwargs, "--out", tmp_path / "pilot.zip", check=True)  # fmt: skip
    assert "actions in [-1, 1] (normalised), mapped affinely to thrusts (N)" in done.stdout
    evaluated = run_cli("eval", "dive", "--model", tmp_path / "pilot.zip", "--episodes", 8, check=True)
    assert "success rate" in evaluated.stdout
