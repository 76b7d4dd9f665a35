"""Training and evaluation through the real CLI, with tiny budgets."""

import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from agilequad.envs.sb3 import QuadRotorSB3VecEnv
from agilequad.evaluation import Pilot, evaluate, evaluate_single, wilson_interval
from agilequad.models import read_meta
from tests.helpers import ROOT, TINY, cli_command, run_cli


@pytest.fixture(scope="module")
def flip_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "flip"
    run_cli("train", "flip", "--timesteps", 1500, "--out", out, *TINY, check=True)
    return out


def test_train_writes_a_complete_run_folder(flip_run):
    for name in ("config.yaml", "command.txt", "model.zip", "eval.json", "timing.json", "eval_history.json"):
        assert (flip_run / name).is_file(), name
    assert list((flip_run / "tb").rglob("events.out.tfevents.*"))
    assert (flip_run / "checkpoints" / "latest.zip").is_file()
    config = yaml.safe_load((flip_run / "config.yaml").read_text())
    assert config["task"] == "flip" and config["hyperparams"]["n_envs"] == 8
    assert "agilequad train flip" in (flip_run / "command.txt").read_text()
    meta = read_meta(flip_run / "model.zip")
    assert meta["agilequad_version"] and meta["num_timesteps"] >= 1500
    assert meta["normalisation"]["obs_rms"]["count"] > 0  # default profile normalises
    report = json.loads((flip_run / "eval.json").read_text())
    assert report["episodes"] == 100 and 0 <= report["success_rate"] <= 1
    assert len(json.loads((flip_run / "eval_history.json").read_text())) >= 1


def test_resume_continues_the_timestep_counter(flip_run, tmp_path):
    before = read_meta(flip_run / "model.zip")["num_timesteps"]
    run_cli("train", "--resume", flip_run, "--timesteps", 600, *TINY[4:], check=True)
    after = read_meta(flip_run / "model.zip")["num_timesteps"]
    assert after >= before + 600
    assert after - before < 600 + 8 * 32  # at most one extra rollout
    assert len((flip_run / "command.txt").read_text().splitlines()) == 2


def test_eval_prints_the_table_and_writes_json(flip_run, tmp_path):
    out = tmp_path / "eval.json"
    proc = run_cli("eval", "flip", "--model", flip_run / "model.zip", "--episodes", 20, "--json", out, check=True)
    assert "success rate" in proc.stdout and "95 % CI" in proc.stdout and "max |pitch|" in proc.stdout
    data = json.loads(out.read_text())
    for key in ("success_rate", "success_ci95", "mean_return", "metrics", "per_episode", "episodes"):
        assert key in data
    assert data["episodes"] == 20 and len(data["per_episode"]) == 20
    assert data["success_ci95"] == pytest.approx(wilson_interval(data["successes"], 20), rel=1e-11)  # 12 digits
    assert data["env_kwargs"]["recover"] is True


@pytest.mark.parametrize("task", ["dive", pytest.param("slalom", marks=pytest.mark.slow)])  # the slalom: test-all
def test_train_and_eval_other_tasks(task, tmp_path):
    out = tmp_path / task
    run_cli("train", task, "--timesteps", 1000, "--out", out, *TINY, check=True)
    assert (out / "model.zip").is_file() and (out / "eval.json").is_file()
    proc = run_cli("eval", task, "--model", out / "model.zip", "--episodes", 10, check=True)
    assert "success rate" in proc.stdout


def test_report_profile_uses_the_report_setup(tmp_path):
    out = tmp_path / "report"
    run_cli("train", "dive", "--profile", "report", "--timesteps", 300, "--out", out, "--hp", "n_steps=256",
            "--hp", "eval_freq=100000", "--no-progress", check=True)  # fmt: skip
    hp = yaml.safe_load((out / "config.yaml").read_text())["hyperparams"]
    assert hp["n_envs"] == 1 and hp["batch_size"] == 64 and hp["learning_rate"] == 3e-4
    assert hp["gamma"] == 0.99 and hp["gae_lambda"] == 0.95 and hp["ent_coef"] == 0.0
    assert hp["reward_variant"] == "report" and hp["normalize"] is False


