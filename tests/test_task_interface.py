"""The task interface: declared options, per-drone vehicles and courses, named reward features,
the hover task, the env contracts of Gymnasium and SB3, and the package's layering."""

import ast
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agilequad import VehicleParams
from agilequad.envs import QuadRotorVectorEnv, make_batch
from agilequad.errors import OptionError
from agilequad.tasks import TASKS, Gate, options_table, own_tasks
from agilequad.tasks.slalom import FRAME_HIT, MISSED, NO_CROSSING, PASSED, gate_plane_crossing, pack_course

ROOT = Path(__file__).resolve().parents[1]

# ------------------------------------------------------------------------------------- options


def test_every_task_declares_documented_options_and_a_default_variant():
    for name, cls in TASKS.items():
        task = cls()
        assert "default" in cls.variants and task.obs_dim > 0
        table = options_table(cls.Options)
        assert table.count("\n") >= 2, name
        for line in table.splitlines()[2:]:
            assert line.split("|")[4].strip(), f"{name}: option without a description: {line}"


@pytest.mark.parametrize(
    "task,options,message",
    [
        ("flip", {"recovr": True}, "unknown flip option(s) recovr"),
        ("flip", {"recover": "yes"}, "option recover must be true or false"),
        ("flip", {"target_altitude_m": -1.0}, "option target_altitude_m must be a positive"),
        ("flip", {"band_low_m": 2.5}, "crash_altitude_m < band_low_m < target_altitude_m"),
        ("dive", {"target": (0, 0)}, "option target must be three finite numbers"),
        ("slalom", {"lookahead": 1.5}, "option lookahead must be a whole number"),
        ("slalom", {"course": [{"centr": [0, 5, 2]}]}, "gate 1: unknown key 'centr' (did you mean 'centre'?)"),
        ("hover", {"tolerance_m": 0.0}, "option tolerance_m must be a positive"),
    ],
)
def test_bad_options_fail_in_one_line_naming_the_option(task, options, message):
    with pytest.raises(OptionError) as err:
        make_batch(task, 1, **options)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_options_are_packed_into_the_kernel_config_not_frozen():
    # The same state, two band edges: the kernel reads the threshold at run time.
    outcomes = []
    for band_low in (1.0, 0.8):
        sim = make_batch("flip", 1, recover=True, band_low_m=band_low)
        sim.reset()
        sim.states[0, 2] = 0.9
        sim.score_states()
        outcomes.append((bool(sim.terminated[0]), sim.task_state[0, sim.task.state_columns.index("altitude_ok")]))
    assert outcomes == [(True, 0.0), (False, 1.0)]


def test_a_vehicle_too_weak_to_hover_is_refused():
    with pytest.raises(OptionError, match="max_thrust_factor must exceed 1"):
        VehicleParams(max_thrust_factor=0.5)
    with pytest.raises(OptionError, match="unknown vehicle parameter"):
        make_batch("dive", 1, params={"mass": 0.6})


# ---------------------------------------------------------------------------- per-drone vehicles


def test_a_batch_with_two_masses_equals_two_single_envs():
    light, heavy = VehicleParams(mass_kg=0.5), VehicleParams(mass_kg=0.6)
    batch = make_batch("dive", 2, params=[light, heavy])
    batch.seed([7, 8])
    batch.reset()
    singles = []
    for seed, p in ((7, light), (8, heavy)):
        env = gym.make("agilequad/Dive-v0", params=p).unwrapped
        env.reset(seed=seed)
        singles.append(env)
    thrusts = np.full((2, 4), 1.25)  # exact in float32, as the single env's action is
    for _ in range(30):
        batch.step(thrusts)
        for i, env in enumerate(singles):
            obs, reward, *_ = env.step(thrusts[i].astype(np.float32))
            assert np.array_equal(batch.states[i], env.sim.states[0])
            assert batch.reward[i] == reward
    assert batch.states[1, 2] < batch.states[0, 2] - 0.5  # the heavy one sinks: the masses really differ


def test_set_vehicles_changes_only_the_named_drones():
    sim = make_batch("hover", 3)
    sim.set_vehicles(VehicleParams(mass_kg=0.7), idx=[1])
    assert [v.mass_kg for v in sim.vehicles] == [0.5, 0.7, 0.5]
    assert sim.hover_thrusts[1] == pytest.approx(0.7 * 9.81 / 4) and sim.max_thrust == pytest.approx(3 * 1.22625)


