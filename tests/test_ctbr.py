"""The ctbr action mode (collective thrust + body rates through an on-board rate loop) and the
control rate: the loop against closed forms and invariants, its saturation, and the env options."""

import gymnasium as gym
import numpy as np
import pytest

from agilequad.dynamics import VehicleParams
from agilequad.dynamics.rate_control import N_CONTROL, mix_ctbr, pack_controller
from agilequad.dynamics.rigid_body import body_torques, hover_state
from agilequad.envs import make_batch
from agilequad.envs.actions import action_to_normalised, normalised_to_action
from agilequad.errors import OptionError

P = VehicleParams()
HOVER_COLLECTIVE = 4 * P.hover_thrust_n


def _level(sim, z=10.0, rates=(0.0, 0.0, 0.0)):
    """Put every drone of ``sim`` at rest, level, at height ``z``, spinning at ``rates``."""
    sim.states[:] = hover_state(sim.n, (0.0, 0.0, z))
    sim.states[:, 10:13] = rates


def test_a_hover_command_holds_a_level_drone_still():
    sim = make_batch("hover", 1, action_mode="ctbr", control_rate_hz=50, max_episode_steps=10_000)
    sim.reset()
    _level(sim)
    for _ in range(100):  # 2 s
        sim.step([[HOVER_COLLECTIVE, 0.0, 0.0, 0.0]])
    assert np.abs(sim.states[0, :3] - [0, 0, 10]).max() < 1e-9
    assert sim.thrusts[0] == pytest.approx([P.hover_thrust_n] * 4, rel=1e-12)


def test_the_rate_loop_is_first_order_with_its_gain():
    # An unsaturated step in roll rate from rest: p(t) = p_sp (1 - exp(-K t)) (fine substeps).
    sim = make_batch("hover", 1, action_mode="ctbr", control_rate_hz=50, rate_loop_hz=10_000, max_episode_steps=100)
    sim.reset()
    _level(sim)
    sim.step([[HOVER_COLLECTIVE, 2.0, 0.0, 0.0]])
    k = P.rate_gain_rp_per_s
    assert sim.states[0, 10] == pytest.approx(2.0 * (1 - np.exp(-k * 0.02)), rel=2e-3)
    assert abs(sim.states[0, 11]) < 1e-9 and abs(sim.states[0, 12]) < 1e-9
    for _ in range(25):  # half a second: settled
        sim.step([[HOVER_COLLECTIVE, 2.0, 0.0, 0.0]])
    assert sim.states[0, 10] == pytest.approx(2.0, rel=1e-3)


def test_gyroscopic_feed_forward_holds_a_spin_about_all_axes():
    # Commanding the rates the body already has: the loop cancels w x (J w), so they stay put.
    sim = make_batch("hover", 1, action_mode="ctbr", control_rate_hz=50, max_episode_steps=100)
    sim.reset()
    rates = (3.0, -2.0, 1.5)
    _level(sim, rates=rates)
    for _ in range(5):
        sim.step([[HOVER_COLLECTIVE, *rates]])
    assert sim.states[0, 10:13] == pytest.approx(rates, abs=1e-6)


def test_the_mixer_gives_the_demanded_thrust_and_torque_when_unsaturated():
    c = pack_controller(P)
    x = hover_state(1)[0]
    out = np.empty(4)
    mix_ctbr(np.array([HOVER_COLLECTIVE, 1.0, -0.5, 0.3]), x, c, out)
    assert out.sum() == pytest.approx(HOVER_COLLECTIVE)
    tau = body_torques(out, P.packed())
    gains = P.rate_gain_rp_per_s, P.rate_gain_rp_per_s, P.rate_gain_yaw_per_s
    assert tau == pytest.approx(P.inertia * gains * np.array([1.0, -0.5, 0.3]), rel=1e-9)


def test_saturation_keeps_roll_and_pitch_ahead_of_yaw_and_collective():
    c = pack_controller(P)
    x = hover_state(1)[0]
    out = np.empty(4)
    # Full throttle with a roll demand: collective gives way, the roll torque is kept in full.
    mix_ctbr(np.array([4 * P.max_thrust_n, 2.0, 0.0, 0.0]), x, c, out)
    assert out.min() >= 0 and out.max() <= P.max_thrust_n + 1e-12
    assert body_torques(out, P.packed())[0] == pytest.approx(P.ixx * P.rate_gain_rp_per_s * 2.0, rel=1e-9)
    assert out.sum() < 4 * P.max_thrust_n
    # A roll demand the motors cannot give plus a yaw demand: roll scaled to the range, no yaw.
    mix_ctbr(np.array([HOVER_COLLECTIVE, 200.0, 0.0, 5.0]), x, c, out)
    tx, ty, tz = body_torques(out, P.packed())
    assert out.min() == pytest.approx(0.0, abs=1e-12) and out.max() == pytest.approx(P.max_thrust_n)
    assert tx == pytest.approx(0.5 * P.rotor_spacing_m * 2 * P.max_thrust_n) and tz == pytest.approx(0.0, abs=1e-12)
    # Roll within range, too much yaw on top: roll in full, yaw cut until every motor fits.
    mix_ctbr(np.array([HOVER_COLLECTIVE, 3.0, 0.0, 5.0]), x, c, out)
    tx, ty, tz = body_torques(out, P.packed())
    assert tx == pytest.approx(P.ixx * P.rate_gain_rp_per_s * 3.0, rel=1e-9)
    assert 0 < tz < P.izz * P.rate_gain_yaw_per_s * 5.0
    assert out.min() >= -1e-12 and out.max() <= P.max_thrust_n + 1e-12


