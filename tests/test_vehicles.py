"""The airframe presets (docs/vehicles.md): hover thrust, thrust-to-weight, motor lag, and the
report's vehicle unchanged."""

import math

import numpy as np
import pytest

from agilequad.dynamics.params import VehicleParams
from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES, airframe
from agilequad.envs import make_batch
from agilequad.envs.options import SimOptions
from agilequad.errors import OptionError

# What docs/vehicles.md states for each preset: (mass kg, thrust-to-weight, motor time constant s).
STATED = {"report": (0.5, 3.0, 0.0), "crazyflie": (0.027, 1.966, 0.072), "racer5": (0.73, 6.268, 0.05)}


@pytest.mark.parametrize("name", sorted(VEHICLES))
def test_hover_thrust_and_thrust_to_weight(name):
    a = airframe(name)
    mass, thrust_to_weight, tau = STATED[name]
    assert a.mass_kg == mass
    assert a.thrust_to_weight == pytest.approx(thrust_to_weight, abs=5e-4)
    assert a.motor_lag() == (tau, tau)
    # The thrust curve at the hover command lifts exactly the weight, and the env flies that.
    hover = a.thrust(a.command(a.hover_thrust_n))
    assert 4.0 * hover == pytest.approx(mass * 9.81, rel=1e-12)
    batch = make_batch("hover", 1, SimOptions(vehicle=name))
    assert batch.hover_thrusts[0] == pytest.approx(a.hover_thrust_n, rel=1e-12)
    assert batch.max_thrusts[0] == pytest.approx(a.max_thrust_n, rel=1e-12)


def _at_rest(batch):
    batch.reset()
    batch.states[:] = 0.0
    batch.states[:, 2] = 10.0
    batch.states[:, 6] = 1.0


@pytest.mark.parametrize("name", ["crazyflie", "racer5"])
def test_motor_step_response_has_the_stated_time_constant(name):
    """All four motors stepped from hover to full thrust at t = 0: one control step of exactly τ
    later each motor is 1 - 1/e of the way, and the climb speed is the integral of that
    exponential, (4 / m) ΔF (τ - τ (1 - e^-1)) (the body feels the lag, not only the motor)."""
    a = airframe(name)
    tau = a.motor_tau_up_s
    batch = make_batch("hover", 1, SimOptions(vehicle=name, control_rate_hz=1.0 / tau))
    _at_rest(batch)
    hover, full = a.hover_thrust_n, a.max_thrust_n
    batch.step(np.full((1, 4), full))
    motors = batch._real.motors[0].copy()
    assert motors == pytest.approx(np.full(4, hover + (full - hover) * (1.0 - math.exp(-1.0))), rel=1e-9)
    climb = 4.0 * (full - hover) / a.mass_kg * (tau - tau * (1.0 - math.exp(-1.0)))
    assert batch.states[0, 5] == pytest.approx(climb, rel=1e-6)
    # And back down: falling, the same time constant.
    batch.step(np.full((1, 4), hover))
    back = hover + (motors[0] - hover) * math.exp(-1.0)
    assert batch._real.motors[0] == pytest.approx(np.full(4, back), rel=1e-9)


