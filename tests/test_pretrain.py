"""Scripted teachers and behaviour cloning before PPO (a profile's ``pretrain``)."""

import json
import re

import numpy as np
import pytest
import torch

from agilequad.envs.factory import make_batch
from agilequad.errors import ConfigError
from agilequad.tasks.hover import C_CRASHED
from agilequad.training.config import check_pretrain, pretrain_stages, validate
from agilequad.training.pretrain import _losses, failed_samples
from agilequad.training.teachers import make_teacher
from tests.helpers import TINY, run_cli

CTBR = {"action_mode": "ctbr", "control_rate_hz": 50, "recover": True}


def _teacher_success(n=32, **options) -> float:
    sim = make_batch("flip", n, **CTBR, **options)
    teacher = make_teacher("ctbr-flip", sim)
    sim.seed(list(range(n)))
    sim.reset()
    done, success = np.zeros(n, bool), np.zeros(n, bool)
    for _ in range(sim.max_episode_steps):
        sim.step(teacher(sim.obs))
        ended = (sim.terminated | sim.truncated) & ~done
        success |= ended & sim.success
        done |= ended
        if done.all():
            break
    return success.mean()


@pytest.mark.parametrize("options", [{}, {"axis": "pitch", "direction": -1}, {"turns": 2}])
def test_the_ctbr_teacher_flies_the_flip_variants_on_the_nominal_vehicle(options):
    assert _teacher_success(**options) >= 0.95


def test_the_ctbr_teacher_refuses_the_thrust_mode():
    with pytest.raises(ConfigError, match="ctbr action mode"):
        make_teacher("ctbr-flip", make_batch("flip", 1))


def test_pretrain_settings_are_checked():
    assert check_pretrain({"teacher": "ctbr-flip", "steps": 10})["epochs"] > 0
    for bad, message in [
        ({"steps": 10}, "'teacher' and 'steps'"),
        ({"teacher": "nobody", "steps": 10}, "unknown teacher 'nobody'"),
        ({"teacher": "ctbr-flip", "steps": 0}, "steps must be a positive integer"),
        ({"teacher": "ctbr-flip", "steps": 10, "epoch": 3}, "unknown pretrain key(s) epoch"),
        ({"teacher": "ctbr-flip", "steps": 10, "action_noise": -1}, "action_noise must be a number >= 0"),
        ({"teacher": "ctbr-flip", "steps": 10, "dagger_rounds": -1}, "dagger_rounds must be a whole number >= 0"),
        ({"teacher": "ctbr-flip", "steps": 10, "dagger_beta": 1.0}, "dagger_beta must be a number in [0, 1)"),
        ({"teacher": "ctbr-flip", "steps": 10, "failure_weight": 0.5}, "failure_weight must be a number >= 1"),
        (
            {"teacher": "ctbr-flip", "steps": 10, "teacher_flies_first": "no"},
            "teacher_flies_first must be true or false",
        ),
    ]:
        with pytest.raises(ConfigError, match=re.escape(message)):
            check_pretrain(bad)


def test_the_samples_of_failed_episodes_are_the_steps_up_to_their_end():
    # Drone 0: an episode failed at step 1, then one won at step 3. Drone 1: one won at step 0, then
    # one failed at step 2, then one still running. Drone 2: nothing ended.
    dones = np.array([[0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 0]], bool)
    won = np.array([[0, 1, 0], [0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0]], bool)
    failed = failed_samples(dones, won)
    assert failed[:, 0].tolist() == [True, True, False, False, False]
    assert failed[:, 1].tolist() == [False, True, True, False, False]
    assert not failed[:, 2].any()


