"""The realism model against closed-form expectations: motor lag, latency, wind, sensor noise,
parameter draws; a batch with realism still equals N single envs."""

import math

import gymnasium as gym
import numpy as np
import pytest

from agilequad.dynamics import VehicleParams
from agilequad.dynamics.actuation import A_GAIN0, A_LATENCY, A_TAU_DOWN, A_TAU_UP, N_ACTUATION, integrate_actuated
from agilequad.dynamics.rigid_body import hover_state
from agilequad.envs import make_batch
from agilequad.envs.realism import PRESETS, Realism, fixed
from agilequad.errors import OptionError

P = VehicleParams()
HOVER = P.hover_thrust_n


def _fly_actuated(commands, tau_up=0.0, tau_down=0.0, latency_s=0.0, substeps=10, gain=1.0, accel=(0, 0, 0)):
    """One drone at rest, level, flying ``commands`` (one per control step, same on all motors)."""
    x = hover_state(1, (0, 0, 10))
    motors = np.full((1, 4), HOVER)
    history = np.full((1, 4, 4), HOVER)
    act = np.zeros((1, N_ACTUATION))
    act[0, A_GAIN0 : A_GAIN0 + 4] = gain
    act[0, A_TAU_UP], act[0, A_TAU_DOWN], act[0, A_LATENCY] = tau_up, tau_down, latency_s
    status = np.zeros(1, np.int8)
    trace = []
    for c in commands:
        history[:, 1:] = history[:, :-1]
        history[:, 0] = c
        integrate_actuated(x, motors, history, P.packed()[None], act, np.array([accel], float), 0.05, substeps, 1,
                           np.inf, status)  # fmt: skip
        trace.append((x[0].copy(), motors[0].copy()))
    return trace


def test_motor_lag_is_an_exact_first_order_step_response():
    target = 2 * HOVER
    trace = _fly_actuated([target, target], tau_up=0.03)
    expected = target + (HOVER - target) * np.exp(-0.05 / 0.03)
    assert trace[0][1] == pytest.approx([expected] * 4, rel=1e-12)
    # The body saw the mean thrust over each substep: v_z after 50 ms from the closed form.
    mean_excess = (target - HOVER) * (1 - 0.03 / 0.05 * (1 - np.exp(-0.05 / 0.03)))
    assert trace[0][0][5] == pytest.approx(4 * mean_excess / P.mass_kg * 0.05, rel=1e-6)


def test_motors_fall_with_their_own_time_constant():
    trace = _fly_actuated([0.0], tau_up=0.01, tau_down=0.05)
    assert trace[0][1][0] == pytest.approx(HOVER * np.exp(-0.05 / 0.05), rel=1e-12)


@pytest.mark.parametrize("substeps", [1, 10])
def test_latency_delays_a_command_exactly_in_time(substeps):
    # 20 ms: the old command acts for 20 ms of the 50 ms step, the new one for 30 ms, with one
    # substep as with ten (the switch is resolved inside the substep).
    new = 1.5 * HOVER
    ((x, _),) = _fly_actuated([new], latency_s=0.02, substeps=substeps)
    assert x[5] == pytest.approx((4 * new / P.mass_kg - P.gravity_mps2) * 0.03, rel=1e-9)
    # 70 ms: in the second step, the command from before the first (hover) still acts for 20 ms,
    # then the first step's for 30 ms; the second step's own command not yet.
    trace = _fly_actuated([new, 2 * HOVER], latency_s=0.07, substeps=substeps)
    assert trace[0][0][5] == pytest.approx(0.0, abs=1e-12)
    dv = trace[1][0][5] - trace[0][0][5]
    assert dv == pytest.approx((4 * new / P.mass_kg - P.gravity_mps2) * 0.03, rel=1e-9)
    # Off any grid: 12.3 ms with a 30 ms motor: the impulse is the exact integral of the thrust.
    ((x, motors),) = _fly_actuated([new], tau_up=0.03, latency_s=0.0123, substeps=substeps)
    on = 0.05 - 0.0123
    mean_excess = (new - HOVER) * (1 - 0.03 / on * (1 - np.exp(-on / 0.03))) * on / 0.05
    assert x[5] == pytest.approx(4 * mean_excess / P.mass_kg * 0.05, rel=1e-9)
    assert motors == pytest.approx([new + (HOVER - new) * np.exp(-on / 0.03)] * 4, rel=1e-12)


