"""The speed-safety dial: `aggressiveness` as the last observation entry, weights between the ends."""

import numpy as np
import pytest

from agilequad.envs import make_batch
from agilequad.errors import OptionError
from agilequad.tasks.registry import task_class
from tests.helpers import TINY, run_cli

DIAL_TASKS = ("flip", "dive", "slalom")


def _fly(task, n=6, steps=40, seed=0, **kwargs):
    sim = make_batch(task, n, **kwargs)
    sim.seed([seed + i for i in range(n)])
    obs = [sim.reset().copy()]
    rng = np.random.default_rng(1)
    rewards, terms = [], []
    for _ in range(steps):
        sim.step(sim.hover_thrusts[:, None] * rng.uniform(0.6, 1.4, (n, 4)))
        obs.append(sim.obs.copy())
        rewards.append(sim.reward.copy())
        terms.append(sim.terms.copy())
    return sim, np.array(obs), np.array(rewards), np.array(terms)


@pytest.mark.parametrize("task", DIAL_TASKS)
def test_the_dial_is_the_last_observation_entry_and_leaves_the_rest_alone(task):
    plain, obs0, rew0, _ = _fly(task)
    dial, obs1, rew1, _ = _fly(task, aggressiveness=0.0)
    assert dial.obs_dim == plain.obs_dim + 1
    assert (obs1[..., -1] == 0.0).all()
    np.testing.assert_array_equal(obs1[..., :-1], obs0)  # the same flights, the same observations
    np.testing.assert_allclose(rew1, rew0, rtol=0, atol=1e-9)  # the safe end is the variant's reward
    drawn = make_batch(task, 8, aggressiveness="random")
    drawn.seed(list(range(8)))
    drawn.reset()
    assert len(set(drawn.dial)) == 8 and ((drawn.dial >= 0) & (drawn.dial <= 1)).all()
    np.testing.assert_array_equal(drawn.obs[:, -1], drawn.dial)
    again = make_batch(task, 8, aggressiveness="random")
    again.seed(list(range(8)))
    again.reset()
    np.testing.assert_array_equal(again.dial, drawn.dial)  # drawn from each drone's own generator


@pytest.mark.parametrize("task", DIAL_TASKS)
def test_the_fast_end_is_the_task_s_minimum_time_weights(task):
    cls = task_class(task)
    fast = {**cls.variants["default"], **cls.fast_end}
    _, _, rew_fast, _ = _fly(task, aggressiveness=1.0)
    _, _, rew_weighted, _ = _fly(task, reward_weights=fast)
    np.testing.assert_allclose(rew_fast, rew_weighted, rtol=0, atol=1e-9)
    _, _, rew_half, _ = _fly(task, aggressiveness=0.5)
    _, _, rew_safe, _ = _fly(task, aggressiveness=0.0)
    np.testing.assert_allclose(rew_half, 0.5 * (rew_safe + rew_fast), rtol=0, atol=1e-9)  # linear in the dial


def test_fast_weights_change_the_fast_end_and_reward_terms_sum_to_the_reward():
    sim, _, rewards, terms = _fly("dive", aggressiveness=1.0, fast_weights={"time": -7.0})
    col = sim.task.term_names.index("time")
    assert (terms[:, :, col] == -7.0).all()
    np.testing.assert_allclose(terms.sum(axis=2), rewards, rtol=0, atol=1e-9)
    assert sim.config()["aggressiveness"] == 1.0 and sim.task.config()["fast_weights"] == {"time": -7.0}


def test_a_diverged_drone_is_charged_its_own_dial_s_failure_weight():
    sim = make_batch("dive", 2, aggressiveness=1.0)
    sim.reset()
    sim.states[:, 10] = 100.0  # past the gyro limit
    sim.step(np.tile(sim.hover_thrusts[:, None], (1, 4)))
    col = sim.task.term_names.index("ground_collision")
    assert sim.terminated.all() and (sim.terms[:, col] == sim.task.weights_fast[col]).all()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"aggressiveness": 1.5}, "aggressiveness must be a number in [0, 1]"),
        ({"aggressiveness": "fast"}, "aggressiveness must be a number in [0, 1]"),
        ({"aggressiveness": [0.8, 0.2]}, "aggressiveness must be a number in [0, 1]"),
        ({"aggressiveness": True}, "aggressiveness must be a number in [0, 1]"),
        ({"fast_weights": {"tme": -1.0}}, "unknown reward terms ['tme']"),
        ({"dial_narrows_realism": True}, "dial_narrows_realism needs the speed-safety dial"),
    ],
)
def test_bad_dial_options_are_refused_in_one_line(kwargs, message):
    with pytest.raises(OptionError, match=None) as err:
        make_batch("dive", 1, **kwargs)
    assert message in str(err.value)