def test_failed_samples_weigh_more_in_the_action_loss():
    policy = _clone_policy()
    x = torch.randn(6, policy.observation_space.shape[0])
    y, ret, mask = torch.zeros(6, 4), torch.zeros(6), torch.ones(6)
    with torch.no_grad():
        plain, _ = _losses(policy, x, y, ret, mask)
        even, _ = _losses(policy, x, y, ret, mask, torch.full((6,), 3.0))
        one, _ = _losses(policy, x, y, ret, mask, torch.tensor([1.0, 0, 0, 0, 0, 0]))
        first, _ = _losses(policy, x[:1], y[:1], ret[:1], mask[:1])
    assert float(even) == pytest.approx(float(plain)) and float(one) == pytest.approx(float(first))
    assert float(one) != pytest.approx(float(plain))


def _clone_policy():
    import gymnasium as gym
    from stable_baselines3.common.policies import ActorCriticPolicy

    space = gym.spaces.Box(-1.0, 1.0, (5,), np.float32)
    torch.manual_seed(0)
    return ActorCriticPolicy(space, gym.spaces.Box(-1.0, 1.0, (4,), np.float32), lambda _: 1e-3)


def test_the_smoothness_term_makes_the_fit_answer_less_to_small_changes_of_its_input():
    from types import SimpleNamespace

    from agilequad.training.pretrain import _fit

    rng = np.random.default_rng(0)
    x = rng.standard_normal((512, 5)).astype(np.float32)
    labels = np.tanh(3.0 * np.sin(4.0 * x[:, :4])).astype(np.float32)  # a wiggly target
    returns, valid = np.zeros(512, np.float32), np.ones(512, bool)

    def swing(smoothness):
        policy = _clone_policy()
        model = SimpleNamespace(policy=policy)
        spec = check_pretrain({"teacher": "airframe-hover", "steps": 1, "batch_size": 64, "learning_rate": 3e-3,
                               "smoothness": smoothness, "smoothness_noise": 0.2})  # fmt: skip
        _fit(model, torch.as_tensor(x), labels, returns, valid, None, spec, 0, 30)
        probe = torch.as_tensor(x[:128])
        with torch.no_grad():
            here = policy.get_distribution(probe).distribution.mean
            there = policy.get_distribution(probe + 0.2 * torch.randn(probe.shape)).distribution.mean
        return float(((here - there) ** 2).mean())

    assert swing(10.0) < 0.5 * swing(0.0)
    with pytest.raises(ConfigError, match="smoothness must be a number >= 0"):
        check_pretrain({"teacher": "airframe-hover", "steps": 1, "smoothness": -1})


def test_a_stage_too_large_for_the_memory_stops_before_it_flies(monkeypatch):
    import agilequad.training.pretrain as pretrain

    spec = check_pretrain({"teacher": "airframe-hover", "steps": 2_000_000, "dagger_rounds": 4})
    # 5 rounds of 2M samples, each held once, raw, as float32, and its labels and flags twice.
    assert pretrain.sample_bytes(spec, 256, 387) == 5 * 2_000_128 * (4 * 387 + 44)
    monkeypatch.setattr(pretrain, "physical_memory", lambda: 16 * 2**30)
    with pytest.raises(ConfigError, match=r"need 14\.8 GiB, more than 80 % of this machine's 16\.0 GiB"):
        pretrain._check_memory(spec, 256, 387)
    pretrain._check_memory({**spec, "steps": 1_000_000}, 256, 387)  # 7.4 GiB: flies


def test_a_fit_reads_the_raw_samples_normalised_a_batch_at_a_time():
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from agilequad.training.pretrain import _Normalised

    venv = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), clip_obs=2.0)
    rng = np.random.default_rng(0)
    venv.obs_rms.mean, venv.obs_rms.var = rng.standard_normal(3), rng.random(3) + 0.01
    raw = (5.0 * rng.standard_normal((50, 3))).astype(np.float32)
    rows = np.array([7, 0, 49, 7])
    batch = _Normalised(venv, raw)[rows]
    assert batch.dtype == torch.float32 and len(_Normalised(venv, raw)) == 50
    np.testing.assert_array_equal(batch.numpy(), venv.normalize_obs(raw[rows]))  # to the bit, clipped at 2
    assert batch.abs().max() == 2.0
    plain = _Normalised(DummyVecEnv([lambda: gym.make("Pendulum-v1")]), raw)  # no statistics: the raw samples
    assert torch.equal(plain[rows], torch.as_tensor(raw[rows]))