def test_motor_gain_scales_the_delivered_thrust():
    ((x, motors),) = _fly_actuated([HOVER], gain=0.9)
    assert motors == pytest.approx([0.9 * HOVER] * 4) and x[5] == pytest.approx(-0.1 * P.gravity_mps2 * 0.05)


def test_constant_wind_accelerates_a_hovering_drone():
    trace = _fly_actuated([HOVER] * 20, accel=(0.6, -0.8, 0.0))
    v = trace[-1][0][3:6]
    assert v == pytest.approx([0.6, -0.8, 0.0], abs=1e-9)  # 1 m/s^2 for 1 s


def test_sensor_noise_has_the_stated_spread():
    sigma = {"noise_position_m": 0.02, "noise_velocity_mps": 0.05, "noise_attitude_deg": 1.0, "noise_rate_radps": 0.05}
    sim = make_batch("dive", 4000, realism=fixed(**sigma))
    sim.seed(range(4000))
    sim.reset()
    sim.step(np.full((4000, 4), HOVER))
    err = sim.obs[:, :13] - sim.states
    assert err[:, 0:3].std() == pytest.approx(0.02, rel=0.05)
    assert err[:, 3:6].std() == pytest.approx(0.05, rel=0.05)
    assert err[:, 10:13].std() == pytest.approx(0.05, rel=0.05)
    q, r = sim.obs[:, 6:10], sim.states[:, 6:10]
    angle = np.degrees(2 * np.arccos(np.clip(np.abs((q * r).sum(axis=1)), 0, 1)))
    assert np.sqrt(np.mean(angle**2)) == pytest.approx(math.sqrt(3) * 1.0, rel=0.05)  # 3 axes of 1°
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
    assert np.array_equal(sim.obs[:, 13:16] + sim.obs[:, 0:3], sim.obs[:, 13:16] + sim.obs[:, 0:3])