def test_the_dial_can_narrow_the_vehicle_spread_for_training_and_a_pilot_never_flies_it_so():
    n = 64
    whole = make_batch("flip", n, aggressiveness="random", realism="realistic")
    narrowed = make_batch("flip", n, aggressiveness="random", realism="realistic", dial_narrows_realism=True)
    for sim in (whole, narrowed):
        sim.seed(list(range(n)))
        sim.reset()
    np.testing.assert_array_equal(narrowed.dial, whole.dial)  # the same draws, in the same order
    np.testing.assert_array_equal(narrowed.states, whole.states)
    a = whole.dial
    mass = whole._packed_params[:, 0] / whole.params.mass_kg
    mass_narrowed = narrowed._packed_params[:, 0] / whole.params.mass_kg
    np.testing.assert_allclose(mass_narrowed - 1.0, (1.0 - a) * (mass - 1.0), rtol=0, atol=1e-12)
    lag, lag_narrowed = whole._real.actuation, narrowed._real.actuation
    np.testing.assert_allclose(lag_narrowed[:, 4:8], (1.0 - a[:, None]) * lag[:, 4:8], rtol=0, atol=1e-12)
    np.testing.assert_allclose(narrowed._real.wind, (1.0 - a[:, None]) * whole._real.wind, rtol=0, atol=1e-12)
    np.testing.assert_allclose(narrowed._real.gust_sigma, (1.0 - a) * whole._real.gust_sigma, rtol=0, atol=1e-12)
    fixed = make_batch("flip", 4, aggressiveness=1.0, realism="realistic", dial_narrows_realism=True)
    fixed.seed(list(range(4)))
    fixed.reset()
    np.testing.assert_allclose(fixed._packed_params, np.tile(fixed.params.packed(), (4, 1)), rtol=0, atol=1e-12)

    from agilequad.evaluation import load_pilot
    from agilequad.models import read_meta
    from agilequad.pilots import pilot_path

    # The bundled flip was trained with it; its evaluations fly the realism they are given whole.
    assert read_meta(pilot_path("flip"))["env_kwargs"]["dial_narrows_realism"] is True
    assert "dial_narrows_realism" not in load_pilot("flip").env_kwargs


def test_hover_has_no_dial():
    with pytest.raises(OptionError, match="hover has no speed-safety dial"):
        make_batch("hover", 1, aggressiveness=0.5)


@pytest.mark.slow  # ten rows of pilot episodes: `make test-all`
def test_a_dial_pilot_flies_the_safe_end_unless_told_and_pareto_writes_its_table(tmp_path):
    from agilequad.evaluation import Pilot

    out = tmp_path / "dive"
    run_cli("train", "dive", "--timesteps", 600, "--out", out, *TINY, check=True)
    pilot = Pilot.load(out / "model.zip")
    assert pilot.dial and pilot.env_kwargs["aggressiveness"] == 0.0  # trained on "random"
    proc = run_cli("eval", "dive", "--model", out / "model.zip", "--episodes", 4, "--aggressiveness", 1, check=True)
    assert "success rate" in proc.stdout
    proc = run_cli("pareto", "dive", "--model", out / "model.zip", "--episodes", 2, "--out", tmp_path / "p", check=True)
    assert "| aggressiveness | vehicle |" in proc.stdout
    for name in ("pareto.json", "pareto.md", "pareto.png"):
        assert (tmp_path / "p" / name).is_file()
    refused = run_cli("eval", "hover", "--pilot", "hover", "--episodes", 2, "--aggressiveness", 0.5)
    assert refused.returncode == 2 and "--aggressiveness is for dial pilots" in refused.stderr


def test_a_pilot_without_the_dial_gains_it_by_init_from_and_starts_flying_as_before(tmp_path):
    from agilequad.evaluation import Pilot, load_pilot

    out = tmp_path / "dial"
    dial = "env_kwargs={action_mode: ctbr, control_rate_hz: 50, aggressiveness: random}"
    run_cli("train", "dive", "--profile", "ctbr", "--init-from", "dive-ctbr", "--hp", dial, "--timesteps", 256,
            "--out", out, *TINY, "--hp", "learning_rate=1e-12", check=True)  # fmt: skip
    widened, source = Pilot.load(out / "model.zip"), load_pilot("dive-ctbr")
    assert widened.obs_dim == source.obs_dim + 1 and not source.dial
    sim = make_batch("dive", 6, action_mode="ctbr", control_rate_hz=50, aggressiveness="random")
    sim.seed(list(range(6)))
    sim.reset()
    # The new input weighs 0; only the rollouts' update of the observation statistics moves it.
    np.testing.assert_allclose(widened(sim.obs), source(sim.obs[:, :-1]), atol=1e-3)


def test_the_dial_stays_the_last_entry_beside_an_observation_history():
    # An observation history's slots once ran to the end of the observation, over the dial's entry.
    sim = make_batch("dive", 3, aggressiveness="random", observation_history=2)
    d = sim.task.obs_dim
    sim.seed([0, 1, 2])
    sim.reset()
    assert sim.obs_dim == 3 * d + 1
    hover = np.full((3, 4), sim.params.hover_thrust_n)
    before = sim.obs[:, :d].copy()
    sim.step(hover)
    np.testing.assert_array_equal(sim.obs[:, d : 2 * d], before)  # the newest earlier observation
    np.testing.assert_array_equal(sim.obs[:, -1], sim.dial)