def test_pretrain_stages_are_a_mapping_or_a_list_and_no_ppo_needs_one():
    stage = {"teacher": "airframe-hover", "steps": 10}
    assert pretrain_stages(stage) == [check_pretrain(stage)]
    assert [s["steps"] for s in pretrain_stages([stage, {**stage, "steps": 20}])] == [10, 20]
    with pytest.raises(ConfigError, match="non-empty list"):
        pretrain_stages([])
    with pytest.raises(ConfigError, match="unknown teacher 'nobody'"):
        pretrain_stages([stage, {"teacher": "nobody", "steps": 5}])
    validate({"n_timesteps": 0, "pretrain": [stage]})
    with pytest.raises(ConfigError, match="n_timesteps 0 .* needs a pretrain"):
        validate({"n_timesteps": 0})


def test_a_staged_pretrain_without_ppo_saves_the_clone_and_resumes_with_the_stages_left(tmp_path):
    run, stage = tmp_path / "run", "{teacher: airframe-hover, steps: 512, epochs: 1}"
    common = ["--hp", "eval_episodes=4", "--no-progress", "--n-envs", "8"]
    proc = run_cli("train", "hover", "--profile", "generalist-student", "--out", run, *common,
                   "--hp", f"pretrain=[{stage}]", check=True)  # fmt: skip
    first = json.loads((run / "pretrain.json").read_text())
    assert len(first) == 1 and first[0]["env_steps"] == 512 and "pretrain (stage" not in proc.stderr
    assert json.loads((run / "eval.json").read_text())["num_timesteps"] == 0  # no PPO after the clone
    # Resumed with a second stage (as after an interruption between stages): only that one is flown,
    # here by the policy from its first round.
    weighted = stage.replace("}", ", failure_weight: 4, dagger_rounds: 1, teacher_flies_first: false}")
    proc = run_cli("train", "--resume", run, "--hp", f"pretrain=[{stage}, {weighted}]", check=True)
    both = json.loads((run / "pretrain.json").read_text())
    assert len(both) == 2 and both[0] == first[0] and "pretrain (stage 2 of 2): 1,024 env-steps" in proc.stderr
    assert (
        all(0.0 <= r["failed_share"] <= 1.0 for r in both[1]["rounds"]) and "failed_share" not in first[0]["rounds"][0]
    )
    flown = [(r["flown_by"], r["teacher_share"]) for r in both[1]["rounds"]]
    assert flown == [("policy", 0.0), ("policy", 0.0)] and both[1]["teacher_success_rate"] is None
    assert re.search(r"labelling the policy's flights from the first round; DAgger round 0: the policy \d", proc.stderr)
    assert "stage 1 of 2" not in proc.stderr
    proc = run_cli("train", "--resume", run)
    assert proc.returncode != 0 and "already has 0 steps" in proc.stderr


@pytest.mark.slow  # a cloned teacher, then PPO: `make test-all`
def test_train_clones_the_teacher_before_ppo(tmp_path):
    run = tmp_path / "run"
    pretrain = (
        "pretrain={teacher: ctbr-flip, steps: 16384, epochs: 8, batch_size: 512, dagger_rounds: 2, dagger_epochs: 2,"
        " dagger_beta: 0.5}"
    )
    proc = run_cli("train", "flip", "--profile", "ctbr", "--timesteps", 256, "--out", run, *TINY, "--hp", pretrain,
                   "--hp", "realism=none", check=True)  # fmt: skip
    summary = json.loads((run / "pretrain.json").read_text())
    assert summary["env_steps"] == 3 * 16384 and summary["teacher_episodes"] > 0
    assert [r["flown_by"] for r in summary["rounds"]] == ["teacher", "policy", "policy"]
    assert [r["teacher_share"] for r in summary["rounds"]] == [1.0, 0.5, 0.25]
    first = summary["rounds"][0]
    assert first["action_mse"] < 0.3 * first["action_mse_before"], summary
    assert "pretrain: 49,152 env-steps (teacher 'ctbr-flip': " in proc.stderr and "DAgger round 1" in proc.stderr
    assert (run / "model.zip").exists()