# ------------------------------------------------------------------------------ courses and gates


def _gate_row(gate: Gate) -> np.ndarray:
    return pack_course([gate])[0]


def test_a_rotated_gate_is_crossed_along_its_own_normal():
    gate = _gate_row(Gate.facing((0.0, 10.0, 2.0), yaw_deg=90.0))  # normal: world -x
    assert gate[3:5] == pytest.approx([-1.0, 0.0])
    inside = gate_plane_crossing(np.array([0.5, 10.0, 2.0]), np.array([-0.5, 10.5, 2.0]), gate)
    assert inside == PASSED
    assert gate_plane_crossing(np.array([0.5, 10.0, 2.0]), np.array([0.5, 12.0, 2.0]), gate) == NO_CROSSING
    assert gate_plane_crossing(np.array([0.5, 11.05, 2.0]), np.array([-0.5, 11.05, 2.0]), gate) == FRAME_HIT
    assert gate_plane_crossing(np.array([0.5, 13.0, 2.0]), np.array([-0.5, 13.0, 2.0]), gate) == MISSED


def test_a_backwards_crossing_does_not_count():
    gate = _gate_row(Gate.facing((0.0, 10.0, 2.0), yaw_deg=30.0))
    n = np.array([*gate[3:5], 0.0])
    centre = gate[:3]
    assert gate_plane_crossing(centre - 0.3 * n, centre + 0.3 * n, gate) == PASSED
    assert gate_plane_crossing(centre + 0.3 * n, centre - 0.3 * n, gate) == NO_CROSSING


def test_each_drone_flies_its_own_course():
    sim = make_batch("slalom", 2)
    sim.reset()
    mirrored = sim.episode["gates"][1].copy()
    mirrored[:, 0] *= -1.0  # drone 1: first gate at x = -5 m
    sim.episode["gates"][1] = mirrored
    start = np.array([[5.0, 14.8, 2.0], [-5.0, 14.8, 2.0]])
    sim.prev_states[:, :3], sim.states[:, :3] = start, start + [0.0, 0.4, 0.0]
    sim.score_states()
    passed = sim.task.term_names.index("gate_passed")
    assert sim.terms[:, passed].tolist() == [300.0, 300.0]
    sim.task.observe(sim.states, sim.thrusts, sim.task_state, sim.episode, sim.obs, np.arange(2))
    assert sim.obs[0, 13] == pytest.approx(-10.0) and sim.obs[1, 13] == pytest.approx(10.0)  # gate 2, each side


def test_a_course_from_plain_data():
    course = [{"centre": [0, 10, 2]}, {"centre": [5, 20, 2.5], "yaw_deg": -45.0, "width_m": 3.0}]
    sim = make_batch("slalom", 1, course=course)
    assert sim.task.gates.shape == (2, 8) and sim.task.gates[1, 5] == 1.5
    assert sim.task.options_config()["course"][1]["normal"] == pytest.approx([math.sqrt(0.5), math.sqrt(0.5)])


# ---------------------------------------------------------------------------- reward features


def _unit_weights(task: str, **options):
    cls = TASKS[task]
    return make_batch(task, 1, reward_weights=dict.fromkeys(cls.term_names, 1.0), **options)


def test_dive_features_at_unit_weight():
    sim = _unit_weights("dive")
    sim.reset()
    sim.states[0] = 0.0
    sim.states[0, :3], sim.states[0, 6:10], sim.states[0, 10:13] = (3.0, 4.0, 6.0), (0.0, 1.0, 0.0, 0.0), (1, 2, 2)
    sim.task_state[0, 0] = 6.0  # previous |dz|
    sim.prev_states[:] = sim.states
    sim.score_states()
    t = dict(zip(sim.task.term_names, sim.terms[0]))
    assert t["altitude_progress"] == pytest.approx(1.0)  # |dz| 6 -> 5
    assert t["horizontal_drift"] == pytest.approx(5.0)
    assert t["angular_velocity"] == pytest.approx(3.0)
    assert t["inverted"] == 1.0 and t["excessive_tilt"] == pytest.approx(math.cos(math.radians(60)) + 1.0)
    assert t["time"] == 1.0 and t["completion"] == 0.0 and t["ground_collision"] == 0.0