def test_the_controller_knows_the_nominal_vehicle_not_the_episode_draw():
    sim = make_batch("hover", 4, action_mode="ctbr", control_rate_hz=50, realism="realistic")
    sim.seed(range(4))
    sim.reset()
    assert sim._control.shape == (4, N_CONTROL) and np.allclose(sim._control, pack_controller(P))
    masses = [v.mass_kg for v in sim.vehicles]
    assert len(set(masses)) == 4  # the bodies differ, the controller does not
    # Every drone starts on its own hover: the pilot's previous command is that drone's collective.
    assert np.allclose(sim._real.motors, sim.hover_thrusts[:, None])


@pytest.mark.parametrize("realism", [None, "realistic"])
def test_a_ctbr_batch_equals_single_envs(realism):
    seeds = [21, 22, 23]
    batch = make_batch("hover", 3, realism=realism, action_mode="ctbr", control_rate_hz=50)
    batch.seed(seeds)
    batch.reset()
    singles = []
    for s in seeds:
        env = gym.make("agilequad/Hover-v0", realism=realism, action_mode="ctbr", control_rate_hz=50).unwrapped
        env.reset(seed=s)
        singles.append(env)
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = np.c_[rng.uniform(4.0, 6.0, 3), rng.uniform(-1, 1, (3, 3))].astype(np.float32)
        batch.step(a)
        for i, env in enumerate(singles):
            if batch.steps[i] == 0:
                continue
            obs, reward, *_ = env.step(a[i])
            assert np.array_equal(batch.states[i], env.sim.states[0]) and batch.reward[i] == reward
            assert np.array_equal(batch.obs[i].astype(np.float32), obs)


def test_the_action_space_and_normalised_map_follow_the_mode():
    env = gym.make("agilequad/Dive-v0", action_mode="ctbr")
    assert env.action_space.low.tolist() == [0.0, -15.0, -15.0, -5.0]
    assert env.action_space.high == pytest.approx([4 * P.max_thrust_n, 15.0, 15.0, 5.0])
    low, high = env.unwrapped.sim.action_low, env.unwrapped.sim.action_high
    a = np.array([[-1.0, 0.0, 1.0, 0.5]])
    assert normalised_to_action(a, low, high)[0] == pytest.approx([0.0, 0.0, 15.0, 2.5])
    assert action_to_normalised(normalised_to_action(a, low, high), low, high)[0] == pytest.approx(a[0])
    thrust = gym.make("agilequad/Dive-v0")
    assert thrust.action_space.low.tolist() == [0.0] * 4


def test_control_rate_keeps_times_in_seconds():
    for rate in (20, 50, 100):
        sim = make_batch("flip", 1, control_rate_hz=rate)
        assert sim.dt == pytest.approx(1 / rate) and sim.max_episode_steps == round(20.0 * rate)
    # The same motor commands for one second: the same flight at any control rate.
    ends = []
    for rate in (20, 50, 100):
        sim = make_batch("hover", 1, control_rate_hz=rate, max_episode_steps=1000)
        sim.reset()
        _level(sim)
        for _ in range(rate):
            sim.step([[1.3, 1.2, 1.25, 1.22]])
        ends.append(sim.states[0].copy())
    assert np.abs(ends[0] - ends[1]).max() < 1e-4 and np.abs(ends[1] - ends[2]).max() < 1e-5


def test_mode_and_rate_options_are_checked():
    for kwargs, message in (
        ({"action_mode": "rates"}, "unknown action_mode 'rates'; choose one of thrust, ctbr"),
        ({"control_rate_hz": 0}, "control_rate_hz must be a number of Hz in [1, 1000]"),
        ({"control_rate_hz": 50, "dt": 0.01}, "disagree"),
        ({"rate_loop_hz": -5}, "rate_loop_hz must be a number of Hz"),
    ):
        with pytest.raises(OptionError, match=message.replace("[", r"\[").replace("]", r"\]")):
            make_batch("dive", 1, **kwargs)
    with pytest.raises(ValueError, match=r"collective thrust in newtons, body rates in rad/s"):
        make_batch("dive", 2, action_mode="ctbr").step(np.zeros((3, 4)))