def test_a_bad_teacher_is_one_line_before_any_run(tmp_path):
    proc = run_cli("train", "flip", "--out", tmp_path / "run", "--hp", "pretrain={teacher: nobody, steps: 5}")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode != 0 and len(lines) == 1 and "unknown teacher 'nobody'" in lines[0], proc.stderr


def test_a_pilot_told_the_airframe_teaches_a_student_env_without_it(tmp_path):
    from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES
    from agilequad.evaluation import load_pilot

    kwargs = "vehicle: any, action_mode: command, control_rate_hz: 100, action_history: 2"
    run_cli("train", "hover", "--timesteps", 256, "--out", tmp_path / "teacher", *TINY, "--hp", "curriculum=[]",
            "--hp", "realism=none", "--hp", f"env_kwargs={{{kwargs}, airframe_observation: true}}", check=True)  # fmt: skip
    path = str(tmp_path / "teacher" / "model.zip")
    student = make_batch("hover", 4, vehicle="any", action_mode="command", control_rate_hz=100, action_history=2)
    student.seed([0, 1, 2, 3])
    student.reset()
    teacher = make_teacher("pilot", student, path=path)
    told = np.concatenate([student.obs, student._airframe_features(np.arange(4))], axis=1)
    assert told.shape[1] == student.obs_dim + N_AIRFRAME_FEATURES
    np.testing.assert_array_equal(teacher(student.obs), load_pilot(path)(told))
    for wrong in ({"action_history": 3}, {"action_history": 2, "airframe_observation": True}):
        sim = make_batch("hover", 1, vehicle="any", action_mode="command", control_rate_hz=100, **wrong)
        with pytest.raises(ConfigError, match="teaches a student env without it|do not fit the student env"):
            make_teacher("pilot", sim, path=path)


def _fly_hover_teacher(vehicle, realism=None, seeds=range(32), **settings):
    """The batch after the airframe-hover teacher flew the hover episodes of ``seeds``."""
    kwargs = {"vehicle": vehicle, "action_mode": "command", "control_rate_hz": 100, "error_integral": True}
    sim = make_batch("hover", len(seeds), **kwargs, realism=realism)
    teacher = make_teacher("airframe-hover", sim, **settings)
    sim.seed(list(seeds))
    sim.reset()
    for _ in range(sim.max_episode_steps):
        sim.step(teacher(sim.obs))
    return sim


def _hover_teacher_success(vehicle, realism=None, **settings) -> float:
    """The airframe-hover teacher's success over the hover episodes of seeds 0..31."""
    return _fly_hover_teacher(vehicle, realism, **settings).success.mean()


@pytest.mark.parametrize("vehicle", ["report", "crazyflie", "racer5", "held-out-whoop"])
def test_the_airframe_hover_teacher_holds_airframes_it_is_told(vehicle):
    assert _hover_teacher_success(vehicle) >= 0.9


def test_the_airframe_hover_teacher_on_the_current_heading_answers_what_the_student_sees():
    # Holding the start's heading, its answer depends on a yaw the observation does not hold; holding
    # the present heading, the same observation gets the same answer whatever the start was.
    kwargs = {"vehicle": "crazyflie", "action_mode": "command", "control_rate_hz": 100, "error_integral": True}
    answers = {}
    for heading in ("start", "current"):
        sim = make_batch("hover", 2, **kwargs)
        sim.seed([0, 1])
        sim.reset()
        teacher = make_teacher("airframe-hover", sim, heading=heading)
        teacher(sim.obs)  # each drone's start: its heading and airframe
        sim.steps[:] = 1
        answers[heading] = teacher(np.repeat(sim.obs[:1], 2, axis=0))
    assert not np.allclose(answers["start"][0], answers["start"][1])
    np.testing.assert_allclose(answers["current"][0], answers["current"][1])
    with pytest.raises(ConfigError, match="heading must be 'start' or 'current'"):
        make_teacher("airframe-hover", make_batch("hover", 1, **kwargs), heading="north")