def test_hover_features_at_unit_weight():
    sim = _unit_weights("hover")
    sim.reset()
    setpoint = sim.episode["setpoint"][0]
    sim.states[0] = 0.0
    sim.states[0, :3] = setpoint + [0.0, 0.3, 0.4]
    sim.states[0, 3:6] = (0.0, 0.0, 2.0)
    sim.states[0, 6] = 1.0
    sim.score_states()
    t = dict(zip(sim.task.term_names, sim.terms[0]))
    assert t == pytest.approx(
        {
            "alive": 1.0,
            "position_error": 0.5,
            "velocity": 2.0,
            "angular_velocity": 0.0,
            "tilt": 0.0,
            "in_tolerance": 0.0,
            "crash": 0.0,
            "thrust_change": 0.0,  # the first step of the episode
        }  # fmt: skip
    )


def test_hover_success_needs_the_last_two_seconds_in_tolerance():
    sim = make_batch("hover", 1)
    sim.seed([3])
    sim.reset()
    sim.states[0] = 0.0
    sim.states[0, :3], sim.states[0, 6] = sim.episode["setpoint"][0], 1.0  # exactly at the setpoint, level, still
    hover = np.full((1, 4), sim.params.hover_thrust_n)
    for k in range(1, 101):
        sim.step(hover)
        assert bool(sim.success[0]) is (k >= 40), k
        assert not sim.terminated[0]
    assert sim.truncated[0] and sim.success[0]


def test_hover_starts_within_the_stated_ranges():
    sim = make_batch("hover", 500)
    sim.seed(range(500))
    sim.reset()
    sp = sim.episode["setpoint"]
    assert (sp[:, 2] >= 1.5).all() and (sp[:, 2] <= 3.0).all()
    assert (np.linalg.norm(sim.states[:, :3] - sp, axis=1) <= 1.0).all()
    assert (np.abs(sim.states[:, 3:6]) <= 1.0).all() and (np.abs(sim.states[:, 10:13]) <= 1.0).all()
    tilt = np.degrees(np.arccos(1 - 2 * (sim.states[:, 7] ** 2 + sim.states[:, 8] ** 2)))
    assert tilt.max() <= 30.0 * math.sqrt(2) + 1e-9 and tilt.max() > 20.0


# ------------------------------------------------------------------------ env contracts


def test_vector_env_final_obs_is_none_for_drones_still_flying():
    venv = QuadRotorVectorEnv("flip", 3, max_episode_steps=5)
    venv.reset(seed=0)
    hover = np.full((3, 4), 1.22625, np.float32)
    for _ in range(4):
        _, _, _, _, info = venv.step(hover)
        assert "final_obs" not in info
    drop = hover.copy()
    drop[1] = 0.0
    venv.sim.states[1, 2], venv.sim.states[1, 3:6] = (
        0.51,
        0.0,
    )  # drone 1 crashes on the next step; the others time out on the one after
    _, _, term, trunc, info = venv.step(drop)
    assert term.tolist() == [False, True, False] and trunc.tolist() == [True, False, True]
    assert all(o is not None and o.shape == (18,) for o in info["final_obs"])
    venv.reset(seed=1)
    venv.sim.states[1, 2], venv.sim.states[1, 3:6] = 0.51, 0.0
    _, _, term, _, info = venv.step(drop)
    assert info["final_obs"][0] is None and info["final_obs"][2] is None and info["final_obs"][1].shape == (18,)
    assert info["_final_obs"].tolist() == [False, True, False]
    assert info["final_info"]["_is_success"].tolist() == [False, True, False]
    assert np.isnan(info["final_info"]["episode_metrics"]["time_s"][0])


