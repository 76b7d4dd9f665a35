"""Slalom courses as data: files in the documented format, bounds that follow the course, and
random courses per drone per episode within the stated ranges."""

import math

import gymnasium as gym
import numpy as np
import pytest

from agilequad.envs import make_batch
from agilequad.errors import OptionError
from agilequad.tasks.courses import course_bounds
from agilequad.tasks.slalom import Bounds, report_course
from tests.helpers import ROOT, run_cli

COURSES = sorted((ROOT / "docs" / "courses").glob("*.yaml"))


def test_the_documented_format_loads(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(
        "gates:\n  - center: [5, 15, 2]\n    yaw_deg: 90\n    size: [3, 1.5]\n  - center: [0, 30, 2.5]\nstart: [1, 0, 2]\n"
    )
    sim = make_batch("slalom", 1, course=str(path))
    g = sim.task.gates
    assert g.shape == (2, 8) and g[0, :3].tolist() == [5, 15, 2] and g[0, 3:5] == pytest.approx([-1.0, 0.0])
    assert g[0, 5:7].tolist() == [1.5, 0.75] and sim.task.start == (1.0, 0.0, 2.0)
    sim.seed([0])
    sim.reset()
    assert np.abs(sim.states[0, :3] - [1, 0, 2]).max() <= 0.1 + 1e-12  # the start, with the usual perturbation


def test_the_report_course_keeps_the_report_box_and_other_courses_get_their_own():
    default = make_batch("slalom", 1)
    default.reset()
    assert default.episode["bounds"][0].tolist() == Bounds().row().tolist() == [-10, 10, -5, 85, 10, 0.2]
    explicit = make_batch("slalom", 1, course=[{"centre": list(g.centre)} for g in report_course()])
    explicit.reset()
    box = explicit.episode["bounds"][0]
    assert box.tolist() == course_bounds(explicit.task.gates, (0, 0, 2)).tolist() == [-15, 15, -10, 85, 9, 0.2]


def test_a_course_file_through_the_cli_and_gym(tmp_path):
    env = gym.make("agilequad/Slalom-v0", course=str(COURSES[0]))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (16,)
    proc = run_cli("eval", "slalom", "--course", COURSES[0], "--episodes", 4, check=True)
    assert "success rate" in proc.stdout
    bad = run_cli("eval", "slalom", "--course", tmp_path / "missing.yaml")
    assert bad.returncode == 2 and "no such course file" in bad.stderr


def test_bad_course_files_fail_in_one_line(tmp_path):
    cases = {
        "nogates.yaml": "start: [0, 0, 2]\n",
        "empty.yaml": "gates: []\n",
        "typo.yaml": "gates:\n  - centr: [0, 5, 2]\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(OptionError) as err:
            make_batch("slalom", 1, course=str(tmp_path / name))
        assert "\n" not in str(err.value)


def test_random_courses_are_drawn_per_drone_within_the_stated_ranges():
    n = 300
    sim = make_batch("slalom", n, course="random")
    sim.seed(range(n))
    sim.reset()
    counts = sim.episode["n_gates"].astype(int)
    assert counts.min() == 3 and counts.max() == 7
    for i in range(n):
        g = sim.episode["gates"][i, : counts[i]]
        points = np.vstack([[0.0, 0.0], g[:, :2]])
        legs = np.diff(points, axis=0)
        spacing = np.linalg.norm(legs, axis=1)
        assert spacing.min() >= 8 - 1e-9 and spacing.max() <= 20 + 1e-9
        heading = np.arctan2(legs[:, 1], legs[:, 0])
        turns = np.degrees(np.angle(np.exp(1j * np.diff(heading))))
        assert np.abs(turns).max() <= 60 + 1e-6 and abs(math.degrees(heading[0]) - 90) < 1e-6
        normal_heading = np.arctan2(g[:, 4], g[:, 3])
        assert np.abs(np.degrees(np.angle(np.exp(1j * (normal_heading - heading))))).max() <= 30 + 1e-6
        assert g[:, 2].min() >= 1 and g[:, 2].max() <= 4
    assert len({tuple(np.round(sim.episode["gates"][i, 0, :2], 6)) for i in range(n)}) > 250  # every drone its own
    first = sim.episode["gates"][0].copy()
    sim.reset(np.array([0]))
    assert not np.array_equal(first, sim.episode["gates"][0])  # a new course each episode


def test_a_random_course_batch_equals_single_envs():
    batch = make_batch("slalom", 2, course="random")
    batch.seed([5, 6])
    batch.reset()
    for i, seed in enumerate((5, 6)):
        env = gym.make("agilequad/Slalom-v0", course="random").unwrapped
        env.reset(seed=seed)
        assert np.array_equal(env.sim.episode["gates"][0], batch.episode["gates"][i])
        assert np.array_equal(env.sim.states[0], batch.states[i])


@pytest.mark.parametrize("path", COURSES, ids=[p.stem for p in COURSES])
def test_the_hand_made_courses_load(path):
    sim = make_batch("slalom", 1, course=str(path))
    sim.reset()
    assert sim.episode["n_gates"][0] == 5


BAD_COURSES = {
    "a word in center": ("gates:\n  - center: [2.0, twelve, 2.0]\n", "gate 1 center[1] must be a number, got 'twelve'"),
    "a word as yaw": ("gates:\n  - center: [2, 12, 2]\n    yaw_deg: thirty\n", "gate 1 yaw_deg must be a number"),
    "two numbers in center": ("gates:\n  - center: [2.0, 12.0]\n", "gate 1 center must be a list of 3 numbers"),
    "nan in center": ("gates:\n  - center: [2, 12, .nan]\n", "gate 1 center[2] must be finite"),
    "a gate below ground": (
        "gates:\n  - center: [0, 24, -1]\n",
        "gate 1: its opening reaches z = -2 m, below the ground",
    ),
    "a start below ground": ("gates:\n  - center: [0, 24, 2]\nstart: [0, 0, -3]\n", "start z = -3 m is below 0.5 m"),
    "a misspelt yaw": ("gates:\n  - centre: [0, 24, 2]\n    yaw: 30\n", "unknown key 'yaw' (did you mean 'yaw_deg'?)"),
    "a misspelt top key": ("gate:\n  - center: [0, 24, 2]\n", "unknown key 'gate' (did you mean 'gates'?)"),
    "a negative size": (
        "gates:\n  - center: [0, 24, 2]\n    size: [-1, 2]\n",
        "gate 1 width_m must be in [0.001, 100] m",
    ),
    "crossing gates": (
        "gates:\n  - center: [0, 24, 2]\n  - center: [0, 24, 2]\n    yaw_deg: 90\n",
        "gates 1 and 2 intersect",
    ),
    "the start in a frame": ("gates:\n  - center: [1.05, 0, 2]\nstart: [0, 0, 2]\n", "inside gate 1's frame"),
    "a boolean": ("gates:\n  - center: [0, true, 2]\n", "gate 1 center[1] must be a number, got True"),
}


@pytest.mark.parametrize("case", sorted(BAD_COURSES))
def test_each_bad_course_field_is_named_in_one_line(tmp_path, case):
    text, message = BAD_COURSES[case]
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(OptionError) as err:
        make_batch("slalom", 1, course=str(path))
    assert message in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_misspelt_course_names_are_suggested(tmp_path):
    with pytest.raises(OptionError, match="did you mean 'random'"):
        gym.make("agilequad/Slalom-v0", course="randm")
    with pytest.raises(OptionError, match="did you mean 'report'"):
        make_batch("slalom", 1, course="reprot")
    assert make_batch("slalom", 1, course="report").task.gates.tolist() == make_batch("slalom", 1).task.gates.tolist()
    proc = run_cli("eval", "slalom", "--course", "randm", "--episodes", 1)
    assert proc.returncode == 2 and "did you mean 'random'" in proc.stderr, proc.stderr


def test_the_cli_names_a_bad_field_without_a_traceback(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(BAD_COURSES["a word in center"][0])
    proc = run_cli("eval", "slalom", "--course", path, "--episodes", 1)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert "center[1] must be a number" in proc.stderr