def test_the_airframe_hover_teacher_told_the_wind_holds_in_it():
    # Under `realistic` (wind 0-1.2 m/s^2 and gusts among the rest) on the 5-inch racer: told the wind
    # it held 29 of these 32 episodes, untold 15.
    success = {told: _hover_teacher_success("racer5", "realistic", told_wind=told) for told in (False, True)}
    assert success[True] >= 0.8 and success[False] <= 0.5, success


def test_the_airframe_hover_teacher_s_disturbance_observer_finds_the_wind_and_nothing_without_it():
    # Under `realistic` on the Crazyflie it held 23 of these 32 episodes with its observer, 4 without
    # and 31 told the wind. On the ideal vehicle its estimate stays near zero (its error: the step's
    # thrust along the mean of two body z axes).
    success = {tau: _hover_teacher_success("crazyflie", "realistic", observer_s=tau) for tau in (0.0, 0.1)}
    assert success[0.1] >= 0.6 and success[0.0] <= 0.25, success
    sim = make_batch("hover", 8, vehicle="crazyflie", action_mode="command", control_rate_hz=100, error_integral=True)
    teacher = make_teacher("airframe-hover", sim, observer_s=0.1)
    sim.seed(list(range(8)))
    sim.reset()
    for _ in range(50):
        sim.step(teacher(sim.obs))
        assert np.abs(teacher.disturbance).max() < 0.01
    for bad, message in [({"observer_s": -1.0}, "observer_s must be a time constant"),
                         ({"observer_s": 0.1, "told_wind": True}, "told_wind or observer_s")]:  # fmt: skip
        with pytest.raises(ConfigError, match=message):
            make_teacher("airframe-hover", sim, **bad)


def test_the_airframe_hover_teacher_reading_the_true_state_flies_through_sensor_noise_as_without_it():
    # Noise alone leaves the dynamics as they are: read from the sensed state, the teacher's answers
    # carry the noise (0.34 m apart after 2 s); read from the true state, its flights are those of
    # the noiseless batch to rounding, its observer included.
    from agilequad.envs.realism import Realism

    kwargs = {"vehicle": "crazyflie", "action_mode": "command", "control_rate_hz": 100, "error_integral": True}
    noise = Realism(noise_position_m=(0.03, 0.03), noise_velocity_mps=(0.07, 0.07),
                    noise_attitude_deg=(1.5, 1.5), noise_rate_radps=(0.07, 0.07))  # fmt: skip
    flown = {}
    for name, realism, true_state in [("ideal", None, False), ("sensed", noise, False), ("true", noise, True)]:
        sim = make_batch("hover", 8, realism=realism, **kwargs)
        sim.seed(list(range(8)))
        sim.reset()
        teacher = make_teacher("airframe-hover", sim, observer_s=0.05, true_state=true_state)
        for _ in range(200):
            sim.step(teacher(sim.obs))
        flown[name] = sim.states.copy()
    assert np.abs(flown["sensed"] - flown["ideal"]).max() > 0.05
    np.testing.assert_allclose(flown["true"], flown["ideal"], atol=1e-9)
    with pytest.raises(ConfigError, match="true_state must be true or false"):
        make_teacher("airframe-hover", sim, true_state="yes")


