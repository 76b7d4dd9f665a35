"""Time-optimal references (agilequad optimal): closed forms, bounds, and the simulator's replay."""

import json
import math

import numpy as np
import pytest

pytest.importorskip("casadi", reason="agilequad optimal needs CasADi: pip install 'agilequad[optimal]'")

from agilequad.evaluation import optimal  # noqa: E402
from agilequad.evaluation.lower_bound import distance_bound  # noqa: E402
from tests.helpers import run_cli  # noqa: E402


@pytest.fixture(scope="module")
def flip():
    return optimal.solve_flip()


@pytest.fixture(scope="module")
def course():
    gates, start = optimal.course_of(None)
    return gates, start, optimal.solve_course(gates, start)


def test_descent_closed_form_is_the_bang_bang_time():
    # 19 m at T/W 3: free fall at g to v, braking at 2 g: 19 = v^2 / 2g + v^2 / 4g, t = v / g + v / 2g.
    v = math.sqrt(4 * 9.81 * 19 / 3)
    assert optimal.descent_time(19.0) == pytest.approx(1.5 * v / 9.81, rel=1e-12)
    assert optimal.descent_time(19.0) == pytest.approx(2.41, abs=0.005)


def test_full_dynamics_dive_to_rest_equals_the_closed_form():
    # A success set shrunk to a point at rest: the full dynamics can do no better than upright bang-bang.
    s = optimal.solve_dive(20.0, zone_half_height_m=1e-4, max_vertical_speed_mps=1e-4, zone_radius_m=1e-3,
                           inverted=False)  # fmt: skip
    assert s.success
    assert s.time_s == pytest.approx(optimal.descent_time(19.0), abs=2e-3)
    into = optimal.solve_dive(20.0, inverted=False)
    assert into.success and into.time_s == pytest.approx(into.details["closed_form_into_set_s"], abs=1e-3)
    assert into.time_s >= into.details["closed_form_into_set_s"] - 1e-6


def test_rolling_over_beats_the_upright_dive_and_replays():
    """At T/W 3 thrusting downwards, inverted, then rolling back to brake reaches the success set
    sooner than free fall and braking upright; the solved thrusts replay open-loop in the
    simulator to the solved states, within the gyro limit."""
    best = optimal.solve_dive(20.0)
    assert best.success and best.details["guess"] == "inverted"
    assert best.time_s < best.details["upright_s"] - 0.3  # 1.93 s against 2.33 s
    assert best.time_s == best.details["inverted_s"]
    tilt = np.degrees(np.arccos(np.clip(1 - 2 * (best.states[:, 7] ** 2 + best.states[:, 8] ** 2), -1, 1)))
    assert tilt.max() > 150.0 and np.linalg.norm(best.states[:, 10:13], axis=1).max() <= 35.0 + 1e-6
    assert np.abs(optimal.replay(best)[:, :3] - best.states[:, :3]).max() < 1e-3


def test_the_dive_s_references_per_start_are_upright_unless_told():
    """The agility ratios' dive references: the upright closed form from each episode's start, or
    with ``upright=False`` each start solved both ways (the rolled-over flight, faster)."""
    from agilequad.evaluation.agility import _reference_starts, reference_times

    starts, task = _reference_starts("dive", {}, 2, 1_000_000)
    into = task.options.target[2] + task.options.zone_half_height_m
    closed = [
        optimal.descent_time(s["state"][2] - into, end_speed_mps=task.options.max_vertical_speed_mps) for s in starts
    ]
    upright = reference_times("dive", {}, 2)
    assert upright == pytest.approx(closed, abs=1e-12) and closed[0] != closed[1]
    rolled = reference_times("dive", {}, 2, upright=False)
    assert np.all(rolled < upright - 0.2)


def test_the_flip_turns_a_full_roll_and_ends_level(flip):
    assert flip.success and 0.45 < flip.time_s < 0.7
    end = flip.states[-1]
    assert end[6] < 0 and 1 - 2 * (end[7] ** 2 + end[8] ** 2) >= math.cos(math.radians(10)) - 1e-6
    assert np.linalg.norm(end[10:13]) <= 1 + 1e-6
    assert flip.details["turn_360_s"] == pytest.approx(flip.time_s, abs=0.02)
    assert (flip.states[:, 2] >= 1 - 1e-6).all() and (flip.states[:, 2] <= 3 + 1e-6).all()
    spinning = optimal.solve_flip(may_spin=True)
    assert spinning.success and spinning.time_s < flip.time_s  # stopping the spin takes time


def test_every_airframe_flips_about_its_roll_axis():
    """The Crazyflie's inertias are near equal and its yaw torque strong: without the roll-axis
    bound the program "flipped" it about a pitched and yawed axis, which the quaternion's sign
    accepts; the turn must be the roll the flip task counts (docs/vehicles.md)."""
    from agilequad.dynamics.vehicles import airframe

    frame = airframe("crazyflie")
    s = optimal.solve_flip(frame.params(), motor_tau_s=min(frame.motor_lag()), intervals=24)
    assert s.success
    assert np.abs(s.states[:, 8:10]).max() <= optimal.ROLL_AXIS_SLACK + 1e-6
    assert s.details["turn_360_s"] == pytest.approx(s.time_s, abs=0.02)
    assert s.time_s >= 2 * math.pi / frame.max_body_rate_radps  # never faster than the gyro limit allows