def test_report_vehicle_is_the_default_bit_for_bit():
    """``vehicle="report"`` flies exactly what no vehicle flies (every shipped pilot's numbers)."""
    runs = []
    for options in (SimOptions(realism="realistic"), SimOptions(realism="realistic", vehicle="report")):
        batch = make_batch("hover", 4, options)
        batch.seed(range(4))
        batch.reset()
        rng = np.random.default_rng(0)
        for _ in range(30):
            batch.step(rng.uniform(0.0, batch.max_thrust, (4, 4)))
        runs.append((batch.states.copy(), batch.reward.copy()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert airframe("report").params() == VehicleParams()


def test_realism_around_an_airframe_adds_its_motor_lag():
    """``realistic`` on the Crazyflie: its drawn time constants are the airframe's 72 ms plus the
    preset's 10-40 ms (rising) and 10-60 ms (falling); its other spreads are relative already."""
    batch = make_batch("hover", 64, SimOptions(vehicle="crazyflie", realism="realistic"))
    batch.seed(range(64))
    batch.reset()
    act = batch._real.actuation
    up, down = act[:, 4], act[:, 5]
    assert up.min() >= 0.082 and up.max() <= 0.112 and np.ptp(up) > 0.02
    assert down.min() >= 0.082 and down.max() <= 0.132
    masses = [batch.vehicle(i).mass_kg for i in range(64)]
    assert 0.8 * 0.027 <= min(masses) and max(masses) <= 1.2 * 0.027


def test_params_change_single_fields_of_the_airframe():
    batch = make_batch("hover", 1, SimOptions(vehicle="crazyflie", params={"mass_kg": 0.030}))
    assert batch.params.mass_kg == 0.030
    assert batch.params.ixx == airframe("crazyflie").inertia_kgm2[0]
    assert batch.config()["airframe"] == "crazyflie"


def test_unknown_vehicle_is_one_line():
    with pytest.raises(OptionError, match="unknown vehicle 'cf3'; choose one of report, crazyflie, racer5, any"):
        SimOptions(vehicle="cf3")


def test_thrust_curve_inverts_and_never_pulls():
    for a in VEHICLES.values():
        u = np.linspace(0.0, 1.0, 11)
        t = a.thrust(u)
        assert (t >= 0.0).all() and t[-1] == pytest.approx(a.max_thrust_n)
        positive = t > 0.0
        assert a.command(t[positive]) == pytest.approx(u[positive], abs=1e-12)


def test_command_mode_goes_through_the_thrust_curve():
    a = airframe("racer5")
    batch = make_batch("hover", 1, SimOptions(vehicle="racer5", action_mode="command", action_history=1))
    batch.reset()
    hover_u = float(a.command(a.hover_thrust_n))
    assert batch.obs[0, -4:] == pytest.approx(np.full(4, hover_u))  # the history starts at the hover command
    u = np.array([[0.0, 0.3, 0.7, 1.0]])
    batch.step(u)
    assert batch.thrusts[0] == pytest.approx(a.thrust(u[0]), rel=1e-12)
    assert batch.obs[0, -4:] == pytest.approx(u[0])  # the commands, not newtons
    assert list(batch.action_high) == [1.0] * 4


def test_any_vehicle_draws_an_airframe_per_drone_and_a_batch_is_its_singles():
    options = SimOptions(vehicle="any", action_mode="command", realism="realistic", control_rate_hz=100)
    batch = make_batch("hover", 6, options)
    batch.seed(range(6))
    batch.reset()
    masses = [batch.vehicle(i).mass_kg for i in range(6)]
    assert len(set(masses)) == 6 and 0.025 * 0.8 <= min(masses) and max(masses) <= 1.5 * 1.2
    rng = np.random.default_rng(1)
    actions = rng.uniform(0.3, 0.8, (20, 6, 4))
    for a in actions:
        batch.step(a)
    for i in (0, 4):
        single = make_batch("hover", 1, options)
        single.seed([i])
        single.reset()
        for a in actions:
            single.step(a[i : i + 1])
        assert np.array_equal(single.states[0], batch.states[i])
    with pytest.raises(OptionError, match="action_mode='command'"):
        SimOptions(vehicle="any")


def test_held_out_airframes_fly_by_name():
    for name, a in HELD_OUT.items():
        batch = make_batch("hover", 1, SimOptions(vehicle=name, action_mode="command"))
        assert batch.params.mass_kg == pytest.approx(a.mass_kg)
        assert 1.7 <= a.thrust_to_weight <= 6.0


def test_cli_flies_a_controller_on_another_airframe_but_not_a_pilot_of_newtons():
    from tests.helpers import run_cli

    bad = run_cli("eval", "hover", "--pilot", "hover", "--vehicle", "crazyflie", "--episodes", 2)
    assert bad.returncode != 0 and "only a pilot of motor commands" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    ok = run_cli("eval", "hover", "--controller", "geometric", "--vehicle", "crazyflie", "--episodes", 10, check=True)
    assert "100.0 %" in ok.stdout


@pytest.mark.parametrize("course", ["report", "random"])
def test_courses_scale_with_the_airframes_size(course):
    """A course's lengths scale by the airframe's tip-to-tip size over the report vehicle's; its
    normals and its gate count stay, and the same seed draws the same (scaled) random course."""
    flown = {}
    for vehicle in ("report", "crazyflie", "racer5"):
        batch = make_batch("slalom", 3, vehicle=vehicle, course=course)
        batch.seed(range(3))
        batch.reset()
        flown[vehicle] = batch
    report = flown["report"]
    for vehicle in ("crazyflie", "racer5"):
        batch = flown[vehicle]
        s = airframe(vehicle).size_m / airframe("report").size_m
        assert batch.task.scale == pytest.approx(s)
        gates, base = batch.episode["gates"], report.episode["gates"]
        np.testing.assert_allclose(gates[..., [0, 1, 2, 5, 6, 7]], s * base[..., [0, 1, 2, 5, 6, 7]])
        np.testing.assert_array_equal(gates[..., 3:5], base[..., 3:5])
        np.testing.assert_array_equal(batch.episode["n_gates"], report.episode["n_gates"])
        np.testing.assert_allclose(batch.episode["bounds"], s * report.episode["bounds"])
        # the start: its lengths scale, the small start perturbations (±0.1 m) do not
        assert np.abs(batch.states[:, :3] - s * np.asarray(report.task.start)).max() <= 0.1 + 1e-12
    assert report.task.scale == 1.0


def test_a_course_scaled_up_gets_more_time_and_one_scaled_down_keeps_its_own():
    """The time limit grows with the course (the same speeds fly it), never shrinks below 20 s."""
    steps = {
        v: make_batch("slalom", 1, vehicle=v, course="random").max_episode_steps
        for v in ("report", "crazyflie", "racer5")
    }
    s = airframe("racer5").size_m / airframe("report").size_m
    assert steps["report"] == steps["crazyflie"] == 400
    assert steps["racer5"] == round(400 * s)
    assert make_batch("slalom", 1, vehicle="racer5", max_episode_steps=300).max_episode_steps == 300


def test_a_course_says_which_airframe_it_is_for_and_course_scale_overrides(tmp_path):
    path = tmp_path / "small.yaml"
    path.write_text("vehicle: crazyflie\ngates:\n  - {center: [0.5, 4.0, 0.8], size: [0.6, 0.6]}\nstart: [0, 0, 0.8]\n")
    own = make_batch("slalom", 1, vehicle="crazyflie", course=str(path))
    assert own.task.scale == 1.0 and own.task.gates[0, 6] == 0.3
    other = make_batch("slalom", 1, vehicle="report", course=str(path))
    assert other.task.scale == pytest.approx(airframe("report").size_m / airframe("crazyflie").size_m)
    fixed = make_batch("slalom", 1, vehicle="racer5", course="report", course_scale=0.5)
    assert fixed.task.scale == 0.5 and fixed.task.start == (0.0, 0.0, 1.0)
    with pytest.raises(OptionError, match="course_scale"):
        make_batch("slalom", 1, course_scale=-1.0)
    with pytest.raises(OptionError, match="course_vehicle"):
        make_batch("slalom", 1, course_vehicle="blimp")


def test_airframe_features_describe_the_airframe_as_it_flies_before_the_dial():
    from agilequad.dynamics.vehicles import N_AIRFRAME_FEATURES

    cf = VEHICLES["crazyflie"]
    plain = make_batch("hover", 2, vehicle="crazyflie", action_mode="command", action_history=2, observation_history=1)
    told = make_batch("hover", 2, vehicle="crazyflie", action_mode="command", action_history=2, observation_history=1,
                      airframe_observation=True)  # fmt: skip
    assert told.obs_dim == plain.obs_dim + N_AIRFRAME_FEATURES
    for sim in (plain, told):
        sim.seed([0, 1])
        sim.reset()
    f = told.obs[0, plain.obs_dim :]
    arm = cf.rotor_spacing_m / math.sqrt(2.0)
    c0, c1, c2 = cf.thrust_curve
    tw = 4.0 * cf.params().max_thrust_n / (cf.mass_kg * 9.81)
    expected = [math.log(cf.mass_kg / 0.2), tw, math.log(cf.inertia_kgm2[0] / (cf.mass_kg * arm**2)),
                cf.inertia_kgm2[2] / cf.inertia_kgm2[0], math.log(arm / 0.1), cf.torque_ratio_m / 0.015,
                cf.motor_tau_up_s / 0.1, cf.motor_tau_down_s / 0.1, 0.0, c2 / (c1 + c2)]  # fmt: skip
    np.testing.assert_allclose(f, expected, rtol=1e-3)
    assert 1.8 < f[1] < 2.1  # the Crazyflie's thrust-to-weight
    np.testing.assert_array_equal(told.obs[:, : plain.obs_dim], plain.obs)  # the rest is unchanged
    hover = np.full((2, 4), 0.6)
    for _ in range(3):
        plain.step(hover)
        told.step(hover)
    np.testing.assert_array_equal(told.obs[:, : plain.obs_dim], plain.obs)
    np.testing.assert_array_equal(told.obs[0, plain.obs_dim :], f)  # constant through the episode

    # Drawn airframes under realism: the drawn mass, and the dial's entry stays the last.
    sim = make_batch("dive", 3, realism="realistic", aggressiveness="random", observation_history=1,
                     airframe_observation=True)  # fmt: skip
    sim.seed([0, 1, 2])
    sim.reset()
    masses = [sim.vehicle(i).mass_kg for i in range(3)]
    assert len(set(masses)) == 3
    np.testing.assert_allclose(sim.obs[:, -1 - N_AIRFRAME_FEATURES], np.log(np.array(masses) / 0.2))
    np.testing.assert_array_equal(sim.obs[:, -1], sim.dial)
    with pytest.raises(OptionError, match="airframe_observation must be true or false"):
        SimOptions(airframe_observation=1)