def test_the_airframe_hover_teacher_reading_a_window_of_sensed_observations_holds_through_their_noise():
    # 64 drawn airframes under `realistic`, with the lead: 25 held on the present observation, 57 on
    # the mean of the 5 newest. That mean is of what the observation holds: two drones given the same
    # observation get the same answer.
    kwargs = {"vehicle": "any", "action_mode": "command", "control_rate_hz": 100, "error_integral": True,
              "observation_history": 4}  # fmt: skip
    settings = {"observer_s": 0.05, "max_attitude_error": 0.5, "motor_lead": 0.5}
    held = {}
    for window in (1, 5):
        sim = make_batch("hover", 64, realism="realistic", **kwargs)
        teacher = make_teacher("airframe-hover", sim, sensed_window=window, **settings)
        sim.seed(list(range(64)))
        sim.reset()
        for _ in range(sim.max_episode_steps):
            sim.step(teacher(sim.obs))
        held[window] = int(sim.success.sum())
    assert held[5] >= held[1] + 20, held
    sim = make_batch("hover", 2, **{**kwargs, "vehicle": "crazyflie"})
    sim.seed([0, 1])
    sim.reset()
    teacher = make_teacher("airframe-hover", sim, sensed_window=5)
    teacher(sim.obs)
    for _ in range(3):
        sim.step(teacher(sim.obs))
    answer = teacher(np.repeat(sim.obs[:1], 2, axis=0))
    np.testing.assert_allclose(answer[0], answer[1])
    for bad, message in [({"sensed_window": 6}, "sensed_window must be a whole number of observations from 1 to 1 + "
                                                "the env's observation_history (5)"),
                         ({"sensed_window": 2, "true_state": True}, "true_state or sensed_window")]:  # fmt: skip
        with pytest.raises(ConfigError, match=re.escape(message)):
            make_teacher("airframe-hover", sim, **bad)


def test_the_airframe_hover_teacher_s_estimator_follows_the_true_state_and_filters_the_sensors_noise():
    # Its model predicts the motion: on the Crazyflie without realism, its estimate stays within
    # 0.1 mm and 0.1 mm/s of the true state (measured; asserted 1 mm, 1 mm/s), its rates within
    # 0.003 rad/s (asserted 0.01; the motors' thrust changes within a step), its disturbance near
    # zero. Under sensor noise (the realistic preset's largest) its position, velocity and rates are
    # 4.4, 2.6 and 4.5 times nearer the truth than the sensed ones (RMS; asserted 3, 2 and 3).
    from agilequad.envs.realism import Realism

    kwargs = {"vehicle": "crazyflie", "action_mode": "command", "control_rate_hz": 100, "error_integral": True}
    noise = Realism(noise_position_m=(0.03, 0.03), noise_velocity_mps=(0.07, 0.07),
                    noise_attitude_deg=(1.5, 1.5), noise_rate_radps=(0.07, 0.07))  # fmt: skip
    errors = {}
    for name, realism in [("ideal", None), ("noisy", noise)]:
        sim = make_batch("hover", 8, realism=realism, **kwargs)
        sim.seed(list(range(8)))
        sim.reset()
        teacher = make_teacher("airframe-hover", sim, estimator=True, motor_lead=0.5, max_attitude_error=0.5)
        estimated, sensed = [], []
        for step in range(200):
            action = teacher(sim.obs)
            if step >= 50:
                estimated.append(teacher.estimator.state - sim.states)
                sensed.append(sim.obs[:, :13] - sim.states)
                if realism is None:
                    assert np.abs(teacher.estimator.disturbance).max() < 0.05
            sim.step(action)
        errors[name] = (np.array(estimated), np.array(sensed))
    est, _ = errors["ideal"]
    assert np.abs(est[:, :, 0:6]).max() < 1e-3 and np.abs(est[:, :, 10:13]).max() < 1e-2
    est, sensed = errors["noisy"]
    rms = lambda e, cols: np.sqrt((e[:, :, cols] ** 2).mean())  # noqa: E731
    assert rms(est, slice(0, 3)) < rms(sensed, slice(0, 3)) / 3.0
    assert rms(est, slice(3, 6)) < rms(sensed, slice(3, 6)) / 2.0
    assert rms(est, slice(10, 13)) < rms(sensed, slice(10, 13)) / 3.0
    for bad, message in [({"estimator": "yes"}, "estimator must be true, false or a mapping of gains"),
                         ({"estimator": {"speed": 0.1}}, "estimator: unknown gain 'speed'"),
                         ({"estimator": {"rates": 0.0}}, "estimator gain rates must be in (0, 1]"),
                         ({"estimator": True, "observer_s": 0.05}, "the estimator reads the sensed state")]:  # fmt: skip
        with pytest.raises(ConfigError, match=re.escape(message)):
            make_teacher("airframe-hover", sim, **bad)


