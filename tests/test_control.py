"""The classical controllers (agilequad.control): their parts, and that they fly the tasks."""

import subprocess
import sys

import numpy as np
import pytest

from agilequad.control import controller_pilot
from agilequad.control.base import ControllerError, read_state, rotations
from agilequad.control.minsnap import MinimumSnap
from agilequad.control.references import Descent, trapezoid
from agilequad.envs import make_batch
from agilequad.evaluation import evaluate


def test_minimum_snap_passes_its_waypoints_at_their_velocities_and_starts_at_rest():
    points = np.array([[0.0, 0.0], [10.0, 5.0], [20.0, 0.0], [30.0, 5.0]])
    velocities = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 0.0], [5.0, 0.0]])
    path = MinimumSnap(points, velocities, np.array([4.0, 2.5, 2.5]))
    for t, p in zip(path.starts, points):
        assert np.allclose(path.sample(t)[0], p, atol=1e-8)
    assert np.allclose(path.sample(path.starts[2])[1], velocities[2], atol=1e-8)
    eps = 1e-6
    for t in path.starts[1:-1]:  # acceleration continuous across an inner waypoint
        assert np.allclose(path.sample(t - eps)[2], path.sample(t + eps)[2], atol=1e-4)
    assert np.allclose(path.sample(1e-9)[1], 0.0, atol=1e-6) and np.allclose(path.sample(1e-9)[2], 0.0, atol=1e-5)


def test_minimum_snap_along_a_line_at_constant_speed_does_not_swing_back():
    """With the velocities fixed the curve cannot oscillate as the position-only spline does."""
    points = np.array([[0.0], [15.0], [30.0], [45.0], [60.0], [75.0], [79.0]])
    velocities = np.array([[0.0], [5.0], [5.0], [5.0], [5.0], [5.0], [5.0]])
    path = MinimumSnap(points, velocities, np.array([6.0, 3.0, 3.0, 3.0, 3.0, 0.8]))
    ts = np.linspace(0.0, path.duration, 400)
    assert (np.diff([path.sample(t)[0][0] for t in ts]) >= -1e-9).all()


def test_the_descent_is_the_trapezoid_and_ends_at_rest_on_the_target():
    t1, t2, t3, peak = trapezoid(19.0, 6.0, 9.0, 12.0)
    assert peak <= 12.0 and t2 == 0.0  # 19 m is too short to reach 12 m/s
    assert 0.5 * 6 * t1**2 + peak * t2 + peak * t3 - 0.5 * 9 * t3**2 == pytest.approx(19.0)
    ref = Descent(np.array([[0.0, 0.0, 20.0]]), np.array([[0.0, 0.0, 1.0]]), 6.0, 9.0, 12.0)
    p, v, _ = ref.at(t1 + t2 + t3 + 1.0)
    assert np.allclose(p, [[0, 0, 1]]) and np.allclose(v, 0.0)


def test_the_controllers_read_the_flips_angles_as_the_true_attitude():
    for options in ({}, {"axis": "pitch"}):
        sim = make_batch("flip", 8, **options)
        sim.seed(list(range(8)))
        sim.reset()
        sim.states[:, 6:10] = np.random.default_rng(0).normal(size=(8, 4))
        sim.states[:, 6:10] /= np.linalg.norm(sim.states[:, 6:10], axis=1, keepdims=True)
        sim.step(np.full((8, 4), sim.hover_thrusts[0]))
        _, _, R, _ = read_state("flip", sim.obs, options.get("axis") == "pitch")
        assert np.allclose(R, rotations(sim.states[:, 6:10]), atol=1e-6)


FEEDBACK = ["cascade", "geometric"]
"""The controllers cheap enough to fly ten episodes of every task in the fast tier (the MPC
solves a program per drone per step: its own tests fly fewer)."""


@pytest.mark.parametrize("name", FEEDBACK)
@pytest.mark.parametrize("task", ["dive", "flip", "slalom"])
def test_each_controller_flies_the_task_on_the_nominal_vehicle(name, task):
    pilot = controller_pilot(name, task)
    result = evaluate(task, pilot, 10, env_kwargs=pilot.env_kwargs)
    assert result.success_rate == 1.0


def test_a_course_scaled_to_the_crazyflie_is_flown_at_the_scaled_speed():
    # The Crazyflie's courses are 0.367 of the report's: at 6 m/s the controllers missed gates in 9
    # of 10 random courses; at 6 m/s times the scale the path takes as long as on the report's.
    pilot = controller_pilot("cascade", "slalom")
    kwargs = {**pilot.env_kwargs, "course": "random"}
    small = evaluate("slalom", pilot, 10, env_kwargs={**kwargs, "vehicle": "crazyflie"})
    full = evaluate("slalom", pilot, 10, env_kwargs=kwargs)
    assert small.success_rate >= 0.9
    assert abs(small.metrics["course_time_s"] - full.metrics["course_time_s"]) < 0.5