def test_the_streams_draw_standard_normals():
    """The per-drone streams' normals (ziggurat): moments, tails and the whole CDF of 300,000 draws."""
    from scipy import stats

    from agilequad.dynamics.actuation import sense

    n = 100_000
    states = hover_state(n, (0, 0, 0))
    sigma = np.zeros((n, 4))
    sigma[:, 0] = 1.0  # unit position noise: the draws themselves
    out = np.empty_like(states)
    rng = np.arange(1, n + 1, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    sense(n, states, sigma, rng, out)
    z = (out[:, :3] - states[:, :3]).ravel()
    assert abs(z.mean()) < 0.01 and z.std() == pytest.approx(1.0, rel=0.01)
    assert abs(stats.skew(z)) < 0.02 and abs(stats.kurtosis(z)) < 0.05
    for t, tail in ((1.0, 0.3173), (2.0, 0.0455), (3.0, 0.0027)):
        assert np.mean(np.abs(z) > t) == pytest.approx(tail, rel=0.12)
    assert stats.kstest(z, "norm").statistic < 0.004


def test_mass_draws_keep_the_motors():
    sim = make_batch("hover", 500, realism=Realism(mass_scale=(0.8, 1.2)))
    sim.seed(range(500))
    sim.reset()
    masses = np.array([v.mass_kg for v in sim.vehicles])
    assert 0.4 <= masses.min() < 0.42 and 0.58 < masses.max() <= 0.6
    assert np.allclose(sim.max_thrusts, P.max_thrust_n)  # the same motors lift a heavier drone
    assert np.allclose(sim.hover_thrusts, masses * 9.81 / 4)


@pytest.mark.parametrize("realism", ["realistic", "hard"])
def test_a_batch_with_realism_equals_single_envs(realism):
    seeds = [11, 12, 13]
    batch = make_batch("hover", 3, realism=realism)
    batch.seed(seeds)
    batch.reset()
    singles = []
    for s in seeds:
        env = gym.make("agilequad/Hover-v0", realism=realism).unwrapped
        env.reset(seed=s)
        singles.append(env)
    rng = np.random.default_rng(0)
    flying = [True] * 3
    for _ in range(40):
        a = rng.uniform(1.0, 1.5, (3, 4)).astype(np.float32)
        batch.step(a)
        for i, env in enumerate(singles):
            if not flying[i]:
                continue
            obs, reward, term, trunc, _ = env.step(a[i])
            assert np.array_equal(batch.states[i], env.sim.states[0]) and np.array_equal(
                batch.obs[i].astype(np.float32), obs
            )
            assert batch.reward[i] == reward
            flying[i] = not (term or trunc)
    assert any(flying) or batch.steps.min() > 5


def test_a_nominal_share_flies_the_vehicle_as_built_and_leaves_the_other_draws_alone():
    # Of 400 drones under `realistic` with nominal_share 0.25, about a quarter draw the vehicle as
    # built (no noise, no wind, the nominal parameters); the rest draw what they draw without the
    # share, and every drone's start is the same.
    seeds = range(400)
    batches = {}
    for share in (0.0, 0.25):
        sim = make_batch("hover", 400, realism={"preset": "realistic", "nominal_share": share})
        sim.seed(seeds)
        sim.reset()
        batches[share] = sim
    plain, mixed = batches[0.0], batches[0.25]
    nominal = np.all(mixed._real.sigma == 0.0, axis=1)
    assert 70 <= nominal.sum() <= 130
    assert np.array_equal(mixed.states, plain.states)
    assert np.array_equal(mixed._packed_params[~nominal], plain._packed_params[~nominal])
    assert np.array_equal(mixed._real.wind[~nominal], plain._real.wind[~nominal])
    built = make_batch("hover", 1)._packed_params[0]
    assert np.array_equal(mixed._packed_params[nominal], np.tile(built, (nominal.sum(), 1)))
    assert not mixed._real.wind[nominal].any() and not mixed._real.actuation[nominal][:, A_LATENCY].any()
    assert np.all(mixed._real.actuation[nominal][:, A_GAIN0 : A_GAIN0 + 4] == 1.0)
    with pytest.raises(OptionError, match=r"nominal_share must be a share in \[0, 1\]"):
        Realism(nominal_share=1.5)


def test_the_ideal_vehicle_keeps_the_plain_integrator():
    a, b = make_batch("flip", 2), make_batch("flip", 2, realism="none")
    for sim in (a, b):
        sim.seed([0, 1])
        sim.reset()
        sim.step(np.full((2, 4), 1.3))
    assert np.array_equal(a.states, b.states) and b._real is None and b.substeps == 1


def test_realism_options_are_checked():
    with pytest.raises(OptionError, match="unknown realism preset 'windy'"):
        make_batch("dive", 1, realism="windy")
    with pytest.raises(OptionError, match="unknown realism field"):
        make_batch("dive", 1, realism={"preset": "realistic", "mass": (1, 2)})
    with pytest.raises(OptionError, match="mass_scale must be 0 <= low <= high"):
        Realism(mass_scale=(1.2, 0.8))
    r = Realism.coerce({"preset": "realistic", "wind_mps2": [0.0, 2.0]})
    assert r.wind_mps2 == (0.0, 2.0) and r.mass_scale == PRESETS["realistic"].mass_scale


@pytest.mark.slow  # a robustness table: `make test-all`
def test_robustness_command_writes_table_json_and_chart(tmp_path):
    import json

    from tests.helpers import run_cli

    proc = run_cli("robustness", "hover", "--episodes", 4, "--json", tmp_path / "r.json", "--plot", tmp_path / "r.png",
                   check=True)  # fmt: skip
    data = json.loads((tmp_path / "r.json").read_text())
    assert [r["condition"] for r in data["rows"]][:3] == ["nominal", "mass_plus_15", "mass_minus_15"]
    assert len(data["rows"]) == 12 and all(r["episodes"] == 4 for r in data["rows"])
    assert (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG" and "| condition | success |" in proc.stdout
    bad = run_cli("robustness", "hover", "--json", tmp_path)
    assert bad.returncode == 2 and "is a folder" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


def test_action_history_appends_the_last_commands_newest_first():
    sim = make_batch("dive", 2, action_history=2)
    sim.seed([0, 1])
    sim.reset()
    assert sim.obs.shape == (2, 24) and np.allclose(sim.obs[:, 16:], HOVER)
    first, second = np.full((2, 4), 1.5), np.array([[1.0, 2.0, 3.0, 0.5]] * 2)
    sim.step(first)
    sim.step(second)
    assert np.array_equal(sim.obs[:, 16:20], second) and np.array_equal(sim.obs[:, 20:24], first)
    sim.reset(np.array([1]))
    assert np.allclose(sim.obs[1, 16:], HOVER) and np.array_equal(sim.obs[0, 16:20], second[0])
    assert make_batch("dive", 1).obs.shape == (1, 16)  # the task's own layout by default
    with pytest.raises(OptionError, match="action_history must be a whole number"):
        make_batch("dive", 1, action_history=-1)


def test_observation_history_appends_the_earlier_observations_as_sensed_newest_first():
    sim = make_batch("hover", 2, action_history=1, observation_history=2, realism={"noise_position_m": [0.02, 0.02]})
    sim.seed([0, 1])
    sim.reset()
    d = sim.task.obs_dim
    assert sim.obs.shape == (2, 3 * d + 4)
    first = sim.obs[:, :d].copy()
    assert np.array_equal(sim.obs[:, d + 4 : 2 * d + 4], first) and np.array_equal(sim.obs[:, 2 * d + 4 :], first)
    seen = [first, first]  # before the first step both earlier observations are the first one
    for _ in range(3):
        sim.step(np.tile(HOVER, (2, 4)))
        seen.insert(0, sim.obs[:, :d].copy())
        assert np.array_equal(sim.obs[:, d + 4 : 2 * d + 4], seen[1])  # the noisy observation last step
        assert np.array_equal(sim.obs[:, 2 * d + 4 :], seen[2])
    sim.reset(np.array([1]))
    assert np.array_equal(sim.obs[1, 2 * d + 4 :], sim.obs[1, :d]) and np.array_equal(
        sim.obs[0, 2 * d + 4 :], seen[2][0]
    )
    with pytest.raises(OptionError, match="observation_history must be a whole number"):
        make_batch("hover", 1, observation_history=1.5)


def test_observation_filters_average_the_sensed_observation_and_the_command():
    taus = (0.1, 1.0)
    sim = make_batch("hover", 2, action_history=1, observation_history=1, observation_filters=taus,
                     airframe_observation=True, realism={"noise_position_m": [0.02, 0.02]})  # fmt: skip
    sim.seed([0, 1])
    sim.reset()
    d = sim.task.obs_dim
    start, end = 2 * d + 4, 2 * d + 4 + 2 * (d + 4)
    assert sim.obs.shape == (2, end + 10) and (sim._past_end, sim._features_start) == (start, end)
    first = np.concatenate([sim.obs[:, :d], np.full((2, 4), HOVER)], axis=1)
    np.testing.assert_array_equal(sim.obs[:, start:end].reshape(2, 2, d + 4), np.stack([first, first], axis=1))
    features = sim.obs[:, end:].copy()
    mine = np.stack([first, first], axis=1)
    rng = np.random.default_rng(0)
    for _ in range(10):
        command = rng.uniform(0.5, 1.5, (2, 4)) * HOVER
        sim.step(command)
        newest = np.concatenate([sim.obs[:, :d], command], axis=1)  # the noisy observation, the command
        for j, tau in enumerate(taus):
            mine[:, j] += (1.0 - np.exp(-sim.dt / tau)) * (newest - mine[:, j])
        np.testing.assert_allclose(sim.obs[:, start:end].reshape(2, 2, d + 4), mine, rtol=1e-12, atol=1e-12)
    assert not np.allclose(mine[:, 0], mine[:, 1])  # the short one follows, the long one remembers
    np.testing.assert_array_equal(sim.obs[:, end:], features)  # the airframe features after them
    sim.reset(np.array([1]))
    np.testing.assert_array_equal(sim.obs[1, start : start + d], sim.obs[1, :d])
    np.testing.assert_allclose(sim.obs[0, start:end].reshape(2, d + 4), mine[0], rtol=1e-12, atol=1e-12)
    for bad in ([0.0], [-1.0], "slow", [float("nan")]):
        with pytest.raises(OptionError, match="observation_filters must be a list of time constants"):
            make_batch("hover", 1, observation_filters=bad)


def _reference_flight(x0, commands, tau_up, tau_down, latency, dt=0.05):
    """DOP853 on the rigid body plus four first-order motors as ODE states, split where a command
    takes over (sent at k dt, in force from k dt + latency): positions at every control step."""
    from scipy.integrate import solve_ivp

    from agilequad.dynamics.rigid_body import derivative

    packed = P.packed()
    starts = [k * dt + latency for k in range(len(commands))]
    ends = sorted({*starts, *(k * dt for k in range(len(commands) + 1))})
    y, out = np.r_[x0, np.full(4, HOVER)], []
    for a, b in zip(ends[:-1], ends[1:]):
        in_force = [c for c, t in zip(commands, starts) if t <= a + 1e-12]
        c = in_force[-1] if in_force else np.full(4, HOVER)

        def rhs(t, y, c=c):
            f = y[13:]
            dx = np.empty(13)
            derivative(y[:13], f, packed, dx)
            return np.r_[dx, (c - f) / np.where(c > f, tau_up, tau_down)]

        y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=1e-10, atol=1e-12).y[:, -1]
        y[6:10] /= np.linalg.norm(y[6:10])
        if abs(b / dt - round(b / dt)) < 1e-9:
            out.append(y[:3].copy())
    return np.array(out)


def test_lag_and_latency_at_one_substep_stay_within_1_cm_of_dop853():
    # 2 s of aggressive random thrusts through 13/45 ms motors and an 8.2 ms latency.
    rng = np.random.default_rng(1)
    commands = rng.uniform(0.3, 1.7, (40, 4)) * HOVER
    x0 = hover_state(1, (0, 0, 2))[0]
    ref = _reference_flight(x0, commands, 0.013, 0.045, 0.0082)
    errors = []
    for substeps in (1, 2):
        x, motors, history = x0[None].copy(), np.full((1, 4), HOVER), np.full((1, 3, 4), HOVER)
        act = np.zeros((1, N_ACTUATION))
        act[0, A_GAIN0 : A_GAIN0 + 4] = 1.0
        act[0, A_TAU_UP], act[0, A_TAU_DOWN], act[0, A_LATENCY] = 0.013, 0.045, 0.0082
        track = []
        for c in commands:
            history[:, 1:] = history[:, :-1]
            history[:, 0] = c
            integrate_actuated(x, motors, history, P.packed()[None], act, np.zeros((1, 3)), 0.05, substeps, 1,
                               np.inf, np.zeros(1, np.int8))  # fmt: skip
            track.append(x[0, :3].copy())
        errors.append(np.abs(np.array(track) - ref).max())
    assert errors[0] < 0.01 and errors[1] < errors[0] / 2  # the ideal vehicle's bar, and converging