def test_the_blind_teacher_flies_the_airframe_as_built_and_learns_the_motors_unequal_gains():
    # Without realism its model is the airframe itself: it commands what the privileged one does
    # (within 0.0055 of a command in [0, 1], measured, in the start's transient: its spin term
    # takes up the estimator's one-step prediction error, 0.05 rad/s^2).
    # With unequal motor gains (0.85-1.05) it meets the torque they make as a disturbance
    # (50 episodes, Crazyflie: 98 % held, measured; without that term 2 %).
    kwargs = {"action_mode": "command", "control_rate_hz": 100, "error_integral": True}
    settings = {"estimator": True, "motor_lead": 0.5, "max_attitude_error": 0.5}
    sim = make_batch("hover", 6, vehicle="any", **kwargs)
    sim.seed(list(range(6)))
    sim.reset()
    sighted, blind = (
        make_teacher("airframe-hover", sim, **settings),
        make_teacher("airframe-hover", sim, blind=True, **settings),
    )
    for _ in range(100):
        action = sighted(sim.obs)
        np.testing.assert_allclose(blind(sim.obs), action, atol=1e-2)
        sim.step(action)
    unequal = {"motor_gain": [0.85, 1.05]}
    sim = _fly_hover_teacher("crazyflie", seeds=range(50), realism=unequal, blind=True, **settings)
    assert sim.success.mean() >= 0.9
    with pytest.raises(ConfigError, match="blind models the motors in the estimator"):
        make_teacher("airframe-hover", sim, blind=True)


def test_a_bounded_attitude_error_keeps_heavy_airframes_from_wobbling_off():
    # 200 drawn airframes, the 45 over 0.5 kg: 14 crashed with the full error, 5 with it bounded at 0.5.
    crashed = {}
    for bound in (None, 0.5):
        sim = _fly_hover_teacher("any", seeds=range(5_000_000, 5_000_200), max_attitude_error=bound)
        heavy = sim._airframe_features(np.arange(200))[:, 0] > np.log(0.5 / 0.2)  # log(mass / 0.2 kg)
        crashed[bound] = int((sim.task_state[heavy, C_CRASHED] > 0).sum())
    assert crashed[0.5] <= crashed[None] - 5, crashed
    with pytest.raises(ConfigError, match="max_attitude_error must be in"):
        make_teacher("airframe-hover", sim, max_attitude_error=1.5)


def test_a_motor_lead_holds_more_of_the_slow_motored_airframes():
    # 200 drawn airframes, the 98 with motors over 60 ms: 88 held without the lead, 93 with k = 0.5.
    held = {}
    for lead in (0.0, 0.5):
        sim = _fly_hover_teacher("any", seeds=range(5_000_000, 5_000_200), motor_lead=lead)
        slow = sim._airframe_features(np.arange(200))[:, 6] > 0.6  # the rising time constant / 0.1 s
        held[lead] = (int(sim.success[slow].sum()), int(sim.success.sum()))
    assert held[0.5][0] >= held[0.0][0] + 4 and held[0.5][1] > held[0.0][1], held
    with pytest.raises(ConfigError, match="motor_lead must be in"):
        make_teacher("airframe-hover", sim, motor_lead=1.0)