@pytest.mark.parametrize(
    "task", ["dive", "flip", *(pytest.param(t, marks=pytest.mark.slow) for t in ("hover", "track", "slalom"))]
)
def test_the_mpc_flies_every_task_on_the_nominal_vehicle(task):
    pytest.importorskip("casadi", reason="the mpc controller needs CasADi (agilequad[optimal])")
    pilot = controller_pilot("mpc", task)
    assert evaluate(task, pilot, 3, env_kwargs=pilot.env_kwargs).success_rate == 1.0


def test_the_mpc_first_move_is_the_programs_and_the_guess_moves_on():
    pytest.importorskip("casadi", reason="the mpc controller needs CasADi (agilequad[optimal])")
    from agilequad.control.mpc import advance, quaternions
    from agilequad.dynamics.rotations import quaternion_to_rotation_matrix

    q = np.random.default_rng(0).normal(size=(20, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    R = np.stack([quaternion_to_rotation_matrix(row) for row in q])
    assert np.allclose(quaternions(R), q, atol=1e-9)
    nodes = np.array([[0.0, 1.0, 2.0, 3.0]])
    assert np.allclose(advance(nodes, 0.25), [[0.25, 1.25, 2.25, 3.0]])


def test_the_mpc_gives_a_diverged_drone_hover_thrust_and_flies_the_rest():
    pytest.importorskip("casadi", reason="the mpc controller needs CasADi (agilequad[optimal])")
    from agilequad.envs import make_batch

    pilot = controller_pilot("mpc", "track")
    sim = make_batch("track", 3, **pilot.env_kwargs)
    sim.seed([0, 1, 2])
    sim.reset()
    obs = sim.obs.copy()
    obs[1, 6:10], obs[1, 10:13] = 0.0, -1e6  # what the env leaves of a diverged drone's observation
    thrusts = pilot.bind(sim)(obs)
    assert np.all(np.isfinite(thrusts)) and np.allclose(thrusts[1], sim.params.hover_thrust_n)
    assert not np.allclose(thrusts[0], sim.params.hover_thrust_n)


@pytest.mark.parametrize("name", FEEDBACK)
def test_each_controller_holds_the_hover(name):
    pilot = controller_pilot(name, "hover")
    assert evaluate("hover", pilot, 20, env_kwargs=pilot.env_kwargs).success_rate >= 0.85


def test_a_gains_file_changes_what_the_controller_flies(tmp_path):
    fast = tmp_path / "fast.yaml"
    fast.write_text("speed: 9.0\n")
    times = []
    for gains in (None, fast):
        pilot = controller_pilot("cascade", "slalom", gains)
        times.append(evaluate("slalom", pilot, 2, env_kwargs=pilot.env_kwargs).metrics["course_time_s"])
    assert times[1] < times[0] - 2.0


def test_bad_controllers_and_gains_are_one_line(tmp_path):
    with pytest.raises(ControllerError, match="unknown controller 'pid'"):
        controller_pilot("pid", "dive")
    bad = tmp_path / "bad.yaml"
    bad.write_text("k_x: 1\nspeeed: 3\n")
    with pytest.raises(ControllerError, match="unknown gain 'speeed'"):
        controller_pilot("geometric", "slalom", bad)
    bad.write_text("k_x: fast\n")
    with pytest.raises(ControllerError, match="must be a number"):
        controller_pilot("geometric", "slalom", bad)


def test_the_cli_evaluates_a_controller_and_refuses_gains_alone():
    run = [sys.executable, "-m", "agilequad.cli", "eval", "dive"]
    ok = subprocess.run([*run, "--controller", "geometric", "--episodes", "3"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert "controller geometric" in ok.stdout and "success rate         100.0 %" in ok.stdout
    bad = subprocess.run([*run, "--gains", "g.yaml"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.strip().count("\n") == 0 and "--controller" in bad.stderr


def test_the_leaderboard_page_is_its_json():
    import json
    from pathlib import Path

    from agilequad.evaluation.leaderboard import render

    docs = Path(__file__).resolve().parents[1] / "docs"
    data = json.loads((docs / "leaderboard.json").read_text())
    page = (docs / "leaderboard.md").read_text()
    assert "<!-- leaderboard:start -->\n" + render(data) + "\n<!-- leaderboard:end -->" in page
    assert set(data["tasks"]) == {"hover", "dive", "flip", "slalom", "track"}
    for entry in data["tasks"].values():
        kinds = {r["kind"] for r in entry["rows"]}
        assert kinds == {"rl", "controller"}


@pytest.mark.slow
def test_the_leaderboard_command_measures_the_controllers_and_keeps_other_tasks(tmp_path):
    import json

    out = tmp_path / "lb.json"
    out.write_text(json.dumps({"tasks": {"hover": {"metric": "m", "rows": []}}}))
    run = [sys.executable, "-m", "agilequad.cli", "leaderboard", "dive", "--json", str(out), "--episodes", "4",
           "--robustness-episodes", "4", "--markdown", str(tmp_path / "lb.md")]  # fmt: skip
    proc = subprocess.run(run, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    assert list(data["tasks"]) == ["hover", "dive"]
    rows = data["tasks"]["dive"]["rows"]
    assert {r["method"] for r in rows if r["kind"] == "controller"} == {
        "controller `cascade`",
        "controller `geometric`",
        "controller `mpc`",
    }
    assert all(0.0 <= r["success"] <= 1.0 for r in rows)
    assert all(r["inference_us"] > 0 for r in rows if not r["method"].startswith(("SAC", "TD3")))  # runs, not pilots
    assert "### dive" in (tmp_path / "lb.md").read_text()


def test_the_leaderboard_reads_the_pilots_cards_again_and_keeps_the_measured_rows(tmp_path):
    import json
    from pathlib import Path

    from agilequad.evaluation import leaderboard

    data = json.loads((Path(__file__).resolve().parents[1] / "docs" / "leaderboard.json").read_text())
    entry = data["tasks"]["dive"]
    kept = next(r for r in entry["rows"] if r["method"] == "controller `geometric`")
    stale = {**next(r for r in entry["rows"] if r["method"] == "pilot `dive`"), "success": 0.1, "inference_us": 7.0}
    out = tmp_path / "lb.json"
    out.write_text(json.dumps({"tasks": {"dive": {**entry, "rows": [stale, kept]}}}))
    run = [sys.executable, "-m", "agilequad.cli", "leaderboard", "dive", "--json", str(out), "--cards-only"]
    proc = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(out.read_text())["tasks"]["dive"]["rows"]
    assert kept in rows and stale not in rows
    others = {r["method"] for r in leaderboard.algorithm_rows("dive", Path(__file__).resolve().parents[1])}
    assert others  # SAC's dive, from docs/time_to_success.json, read again as the pilots are
    assert {r["method"] for r in rows} == {"pilot `dive`", "pilot `dive-ctbr`", "controller `geometric`"} | others
    fresh = next(r for r in rows if r["method"] == "pilot `dive`" and r["setting"] == stale["setting"])
    assert fresh["inference_us"] == 7.0  # the same zip: its quiet figure is kept, not measured again
    assert fresh["success"] != 0.1
    missing = subprocess.run([*run[:4], "flip", *run[5:]], capture_output=True, text=True, timeout=300)
    assert missing.returncode != 0 and "no measured flip leaderboard" in missing.stderr
    assert missing.stderr.strip().count("\n") == 0


def test_an_algorithm_run_of_several_seeds_is_one_leaderboard_row_of_medians(tmp_path):
    import json

    from agilequad.evaluation import leaderboard

    def trial(seed, success, steps, seconds):
        return {"seed": seed, "final_success": success, "env_steps": steps, "wall_seconds": seconds}

    log = {
        "hover-sac": {"command": "agilequad sweep hover --seeds 0-2 --algo sac",
                      "trials": [trial(0, 0.0, 10, 1.0), trial(1, 0.5, 30, 3.0), trial(2, 0.2, 20, 9.0)]},
        "hover-td3": {"command": "agilequad sweep hover --seeds 0 --algo td3", "trials": [trial(0, 0.1, 5, 2.0)]},
        "dive-sac": {"command": "agilequad sweep dive --seeds 0 --algo sac", "trials": [trial(0, 0.9, 7, 1.0)]},
    }  # fmt: skip
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "time_to_success.json").write_text(json.dumps(log))
    rows = {r["method"]: r for r in leaderboard.algorithm_rows("hover", tmp_path)}
    assert set(rows) == {"SAC, 3 seeds, median", "TD3, seed 0"}
    sac = rows["SAC, 3 seeds, median"]
    assert (sac["success"], sac["env_steps"], sac["wall_clock_s"]) == (0.2, 20, 3.0)
    assert rows["TD3, seed 0"]["success"] == 0.1
