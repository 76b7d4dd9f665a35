"""The three env views: API checks, determinism, batched == single, masked reset, bad input."""

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.wrappers import RescaleAction
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from agilequad.envs import QuadRotor, QuadRotorVectorEnv, make_batch
from agilequad.envs.sb3 import QuadRotorSB3VecEnv
from agilequad.tasks import TASKS
from tests.conftest import ENV_IDS, TASK_NAMES


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    # Actions are in newtons by design (docs/conventions.md); the only remark allowed is the recommendation to
    # normalise them, which RescaleAction does (see the SB3 check below).
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(gym.make(env_id).unwrapped, skip_render_check=True)
    remarks = [str(w.message) for w in caught]
    assert all("symmetric and normalized" in m for m in remarks), remarks
    assert len(remarks) <= 1


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        one = np.ones(4, np.float32)
        env = RescaleAction(gym.make(env_id).unwrapped, -one, one)
        sb3_check_env(env, warn=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("task", TASK_NAMES)
def test_make_vec_uses_the_native_batched_env(task):
    env_id = ENV_IDS[TASK_NAMES.index(task)]
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(venv.unwrapped, QuadRotorVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (3, venv.unwrapped.task.obs_dim)


def _rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append(np.append(obs, [r, term, trunc]))
        if term or trunc:
            obs, _ = env.reset()
    return np.concatenate(out)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_determinism(env_id, rng):
    actions = rng.uniform(0, 3.6, (300, 4)).astype(np.float32)
    a = _rollout(gym.make(env_id), actions, seed=7)
    b = _rollout(gym.make(env_id), actions, seed=7)
    c = _rollout(gym.make(env_id), actions, seed=8)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_batched_equals_n_singles(task, rng):
    n, steps = 5, 120
    env_id = ENV_IDS[TASK_NAMES.index(task)]
    hover = 1.22625
    actions = (hover + rng.normal(0, 0.3, (steps, n, 4))).astype(np.float32)
    venv = QuadRotorVectorEnv(task, n)
    obs_b, _ = venv.reset(seed=[100 + i for i in range(n)])
    batched = [obs_b]
    for t in range(steps):
        obs_b, rew_b, term_b, trunc_b, _ = venv.step(actions[t])
        batched.append(obs_b)
        batched.append(rew_b[:, None])
    singles = []
    for i in range(n):
        env = gym.make(env_id)
        obs, _ = env.reset(seed=100 + i)
        rows = [obs]
        for t in range(steps):
            obs, r, term, trunc, _ = env.step(actions[t, i])
            if term or trunc:
                obs, _ = env.reset()
            rows += [obs, np.array([r], np.float32)]
        singles.append(rows)
    for k, row in enumerate(batched):
        assert np.array_equal(row, np.stack([s[k] for s in singles])), f"row {k} differs"


def test_masked_reset_leaves_other_drones_untouched():
    venv = QuadRotorVectorEnv("flip", 6)
    venv.reset(seed=0)
    for _ in range(5):
        venv.step(np.full((6, 4), 1.3, np.float32))
    sim = venv.sim
    before = sim.states.copy(), sim.task_state.copy(), sim.steps.copy(), sim.obs.copy()
    mask = np.array([True, False, True, False, False, False])
    venv.reset(options={"reset_mask": mask})
    keep = ~mask
    assert np.array_equal(sim.states[keep], before[0][keep])
    assert np.array_equal(sim.task_state[keep], before[1][keep], equal_nan=True)
    assert np.array_equal(sim.steps[keep], before[2][keep])
    assert np.array_equal(sim.obs[keep], before[3][keep])
    assert np.all(sim.steps[mask] == 0) and not np.array_equal(sim.states[mask], before[0][mask])


@pytest.mark.parametrize("task,variant", [(t, v) for t in TASK_NAMES for v in TASKS[t].variants])
def test_named_reward_terms_sum_to_reward(task, variant, rng):
    env = gym.make(ENV_IDS[TASK_NAMES.index(task)], reward_variant=variant)
    env.reset(seed=1)
    for _ in range(200):
        _, r, term, trunc, info = env.step(rng.uniform(0.5, 2.5, 4).astype(np.float32))
        assert sum(info["reward_terms"].values()) == pytest.approx(r, rel=1e-12, abs=1e-12)
        if term or trunc:
            env.reset()


@pytest.mark.parametrize("task", TASK_NAMES)
def test_truncation_at_step_limit_is_not_termination(task):
    sim = make_batch(task, 1, max_episode_steps=3)
    sim.reset()
    for _ in range(3):
        sim.step(np.full((1, 4), sim.params.hover_thrust_n))
    assert sim.truncated[0] and not sim.terminated[0]


def test_sb3_vecenv_gives_terminal_observation_and_timelimit_flag():
    venv = QuadRotorSB3VecEnv("flip", 4, max_episode_steps=5)
    venv.seed(3)
    venv.reset()
    hover = np.full((4, 4), -1 / 3, np.float32)  # -1/3 maps to F_hover
    for _ in range(4):
        _, _, dones, _ = venv.step(hover)
        assert not dones.any()
    obs, _, dones, infos = venv.step(hover)
    assert dones.all()
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (18,)
    assert np.all(venv.sim.steps == 0)


def test_sb3_vecenv_thrust_rescaling():
    venv = QuadRotorSB3VecEnv("dive", 1)
    f = venv.to_thrusts(np.array([[-1.0, -1 / 3, 0.0, 1.0]]))
    assert f == pytest.approx(np.array([[0.0, 1.22625, 1.839375, 3.67875]]))


def test_actions_are_clipped_to_the_thrust_range():
    sim = make_batch("flip", 1)
    sim.reset()
    sim.step(np.array([[-5.0, 0.5, 99.0, 1.0]]))
    assert sim.thrusts[0].tolist() == [0.0, 0.5, pytest.approx(3 * 1.22625), 1.0]


@pytest.mark.parametrize("bad", [[np.nan, 1, 1, 1], [1, 1, np.inf, 1]])
def test_nan_or_inf_action_raises(bad):
    env = gym.make("agilequad/Flip-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(np.array(bad, np.float32))


def test_wrong_action_shape_raises():
    env = gym.make("agilequad/Dive-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(4,\)"):
        env.step(np.ones(3, np.float32))


def test_bad_constructor_arguments_raise():
    with pytest.raises(ValueError, match="mass_kg"):
        gym.make("agilequad/Flip-v0", params={"mass_kg": -0.5})
    with pytest.raises(ValueError, match="unknown reward variant"):
        gym.make("agilequad/Flip-v0", reward_variant="nope")
    with pytest.raises(ValueError, match="unknown task"):
        make_batch("loop")


def test_kernels_follow_the_cpus_and_the_faster_copy():
    import os

    from agilequad import kernels
    from agilequad.dynamics.rigid_body import _integrate_kernel

    before = kernels.threads()
    try:
        assert kernels.set_threads() == min(len(os.sched_getaffinity(0)), kernels.nb.config.NUMBA_NUM_THREADS)
        assert kernels.set_threads(1) == 1 and kernels.nb.get_num_threads() == 1
        assert kernels.set_threads(10_000) == kernels.set_threads()  # never more than the CPUs
    finally:
        kernels.set_threads(before)

    # The timed choice, on a clock the two copies advance: the threaded copy takes 4 times as long
    # (one core busy), so it runs only to be timed again, rarely; then the machine becomes quiet.
    class Clock:
        now = 0.0

        def perf_counter(self):
            return self.now

    clock, cost = Clock(), {"serial": 1.0, "threaded": 4.0}
    calls = {"serial": 0, "threaded": 0}

    def copy(name):
        def run(*args):
            calls[name] += 1
            clock.now += cost[name]

        return run

    kernel = kernels.BatchedKernel(_integrate_kernel.serial.py_func)
    kernel.serial, kernel.parallel = copy("serial"), copy("threaded")
    old_threads, old_time = kernels._threads, kernels.time
    kernels._threads, kernels.time = 2, clock
    try:
        for _ in range(400):
            kernel(4096)
        assert calls["serial"] > 380 and 2 <= calls["threaded"] <= 6, calls
        assert kernel.per_drone[0] < kernel.per_drone[1]
        cost["threaded"] = 0.5  # the other process ended: within a few hundred steps, back to two threads
        calls.update(serial=0, threaded=0)
        for _ in range(400):
            kernel(4096)
        assert calls["threaded"] > 100 and kernel.per_drone[1] < kernel.per_drone[0], calls
    finally:
        kernels._threads, kernels.time = old_threads, old_time


@pytest.mark.slow(sampled=False)  # two minutes of compiling
def test_a_cold_kernel_cache_says_so_in_one_line(tmp_path):
    """A fresh numba cache: the first batch says it compiles, in one line on stderr; the next
    process, with the cache warm, says nothing (each process compiles what it needs anew)."""
    import subprocess
    import sys

    code = "import agilequad; agilequad.make_batch('hover', 1)"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    from agilequad.envs.warmup import stamp_path

    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
    assert first.returncode == 0, first.stderr[-2000:]
    lines = [line for line in first.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "compiling the simulator's kernels for first use" in lines[0], first.stderr
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
    assert second.returncode == 0 and second.stderr.strip() == "", second.stderr
    assert stamp_path().name.startswith("agilequad-kernels-")


def test_quadrotor_takes_exactly_the_simulation_options_with_their_defaults():
    import inspect
    from dataclasses import fields

    from agilequad.envs import SimOptions

    params = inspect.signature(QuadRotor.__init__).parameters
    keywords = [name for name, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
    assert keywords == [*SimOptions.names(), "normalize_actions"]  # one list, in one order
    for f in fields(SimOptions):
        assert params[f.name].default == f.default, f.name


def test_sim_options_split_validate_and_replace():
    from agilequad.envs import SimOptions
    from agilequad.errors import OptionError

    sim, own = SimOptions.split({"control_rate_hz": 50, "realism": "mild", "recover": True})
    assert own == {"recover": True} and sim.dt == pytest.approx(0.02) and sim.realism.enabled
    assert sim.replace(dt=0.1).control_rate_hz is None and sim.replace(dt=0.1).dt == 0.1
    assert sim.replace(control_rate_hz=100).dt == pytest.approx(0.01)
    with pytest.raises(OptionError, match="action_mode"):
        SimOptions(action_mode="rates")
    with pytest.raises(OptionError, match="aggressiveness must be"):
        SimOptions(aggressiveness=2)
    with pytest.raises(OptionError, match="disagree"):
        SimOptions(dt=0.1, control_rate_hz=50)