def test_sb3_env_method_and_set_attr_honour_indices():
    from agilequad.envs.sb3 import QuadRotorSB3VecEnv

    venv = QuadRotorSB3VecEnv("dive", 4)
    venv.seed(0)
    venv.reset()
    venv.step(np.zeros((4, 4)))
    before = venv.sim.states.copy()
    venv.env_method("reset", indices=[2])
    assert np.array_equal(venv.sim.states[[0, 1, 3]], before[[0, 1, 3]])
    assert not np.array_equal(venv.sim.states[2], before[2]) and venv.sim.steps[2] == 0
    with pytest.raises(NotImplementedError, match="share one simulation"):
        venv.set_attr("render_mode", "rgb_array", indices=[1])
    venv.set_attr("render_mode", None)
    with pytest.raises(NotImplementedError, match="share one simulation"):
        venv.env_method("to_thrusts", np.zeros((4, 4)), indices=[0])
    assert len(venv.get_attr("render_mode", indices=[0, 1])) == 2


def test_sb3_env_reports_each_reward_terms_episode_sum():
    from agilequad.envs.sb3 import QuadRotorSB3VecEnv

    venv = QuadRotorSB3VecEnv("hover", 2, max_episode_steps=10)
    venv.seed(0)
    venv.reset()
    total = np.zeros(2)
    for _ in range(10):
        _, reward, done, infos = venv.step(np.zeros((2, 4)) - 0.3)
        total += reward
    for i in range(2):
        if done[i]:
            assert sum(infos[i]["episode_reward_terms"].values()) == pytest.approx(total[i], rel=1e-5)


# ---------------------------------------------------------------------------------- layering

LAYERS = ["version", "errors", "files", "pilots", "deploy", "kernels", "dynamics", "tasks", "scene", "envs", "control", "models",
          "evaluation", "export", "training", "figures", "cli"]  # fmt: skip
"""Bottom to top: a part may import only parts listed before it (imports inside functions too)."""


def _imports() -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for path in (ROOT / "agilequad").rglob("*.py"):
        rel = path.relative_to(ROOT / "agilequad").with_suffix("")
        part = rel.parts[0] if len(rel.parts) > 1 else rel.name
        if part == "__init__":
            continue  # the package root is the facade over everything
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("agilequad."):
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names if a.name.startswith("agilequad.")]
            for name in names:
                target = name.split(".")[1]
                if target != part:
                    graph.setdefault(part, set()).add(target)
    return graph


def test_parts_import_only_downwards():
    graph = _imports()
    assert set(graph) | {t for ts in graph.values() for t in ts} <= set(LAYERS), graph
    for part, targets in graph.items():
        for target in targets:
            assert LAYERS.index(target) < LAYERS.index(part), f"{part} imports {target}, which sits above it"


def test_help_imports_neither_torch_nor_sb3():
    code = "import sys, agilequad.cli as c; c.build_parser(); print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_importing_plots_leaves_the_matplotlib_backend_alone():
    code = (
        "import matplotlib; matplotlib.use('svg'); import agilequad.figures.plots, agilequad.figures.video;"
        "print(matplotlib.get_backend())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "svg"


def test_rendering_leaves_no_temporary_folder_behind(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    env = gym.make("agilequad/Hover-v0", render_mode="rgb_array")
    env.reset(seed=0)
    assert env.render().shape[2] == 3
    env.close()
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------------- the docs


def test_conventions_page_lists_every_option_and_feature_exactly():
    sys.path.insert(0, str(ROOT / "scripts"))
    from option_tables import PAGE, updated

    text = PAGE.read_text()
    assert updated(text) == text, "docs/conventions.md is out of date: run python scripts/option_tables.py"
    for name, cls in own_tasks().items():
        assert list(cls.feature_docs) == list(cls.term_names), f"{name}: every feature has its description"
        section = text.split(f"`agilequad/{cls.env_name}-v0`")[1]
        for term in cls.term_names:
            assert f"`{term}`" in section, f"{name}: reward feature {term} not documented"


def test_layouts_come_from_declared_names():
    import importlib

    from agilequad.tasks.layout import PackedConfig, slots

    assert slots(("a", "b", "c"), "c", "a") == (2, 0)
    with pytest.raises(ValueError, match="not among"):
        slots(("a", "b"), "z")
    for name, cls in own_tasks().items():
        module = importlib.import_module(cls.__module__)
        task = cls()
        assert isinstance(module.CONFIG, PackedConfig) and len(task.packed_config()) == len(module.CONFIG)
        assert len(set(module.CONFIG.names)) == len(module.CONFIG.names)
        source = Path(module.__file__).read_text()
        assert "= range(" not in source, f"{name}: a hand-numbered layout"  # every slot comes by name