@pytest.mark.slow  # a training interrupted and resumed: `make test-all`
def test_sigint_leaves_a_checkpoint_that_resume_continues(tmp_path):
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(
        cli_command("train", "slalom", "--timesteps", 10_000_000, "--out", out, *TINY),
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    deadline = time.time() + 120
    while not list(out.glob("checkpoints/step-*.zip")) and time.time() < deadline:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "checkpoint saved" in stderr and "--resume" in stderr
    assert not list(out.glob("checkpoints/.*"))  # no temporary files left behind
    latest = out / "checkpoints" / "latest.zip"
    steps = read_meta(latest)["num_timesteps"]
    Pilot.load(latest)  # loadable
    run_cli("train", "--resume", out, "--timesteps", 300, *TINY[4:], check=True)
    assert read_meta(out / "model.zip")["num_timesteps"] >= steps + 300


@pytest.mark.parametrize(
    "args,message",
    [
        (["train", "loop"], "unknown task 'loop'"),
        (["eval", "hoover", "--model", "x.zip"], "unknown task 'hoover'"),
        (
            ["train", "dive", "--reward-variant", "roll", "--out", "/tmp/agq-never"],
            "unknown reward variant 'roll' for dive",
        ),
        (
            ["train", "flip", "--hp", "env_kwargs={recovr: true}", "--out", "/tmp/agq-never"],
            "unknown flip option(s) recovr",
        ),
        (["train", "flip", "--timesteps", "0"], "must be a positive integer"),
        (["train", "flip", "--timesteps", "-5"], "must be a positive integer"),
        (
            ["train", "flip", "--hp", "learning_rat=1e-3", "--out", "/tmp/agq-never"],
            "unknown hyperparameter 'learning_rat'",
        ),
        (["eval", "flip", "--model", "/nonexistent/model.zip"], "model file not found"),
        (["train", "flip", "--hp", "curriculum=[{until: 0}]"], "'until' must be an integer above 0"),
        (["train", "flip", "--hp", "curriculum=[{until: 9, recover: true}]"], "curriculum stage 1 must be a mapping"),
    ],
)
def test_user_errors_exit_non_zero_with_one_line(args, message):
    proc = run_cli(*args)
    assert proc.returncode != 0
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr


def test_corrupt_model_file(tmp_path):
    bad = tmp_path / "model.zip"
    bad.write_bytes(b"PK\x03\x04 this is not a real zip")
    proc = run_cli("eval", "dive", "--model", bad)
    assert proc.returncode != 0 and "corrupt" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_model_for_another_task(flip_run):
    proc = run_cli("eval", "dive", "--model", flip_run / "model.zip")
    assert proc.returncode != 0
    assert "trained for task 'flip', not 'dive'" in proc.stderr


def _random_pilot(task, tmp_path):
    from stable_baselines3 import PPO

    from agilequad.models import save_model

    venv = QuadRotorSB3VecEnv(task, 2)
    model = PPO("MlpPolicy", venv, seed=0, device="cpu", policy_kwargs={"log_std_init": -1.0})
    path = save_model(model, tmp_path / f"{task}.zip", {"task": task, "obs_dim": venv.task.obs_dim, "env_kwargs": {},
                                                      "num_timesteps": 0, "config": {}})  # fmt: skip
    return Pilot.load(path)


@pytest.mark.parametrize("task", ["flip", "dive", "slalom"])
def test_batched_evaluation_equals_single_env_evaluation(task, tmp_path):
    pilot = _random_pilot(task, tmp_path)
    batched = evaluate(task, pilot, episodes=12, seed=500).to_dict(per_episode=True)
    single = evaluate_single(task, pilot, episodes=12, seed=500).to_dict(per_episode=True)
    # The env side is bit-identical (test_envs); torch's float32 matmul rounds a batch of 12 and
    # a batch of 1 differently in the last bits, so numbers agree to 1e-4, outcomes exactly.
    for b, s in zip(batched["per_episode"], single["per_episode"], strict=True):
        assert (b["seed"], b["success"], b["length"]) == (s["seed"], s["success"], s["length"])
        for key, value in b.items():
            if value is None or s[key] is None:  # undefined metric (e.g. no flip time)
                assert value is s[key], key
            else:
                assert value == pytest.approx(s[key], rel=1e-4, abs=1e-6), key
    assert batched["successes"] == single["successes"]
    assert batched["success_ci95"] == single["success_ci95"]
    assert batched["mean_return"] == pytest.approx(single["mean_return"], rel=1e-4)


def test_wilson_interval_known_values():
    lo, hi = wilson_interval(95, 100)
    assert lo == pytest.approx(0.88829, abs=1e-4) and hi == pytest.approx(0.97847, abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0
    assert np.isclose(sum(wilson_interval(50, 100)), 1.0)


def test_resume_applies_changed_ppo_settings(flip_run, tmp_path):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(flip_run, run)
    run_cli("train", "--resume", run, "--timesteps", 300, *TINY[4:], "--hp", "n_epochs=3", "--hp", "learning_rate=1e-4",
            check=True)  # fmt: skip
    from agilequad.models import load_model

    model, meta = load_model(run / "model.zip")
    # A learning rate given on the command line applies to every stage, the curriculum's too.
    assert model.n_epochs == 3 and model.lr_schedule(1.0) == pytest.approx(1e-4)
    assert meta["config"]["hyperparams"]["n_epochs"] == 3


def test_curriculum_switches_env_options_at_its_stage_end(tmp_path):
    stage = "curriculum=[{until: 512, reward_variant: roll, env_kwargs: {recover: false}}]"
    proc = run_cli("train", "flip", "--timesteps", 1500, "--out", tmp_path / "run", *TINY, "--hp", stage, check=True)
    switches = [line for line in proc.stderr.splitlines() if line.startswith("curriculum: from step")]
    assert len(switches) == 1 and "'recover': True" in switches[0] and "'reward_variant': 'default'" in switches[0]
    step = int(switches[0].split()[3].rstrip(","))
    assert 512 <= step < 512 + 8 * 32  # the first rollout that reaches the stage end finishes it
    meta = read_meta(tmp_path / "run" / "model.zip")
    assert meta["env_kwargs"]["recover"] is True  # evaluated on the task itself


def test_stage_at_picks_the_stage_by_env_steps():
    from agilequad.training.config import load_profile
    from agilequad.training.train import stage_at

    hp = load_profile("flip")
    first, main = stage_at(hp, 0), stage_at(hp, hp["n_timesteps"] - 1)
    assert first["reward_variant"] == "roll"
    own = hp["curriculum"][0]["env_kwargs"]
    assert own["recover"] is False
    assert first["env_kwargs"] == {**hp["env_kwargs"], **own}  # the run's options, updated with its own
    assert first["realism"] == "none" and first["learning_rate"] == 3e-4
    assert main["reward_variant"] == "default" and main["env_kwargs"]["recover"] is True
    assert main["realism"] == "realistic" and main["learning_rate"] == 1e-4
    second = stage_at(hp, first["until"])
    assert second["env_kwargs"]["recover"] is True and second["realism"] == "none"
    assert stage_at(hp, second["until"]) == main and stage_at(hp, first["until"] - 1) == first
    short = {**hp, "n_timesteps": 1000}  # a run shorter than its curriculum ends inside it
    assert stage_at(short, 0) == {**first, "until": 1000} == stage_at(short, 5000)


@pytest.mark.slow  # two trainings across a stage end: `make test-all`
def test_resume_inside_the_curriculum_finishes_the_stage_then_switches(tmp_path):
    stage = "curriculum=[{until: 1024, reward_variant: roll, env_kwargs: {recover: false}}]"
    run = tmp_path / "run"
    first = run_cli("train", "flip", "--timesteps", 512, "--out", run, *TINY, "--hp", stage, check=True)
    assert "curriculum: from step" not in first.stderr  # ended inside the first stage
    before = read_meta(run / "model.zip")["num_timesteps"]
    assert before < 1024
    proc = run_cli("train", "--resume", run, "--timesteps", 1024, *TINY[4:], check=True)
    switches = [line for line in proc.stderr.splitlines() if line.startswith("curriculum: from step")]
    assert len(switches) == 1
    after = read_meta(run / "model.zip")["num_timesteps"]
    assert before + 1024 <= after < before + 1024 + 8 * 32


def test_tensorboard_shows_each_reward_terms_episode_sum(flip_run):
    from agilequad.figures.plots import read_scalars

    tags = {t for t in read_scalars(flip_run) if t.startswith("rollout/reward_terms/")}
    # The run's curriculum starts with the plain flip's reward ("roll"): its active terms appear.
    assert {"rollout/reward_terms/progress_gain", "rollout/reward_terms/crash", "rollout/reward_terms/position"} <= tags


def test_model_records_its_action_mapping(flip_run):
    meta = read_meta(flip_run / "model.zip")
    max_thrust = pytest.approx(3 * 0.5 * 9.81 / 4)
    assert meta["action_mapping"] == {"kind": "normalised", "max_thrust_n": max_thrust, "action_mode": "thrust",
                                      "low": [0.0] * 4, "high": [max_thrust] * 4}  # fmt: skip


def test_train_restores_torch_threads(tmp_path):
    import torch

    from agilequad.training.train import train

    before = torch.get_num_threads()
    overrides = {"n_envs": 8, "n_steps": 32, "batch_size": 128, "n_epochs": 1, "eval_freq": 10_000,
                 "checkpoint_freq": 10_000}  # fmt: skip
    train("hover", overrides=overrides, out=tmp_path / "run", extra_timesteps=256, progress=False,
          torch_threads=1 if before != 1 else 2, command=["agilequad", "train", "hover"])  # fmt: skip
    assert torch.get_num_threads() == before


def test_reward_variants_are_the_tasks_own():
    from agilequad.training.train import ConfigError, resolve_config

    assert (
        resolve_config("flip", "default", overrides={"reward_variant": "roll"}, seed=0)["hyperparams"]["reward_variant"]
        == "roll"
    )
    with pytest.raises(ConfigError, match="unknown reward variant 'roll' for slalom"):
        resolve_config("slalom", "default", overrides={"reward_variant": "roll"}, seed=0)
    with pytest.raises(ConfigError, match="hover has no 'report' profile"):
        resolve_config("hover", "report", overrides={}, seed=0)


def test_only_user_errors_become_one_line(monkeypatch, capsys):
    import agilequad.cli.app as cli_main
    from agilequad.cli.app import CLIError

    def user_mistake(args):
        raise CLIError("you did this")

    def bug(args):
        raise ValueError("a bug in agilequad")

    parser = cli_main.build_parser()
    for func, expected in ((user_mistake, 2), (bug, None)):
        monkeypatch.setattr(cli_main, "build_parser", lambda func=func: _with_func(parser, func))
        if expected is None:
            with pytest.raises(ValueError, match="a bug"):
                cli_main.main(["eval", "dive"])
        else:
            assert cli_main.main(["eval", "dive"]) == expected
            assert capsys.readouterr().err.strip() == "agilequad: error: you did this"


def _with_func(parser, func):
    class Wrapped:
        def parse_known_args(self, argv):
            args, extras = parser.parse_known_args(argv)
            args.func = func
            return args, extras

    return Wrapped()


def test_timesteps_rounding_is_stated_and_recorded(tmp_path):
    proc = run_cli("train", "hover", "--timesteps", 300, "--out", tmp_path / "run", *TINY, check=True)
    assert "training to 512 env-steps: 300 rounded up to whole rollouts of 8 drones x 32 steps = 256" in proc.stdout
    config = yaml.safe_load((tmp_path / "run" / "config.yaml").read_text())
    assert config["n_timesteps_effective"] == 512 and config["hyperparams"]["n_timesteps"] == 300
    assert read_meta(tmp_path / "run" / "model.zip")["num_timesteps"] == 512


@pytest.mark.parametrize(
    "args,message",
    [
        (["train", "dive", "--out", "FILE"], "is a file; give a folder"),
        (["eval", "dive", "--json", "DIR"], "is a folder; give a file name"),
        (["plot", "dive", "--out", "FILE"], "is a file; give a folder"),
        (["plot-training", "DIR", "--out", "DIR/curves.txt"], "unsupported file type .txt"),
        (["video", "dive", "--out", "DIR/dive.avi"], "unsupported file type .avi"),
        (["video", "dive", "--out", "FILE/dive.mp4"], "is a file, not a folder"),
        (["demo", "--out", "FILE"], "is a file; give a folder"),
        (["robustness", "dive", "--plot", "DIR"], "is a folder; give a file name"),
        (["eval", "dive", "--episods", "3"], "see `agilequad eval --help`"),
    ],
)
def test_output_paths_are_checked_before_any_work(args, message, tmp_path):
    (tmp_path / "file").write_text("x")
    args = [a.replace("FILE", str(tmp_path / "file")).replace("DIR", str(tmp_path)) for a in args]
    proc = run_cli(*args, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and message in lines[0], proc.stderr


def test_a_plainly_loaded_policy_warns_in_one_line_and_load_pilot_flies(recwarn):
    import gymnasium as gym
    from stable_baselines3 import PPO

    import agilequad
    from agilequad.pilots import pilot_path

    model = PPO.load(pilot_path("hover"), device="cpu")
    with pytest.warns(UserWarning, match=r"agilequad\.load_pilot\(path\)"):
        model.predict(np.zeros((1, *model.observation_space.shape), np.float32))
    pilot = agilequad.load_pilot("hover")
    env = gym.make("agilequad/Hover-v0", **pilot.env_kwargs)
    obs, _ = env.reset(seed=1_000_000)
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(pilot(obs[None])[0].astype(np.float32))
        done = terminated or truncated
    assert info["is_success"]  # the card's first evaluation episode succeeds
    with pytest.raises(ValueError, match="no bundled pilot 'hoover'"):
        agilequad.load_pilot("hoover")


def test_init_from_starts_a_run_from_another_pilots_weights(tmp_path):
    import torch

    from agilequad.models import load_model
    from agilequad.pilots import pilot_path

    run = tmp_path / "run"
    run_cli("train", "hover", "--init-from", "hover", "--timesteps", 256, "--out", run, *TINY,
            "--hp", "learning_rate=1e-12", check=True)  # fmt: skip
    config = yaml.safe_load((run / "config.yaml").read_text())
    assert config["init_from"]["task"] == "hover" and len(config["init_from"]["sha256"]) == 64
    new, _ = load_model(run / "model.zip")
    old, old_meta = load_model(pilot_path("hover"))
    for (name, a), b in zip(new.policy.state_dict().items(), old.policy.state_dict().values()):
        assert torch.allclose(a, b, atol=1e-6), name
    bad = run_cli("train", "flip", "--init-from", "hover", "--timesteps", 256, "--out", tmp_path / "bad", *TINY)
    lines = bad.stderr.strip().splitlines()
    assert bad.returncode == 2 and len(lines) == 1 and "does not fit this run's" in lines[0]
    # An exploration std asked for replaces the source's (the rest of its weights stay).
    hp = old_meta["config"]["hyperparams"]["policy_kwargs"]
    run_cli("train", "hover", "--init-from", "hover", "--timesteps", 256, "--out", tmp_path / "std", *TINY,
            "--hp", "learning_rate=1e-12", "--hp", f"policy_kwargs={{log_std_init: -3.0, net_arch: {hp['net_arch']}}}",
            check=True)  # fmt: skip
    quiet, _ = load_model(tmp_path / "std" / "model.zip")
    assert torch.allclose(quiet.policy.log_std, torch.full_like(quiet.policy.log_std, -3.0), atol=1e-6)
    assert torch.allclose(quiet.policy.action_net[0].weight, old.policy.action_net[0].weight, atol=1e-6)


def _widened_from_hover(tmp_path, **options):
    """A run from the bundled hover pilot with its options plus ``options`` (a wider observation),
    at a learning rate too small to move it; its batch after 5 steps the source flew, and the
    number of the source's entries (at the observation's start)."""
    import yaml

    from agilequad.envs import make_batch
    from agilequad.evaluation import load_pilot

    run, kwargs = tmp_path / "run", {"action_history": 2, "error_integral": True, **options}
    run_cli("train", "hover", "--init-from", "hover", "--hp", f"env_kwargs={yaml.safe_dump(kwargs, default_flow_style=True)}",
            "--timesteps", 256, "--out", run, *TINY, "--hp", "learning_rate=1e-12", check=True)  # fmt: skip
    widened, source = Pilot.load(run / "model.zip"), load_pilot("hover")
    sim = make_batch("hover", 6, **kwargs)
    sim.seed(list(range(6)))
    sim.reset()
    own = source.obs_dim
    for _ in range(5):  # new entries unlike the present observation
        sim.step(source(sim.obs[:, :own]))
    # The new entries weigh 0; only the rollouts' update of the statistics moves it.
    np.testing.assert_allclose(widened(sim.obs), source(sim.obs[:, :own]), atol=1e-3)
    assert widened.obs_dim == sim.obs_dim
    return sim, own


def test_init_from_with_a_longer_observation_history_starts_flying_as_the_source(tmp_path):
    from agilequad.training.train import input_map

    sim, own = _widened_from_hover(tmp_path, observation_history=3)
    d, start = sim.task.obs_dim, sim._past_start
    assert sim.obs_dim == own + 3 * d and start == own
    assert not np.allclose(sim.obs[:, start : start + d], sim.obs[:, :d])
    # The map: the source's entries in place, the new ones (-1) after its own earlier observations.
    meta = {"obs_dim": start + d, "env_kwargs": {"observation_history": 1}}
    inputs = input_map(meta, sim)
    np.testing.assert_array_equal(inputs[: start + d], np.arange(start + d))
    assert (inputs[start + d :] == -1).all() and len(inputs) == sim.obs_dim
    assert input_map({"obs_dim": sim.obs_dim, "env_kwargs": {"observation_history": 3}}, sim) is None


def test_init_from_with_observation_filters_starts_flying_as_the_source(tmp_path):
    from agilequad.training.train import input_map, widened_statistics

    sim, own = _widened_from_hover(tmp_path, observation_filters=[0.1, 0.5])
    d, start = sim.task.obs_dim, sim._past_end
    assert start == own and sim.obs_dim == start + 2 * (d + 4)
    assert not np.allclose(sim.obs[:, start : start + d], sim.obs[:, :d])
    meta = {"obs_dim": start, "env_kwargs": {"action_history": 2}}
    inputs = input_map(meta, sim)
    np.testing.assert_array_equal(inputs[:start], np.arange(start))
    assert (inputs[start:] == -1).all() and len(inputs) == sim.obs_dim
    # A moving average starts with the statistics of what it averages: the observation, the command.
    rms = {"mean": list(range(start)), "var": [1.0] * start}
    mean = widened_statistics({"obs_rms": rms}, inputs, sim)["obs_rms"]["mean"]
    assert mean[start : start + d + 4] == list(range(d + 4)) == mean[start + d + 4 :]
    other = {"obs_dim": sim.obs_dim, "env_kwargs": {"action_history": 2, "observation_filters": [0.2, 0.5]}}
    assert input_map(other, sim) is None


def test_init_from_with_airframe_features_starts_flying_as_the_source(tmp_path):
    from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES as N
    from agilequad.training.train import input_map, widened_statistics

    sim, own = _widened_from_hover(tmp_path, airframe_observation=True)
    start = sim._features_start
    assert start == own and sim.obs_dim == own + N
    assert np.abs(sim.obs[:, start:]).max() > 0.1  # the features are there, and weigh nothing
    meta = {"obs_dim": own, "env_kwargs": {"action_history": 2}}
    inputs = input_map(meta, sim)
    np.testing.assert_array_equal(inputs[:own], np.arange(own))
    assert (inputs[own:] == -1).all() and len(inputs) == sim.obs_dim
    # A feature starts at mean 0 and variance 1; the source's entries keep their statistics.
    stats = widened_statistics({"obs_rms": {"mean": [5.0] * own, "var": [4.0] * own}}, inputs, sim)["obs_rms"]
    assert stats["mean"] == [5.0] * own + [0.0] * N and stats["var"] == [4.0] * own + [1.0] * N
    assert input_map({"obs_dim": sim.obs_dim, "env_kwargs": {"airframe_observation": True}}, sim) is None


def test_airframe_features_widen_a_dial_pilot_before_its_dial():
    from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES as N
    from agilequad.envs import make_batch
    from agilequad.training.train import input_map

    sim = make_batch("dive", 2, airframe_observation=True, aggressiveness="random")
    own = sim.obs_dim - N
    inputs = input_map({"obs_dim": own, "env_kwargs": {"aggressiveness": "random"}}, sim)
    np.testing.assert_array_equal(inputs, [*range(own - 1), *[-1] * N, own - 1])


def test_initial_action_hover_starts_the_policy_mean_at_the_vehicles_hover(tmp_path):
    import torch

    from agilequad.dynamics.vehicles import VEHICLES
    from agilequad.envs.actions import action_to_normalised
    from agilequad.models import load_model

    run = tmp_path / "run"
    run_cli("train", "hover", "--profile", "ctbr", "--vehicle", "racer5", "--timesteps", 256, "--out", run, *TINY,
            "--hp", "learning_rate=1e-12", "--hp", "initial_action=hover", check=True)  # fmt: skip
    model, meta = load_model(run / "model.zip")
    with torch.no_grad():
        mean = model.policy.get_distribution(torch.zeros(1, meta["obs_dim"])).distribution.mean[0].numpy()
    low, high = meta["action_mapping"]["low"], meta["action_mapping"]["high"]
    weight = VEHICLES["racer5"].hover_thrust_n * 4.0
    hover = action_to_normalised(np.array([weight, 0.0, 0.0, 0.0]), low, high)
    assert hover[0] < -0.6  # the box's middle would be 3.1 times the weight
    np.testing.assert_allclose(mean, hover, atol=0.05)
    bad = run_cli("train", "hover", "--algo", "sac", "--hp", "initial_action=hover", "--out", tmp_path / "bad")
    assert bad.returncode == 2 and "initial_action" in bad.stderr.strip().splitlines()[-1]


def test_trained_models_step_adam_fused(flip_run):
    from agilequad.models import load_model

    model, _ = load_model(flip_run / "model.zip")
    assert all(group["fused"] for group in model.policy.optimizer.param_groups)