def test_the_bounded_attitude_error_asks_the_torque_of_the_bound():
    from agilequad.control.base import rotations
    from agilequad.control.geometric import thrust_and_moment
    from agilequad.dynamics.rotations import euler_to_quaternion

    R_d = np.eye(3)[None]
    R = {deg: rotations(euler_to_quaternion(np.array([[np.radians(deg), 0.0, 0.0]]))) for deg in (30, 80)}
    args = (np.zeros((1, 3)), np.array([0.01, 0.01, 0.02]), 50.0, 10.0)
    force = np.array([[0.0, 0.0, 5.0]])
    at_bound = thrust_and_moment(force, R[80], R_d, *args, max_error=0.5)
    # |e_R| = sin(angle) about one axis: 80° bounded to 0.5 asks what 30° asks (sin 30° = 0.5).
    np.testing.assert_allclose(at_bound[:, 1:], thrust_and_moment(force, R[30], R_d, *args)[:, 1:], atol=1e-12)
    assert abs(thrust_and_moment(force, R[80], R_d, *args)[0, 1]) > abs(at_bound[0, 1])


def test_the_airframe_hover_teacher_refuses_what_it_cannot_fly():
    for kwargs in ({}, {"action_mode": "command"}):
        with pytest.raises(ConfigError, match="action_mode command with error_integral"):
            make_teacher("airframe-hover", make_batch("hover", 1, **kwargs))


def test_anchor_settings_are_checked():
    from agilequad.training.config import check_anchor

    assert check_anchor({"teacher": "airframe-hover"}) == {
        "teacher": "airframe-hover",
        "weight": 1.0,
        "teacher_kwargs": {},
    }
    for bad, message in [
        ({"weight": 2.0}, "anchor must be a mapping"),
        ({"teacher": "airframe-hover", "wieght": 2.0}, "anchor must be a mapping"),
        ({"teacher": "airframe-hover", "weight": 0}, "anchor weight must be a positive number"),
        ({"teacher": "airframe-hover", "teacher_kwargs": [1]}, "teacher_kwargs must be a mapping"),
    ]:
        with pytest.raises(ConfigError, match=re.escape(message)):
            validate({"anchor": bad})
    with pytest.raises(ConfigError, match="anchor .* is PPO's, not SAC's"):
        check_anchor({"teacher": "airframe-hover"}, "sac")


def test_an_anchored_run_logs_its_teachers_distance_and_resumes_anchored(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run = tmp_path / "run"
    kwargs = "env_kwargs={vehicle: any, action_mode: command, control_rate_hz: 100, error_integral: true}"
    anchor = "anchor={teacher: airframe-hover, weight: 10.0, teacher_kwargs: {estimator: true}}"
    stage = "curriculum=[{until: 512, realism: none}]"  # a stage's end makes a new env: the teacher follows
    common = ("--hp", kwargs, "--hp", anchor, "--hp", stage, "--hp", "realism=realistic")
    # 768 env-steps: three updates, the first two logged (SB3 writes an update's values at the next rollout)
    run_cli("train", "hover", "--timesteps", 768, "--out", run, *TINY, *common, check=True)
    run_cli("train", "--resume", run, "--timesteps", 768, *TINY[4:], check=True)
    distances = []  # per events file (one per learn call), the anchor's distances it logged
    for events in sorted((run / "tb").rglob("events*"), key=lambda f: f.stat().st_mtime):
        accumulator = EventAccumulator(str(events))
        accumulator.Reload()
        if "train/anchor_mse" in accumulator.Tags()["scalars"]:
            distances.append([s.value for s in accumulator.Scalars("train/anchor_mse")])
    assert len(distances) >= 2 and len(distances[-1]) >= 2  # the resumed run's updates anchored too
    assert all(0 < d < 4 for file in distances for d in file)
    proc = run_cli("train", "hover", "--out", tmp_path / "bad", *TINY, "--hp", "anchor={teacher: nobody}")
    assert proc.returncode != 0 and "unknown teacher 'nobody'" in proc.stderr.strip().splitlines()[-1]