def test_lagging_motors_and_held_commands_only_slow_the_flip(flip):
    lagged = optimal.solve_flip(motor_tau_s=0.04)
    assert lagged.success and lagged.time_s > flip.time_s + 0.02  # 40 ms of lag costs more than 20 ms
    held = optimal.held_flip_time(0.05)
    assert held.success and held.time_s >= flip.time_s - 1e-9
    steps = held.time_s / 0.05
    assert steps == pytest.approx(round(steps), abs=1e-9)  # whole control periods
    # One period fewer is infeasible: the search stopped at the first feasible count.
    fewer = optimal.solve_flip(intervals=round(steps) - 1, duration_s=held.time_s - 0.05)
    assert not fewer.success


def test_full_dynamics_course_is_never_faster_than_the_point_mass(course):
    gates, start, solution = course
    assert solution.success
    assert solution.time_s >= solution.details["point_mass_s"] - 1e-6
    assert 4.96 < solution.details["point_mass_s"] < 5.06  # no margin: 4.96 s; 0.2 m: 5.06 s; 0.18 m between
    g, s = optimal.course_of("random", 2)
    full = optimal.solve_course(g, s)
    assert full.success and full.time_s >= full.details["point_mass_s"] - 1e-6
    assert full.time_s >= distance_bound(g, s)  # and above the proven bound


def test_point_mass_agrees_with_the_independent_slsqp_solution():
    gates, start = optimal.course_of(None)
    ipopt = optimal.solve_point_mass(gates, start)
    assert ipopt["status"] == "Solve_Succeeded"
    assert ipopt["time_s"] == pytest.approx(4.96, abs=0.02)  # docs/slalom.md: 4.96 s by SLSQP


def test_the_course_passes_every_opening_less_the_radius(course):
    gates, _, solution = course
    r = solution.details["margin_m"]
    for k, j in enumerate(solution.phase_ends):
        rel = solution.states[j, :3] - gates[k, :3]
        n = gates[k, 3:5]
        assert abs(rel[0] * n[0] + rel[1] * n[1]) < 1e-6
        assert abs(-rel[0] * n[1] + rel[1] * n[0]) <= gates[k, 5] - r + 1e-6
        assert abs(rel[2]) <= gates[k, 6] - r + 1e-6


@pytest.mark.parametrize("which", ["flip", "dive", "course", "hover"])
def test_the_thrusts_replayed_open_loop_follow_the_solved_states(which, flip, course):
    if which == "flip":
        s = flip
    elif which == "dive":
        s = optimal.solve_dive()
    elif which == "course":
        s = course[2]
    else:
        start = np.zeros(13)
        start[:3], start[3:6], start[6:10] = (0.5, -0.3, 2.4), (1.0, 0.5, -0.5), (0.97, 0.2, -0.1, 0.1)
        start[6:10] /= np.linalg.norm(start[6:10])
        s = optimal.solve_hover(start, (0.0, 0.0, 2.0))
        assert s.success and np.linalg.norm(s.states[-1, :3] - (0, 0, 2)) <= 0.1 + 1e-6
    assert s.success
    assert (s.thrusts >= -1e-6).all() and (s.thrusts <= optimal.VehicleParams().max_thrust_n + 1e-6).all()
    flown = optimal.replay(s)
    # The same RK4 as the solver's, plus the simulator's quaternion renormalisation: within 1 mm.
    assert np.abs(flown[:, :3] - s.states[:, :3]).max() < 1e-3
    assert np.abs(flown[:, 3:6] - s.states[:, 3:6]).max() < 1e-2


def test_cli_writes_the_solution_and_plot_draws_it_beside_a_pilot(tmp_path):
    out = tmp_path / "opt"
    proc = run_cli("optimal", "dive", "--out", out, check=True)
    assert "time-optimal 1.934 s" in proc.stdout and "closed form" in proc.stdout
    assert "upright (free fall, then braking): 2.329 s" in proc.stdout
    upright = run_cli("optimal", "dive", "--upright", "--out", tmp_path / "up", check=True)
    assert "time-optimal 2.329 s" in upright.stdout
    summary = json.loads((out / "optimal.json").read_text())
    assert summary["solver_status"] == "Solve_Succeeded" and summary["solve_s"] > 0
    rows = (out / "optimal.csv").read_text().splitlines()
    assert rows[0].startswith("t,x,y,z") and len(rows) == summary["intervals"] + 2
    assert set(np.load(out / "optimal.npz").files) == {"t", "states", "thrusts", "phase_ends"}
    plots = tmp_path / "plots"
    run_cli("plot", "dive", "--optimal", out, "--out", plots, check=True)
    assert (plots / "dive_vs_optimal.png").stat().st_size > 10_000


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("optimal", "flip", "--course", "random"), "--course is for tasks with courses"),
        (("optimal", "slalom", "--course", "nowhere.yaml"), "no such course file"),
        (("plot", "dive", "--optimal", "nowhere"), "no optimal solution at nowhere"),
    ],
)
def test_cli_refuses_in_one_line(args, message):
    proc = run_cli(*args)
    assert proc.returncode == 2 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
