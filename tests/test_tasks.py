"""Task logic driven by scripted states and inputs."""

import math

import numpy as np
import pytest

from agilequad.envs import make_batch
from agilequad.tasks import SlalomTask
from agilequad.tasks.slalom import FRAME_HIT, MISSED, NO_CROSSING, PASSED, gate_plane_crossing


def test_scripted_roll_passes_360_degrees_and_pays_the_flip_bonus_once():
    sim = make_batch("flip", 1, reward_variant="report", recover=True, band_termination=False)
    sim.reset()
    sim.states[0, 5] = 5.0  # climb so the roll does not end on the ground
    sim.states[0, 10] = 8.0  # roll rate, rad/s: 360° in about 16 steps
    hover = np.full((1, 4), sim.params.hover_thrust_n)
    flip_col = sim.task.term_names.index("flip")
    paid = []
    for _ in range(40):
        sim.step(hover)
        paid.append(sim.terms[0, flip_col])
        assert not sim.terminated[0]
        if sim.task_state[0, 0] >= 2 * math.pi + 0.1:
            sim.states[0, 3:6] = 0.0  # stop the scripted roll and keep hovering
            sim.states[0, 10:13] = 0.0
    assert sim.task_state[0, 0] >= 2 * math.pi
    assert paid.count(500.0) == 1 and sum(paid) == 500.0


def test_flip_without_recover_terminates_with_success_on_360():
    sim = make_batch("flip", 1)
    sim.reset()
    sim.states[0, 5] = 3.0
    sim.states[0, 10] = 8.0
    steps = 0
    while not sim.terminated[0] and steps < 40:
        sim.step(np.full((1, 4), sim.params.hover_thrust_n))
        steps += 1
    assert sim.success[0] and sim.task_state[0, 0] >= 2 * math.pi
    assert steps in (math.ceil(2 * math.pi / 8.0 / 0.05), math.ceil(2 * math.pi / 8.0 / 0.05) + 1)


def test_recovering_flip_ends_when_leaving_the_success_band():
    sim = make_batch("flip", 1, recover=True)
    sim.reset()
    while not sim.terminated[0]:
        sim.step(np.zeros((1, 4)))
    assert 0.5 < sim.states[0, 2] < 1.0 and not sim.success[0]
    assert sim.terms[0, sim.task.term_names.index("crash")] == -1000.0


def test_flip_crash_terminates_below_half_a_metre():
    sim = make_batch("flip", 1)
    sim.reset()
    for _ in range(100):
        sim.step(np.zeros((1, 4)))
        if sim.terminated[0]:
            break
    assert sim.terminated[0] and not sim.success[0] and sim.states[0, 2] < 0.5


def _dive_eval(x, y, z, vz, variant="report"):
    sim = make_batch("dive", 1, reward_variant=variant)
    sim.reset()
    state = np.zeros((1, 13))
    state[0, :3] = (x, y, z)
    state[0, 5] = vz
    state[0, 6] = 1.0
    sim.states[:] = sim.prev_states[:] = state
    sim.task_state[0, 0] = abs(z - 1.0)
    sim.score_states()
    out = dict(obs=sim.obs, reward=sim.reward, terms=sim.terms, terminated=sim.terminated, success=sim.success)
    return sim.task, out


@pytest.mark.parametrize(
    "x,z,vz,ok",
    [
        (0.0, 1.0, 0.0, True),
        (0.0, 1.49, -0.99, True),
        (0.0, 1.51, 0.0, False),
        (0.0, 0.51, 0.0, True),
        (1.49, 1.0, 0.0, True),
        (1.51, 1.0, 0.0, False),
        (0.0, 1.0, -1.01, False),
        (0.0, 1.0, 1.01, False),
    ],
)
def test_dive_success_triggers_exactly_on_the_thresholds(x, z, vz, ok):
    task, out = _dive_eval(x, 0.0, z, vz)
    assert bool(out["success"][0]) is ok
    completion = out["terms"][0, task.term_names.index("completion")]
    assert completion == (250.0 if ok else 0.0)


def test_dive_ground_collision_terminates_with_report_penalty():
    task, out = _dive_eval(0.0, 0.0, 0.45, -3.0)
    assert out["terminated"][0] and not out["success"][0]
    assert out["terms"][0, task.term_names.index("ground_collision")] == -150.0


def test_dive_leaving_the_arena_terminates():
    task, out = _dive_eval(20.5, 0.0, 10.0, 0.0)
    assert out["terminated"][0] and not out["success"][0]


GATE = SlalomTask().gates[0]  # opening centred at (5, 15, 2), 2 x 2 m, 0.1 m frame


@pytest.mark.parametrize(
    "dx,dz,expected",
    [(0.0, 0.0, PASSED), (0.99, -0.99, PASSED), (1.05, 0.0, FRAME_HIT), (0.0, -1.08, FRAME_HIT), (1.5, 0.0, MISSED)],
)
def test_gate_plane_crossing(dx, dz, expected):
    p0 = np.array([5.0 + dx, 14.8, 2.0 + dz])
    p1 = np.array([5.0 + dx, 15.3, 2.0 + dz])
    assert gate_plane_crossing(p0, p1, GATE) == expected
    assert gate_plane_crossing(p1, p1 + [0, 1, 0], GATE) == NO_CROSSING  # already past the plane


def test_gate_crossing_is_interpolated_along_the_step():
    # Enters the plane inside the opening although both end points are outside it laterally.
    p0 = np.array([3.0, 14.0, 2.0])
    p1 = np.array([7.0, 16.0, 2.0])
    assert gate_plane_crossing(p0, p1, GATE) == PASSED
    assert gate_plane_crossing(p0 + [2.5, 0, 0], p1 + [2.5, 0, 0], GATE) == MISSED


def _slalom_step(p0, p1, variant="report", **options):
    sim = make_batch("slalom", 1, reward_variant=variant, **options)
    sim.reset()
    task = sim.task
    prev, cur = np.zeros((1, 13)), np.zeros((1, 13))
    prev[0, :3], cur[0, :3] = p0, p1
    prev[0, 6] = cur[0, 6] = 1.0
    sim.task_state[0, 1] = np.linalg.norm(task.gates[0, :3] - p0)
    sim.prev_states[:], sim.states[:] = prev, cur
    sim.score_states()
    return {n: sim.terms[0, j] for j, n in enumerate(task.term_names)}, sim


def test_slalom_pass_frame_and_miss_terms():
    terms, sim = _slalom_step([5.0, 14.8, 2.0], [5.0, 15.2, 2.0])
    assert terms["gate_passed"] == 100.0 and not sim.terminated[0] and sim.task_state[0, 0] == 1
    assert sim.obs[0, 13:16] == pytest.approx(sim.task.gates[1, :3] - [5.0, 15.2, 2.0])
    terms, sim = _slalom_step([6.05, 14.8, 2.0], [6.05, 15.2, 2.0])
    assert terms["collision"] == -100.0 and terms["crash"] == -50.0 and sim.terminated[0]
    terms, sim = _slalom_step([7.0, 14.8, 2.0], [7.0, 15.2, 2.0])
    assert terms["gate_missed"] == -50.0 and not sim.terminated[0] and sim.task_state[0, 0] == 1


def test_slalom_height_approach_pays_the_change_of_height_error_to_the_targeted_gate():
    weights = {"reward_weights": {"height_approach": 1.0}}
    terms, _ = _slalom_step([0.0, 0.0, 1.0], [0.0, 0.5, 1.5], **weights)  # gate 1's centre: z = 2 m
    assert terms["height_approach"] == pytest.approx(0.5)
    terms, _ = _slalom_step([0.0, 0.0, 2.5], [0.0, 0.5, 1.0], **weights)  # through the gate's height
    assert terms["height_approach"] == pytest.approx(-0.5)
    terms, sim = _slalom_step([5.0, 14.8, 1.5], [5.0, 15.2, 1.9], **weights)  # passing gate 1: scored on it
    assert sim.task_state[0, 0] == 1 and terms["height_approach"] == pytest.approx(0.4)
    assert make_batch("slalom", 1).task.weights[sim.task.term_names.index("height_approach")] == 0.0


@pytest.mark.parametrize("p1", [[0.0, 0.0, 0.1], [10.5, 0.0, 2.0], [0.0, -5.5, 2.0], [0.0, 0.0, 10.5]])
def test_slalom_ground_and_out_of_bounds_terminate_with_report_penalties(p1):
    terms, sim = _slalom_step([0.0, 0.0, 2.0], p1)
    assert sim.terminated[0] and not sim.success[0]
    hit = terms["collision"] + terms["out_of_bounds"]
    assert hit == -100.0 and terms["crash"] == -50.0


def test_slalom_flying_the_course_line_completes_it():
    sim = make_batch("slalom", 1, reward_variant="report")
    sim.reset()
    task = sim.task
    waypoints = np.vstack([[0.0, 0.0, 2.0], task.gates[:, :3] + [0, 0.5, 0]])
    total = {"gate_passed": 0.0, "course_completed": 0.0}
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        for s in np.linspace(0, 1, 30)[1:]:
            sim.prev_states[:] = sim.states
            sim.states[0, :3] = a + s * (b - a)
            sim.score_states()
            for k in total:
                total[k] += sim.terms[0, task.term_names.index(k)]
    assert total == {"gate_passed": 500.0, "course_completed": 200.0}
    assert sim.terminated[0] and sim.success[0]


def test_slalom_random_start_gate_starts_halfway_to_a_gate_and_flying_on_completes_the_course():
    sim = make_batch("slalom", 32, reward_variant="report", start_gate="random")
    sim.seed(list(range(32)))
    sim.reset()
    first = sim.task_state[:, 0].astype(int)
    assert set(first) == {0, 1, 2, 3, 4} and np.array_equal(sim.task_state[:, 2], first)  # earlier gates: passed
    centres = np.vstack([[0.0, 0.0, 2.0], sim.task.gates[:, :3]])  # the start, then the gates
    halfway = 0.5 * (centres[first] + centres[first + 1])
    expected = np.where((first > 0)[:, None], halfway, centres[0])
    assert np.abs(sim.states[:, :3] - expected).max() < 0.2  # plus the start's hover noise
    i = int(np.flatnonzero(first == 3)[0])  # fly drone i on through gates 4 and 5
    waypoints = np.vstack([sim.states[i, :3], sim.task.gates[3:, :3] + [0, 0.5, 0]])
    for a, b in zip(waypoints[:-1], waypoints[1:]):
        for s in np.linspace(0, 1, 30)[1:]:
            sim.prev_states[:] = sim.states
            sim.states[i, :3] = a + s * (b - a)
            sim.score_states()
    assert sim.terminated[i] and sim.success[i] and sim.task_state[i, 2] == 5
    default = make_batch("slalom", 2)
    default.seed([0, 1])
    default.reset()
    assert np.abs(default.states[:, :2]).max() < 0.2 and not default.task_state[:, 0].any()  # the default: the start


def test_slalom_through_start_gate_starts_on_the_way_from_the_gate_before_flying_on():
    sim = make_batch("slalom", 64, reward_variant="report", start_gate="through")
    sim.seed(list(range(64)))
    sim.reset()
    first = sim.task_state[:, 0].astype(int)
    assert set(first) == {0, 1, 2, 3, 4} and np.array_equal(sim.task_state[:, 2], first)
    centres = np.vstack([[0.0, 0.0, 2.0], sim.task.gates[:, :3]])  # the start, then the gates
    later = first > 0
    passed, target = centres[first[later]], centres[first[later] + 1]
    before = centres[np.maximum(first[later] - 1, 0)]
    leg = target - passed
    p = sim.states[later, :3]
    frac = np.einsum("ij,ij->i", p - passed, leg) / np.einsum("ij,ij->i", leg, leg)
    assert frac.min() > -0.02 and frac.max() < 0.52 and frac.max() > 0.3  # from the gate before to halfway
    off_leg = p - passed - frac[:, None] * leg
    assert np.abs(off_leg).max() < 0.2  # on the straight line, plus the start's hover noise
    v = sim.states[later, 3:6]
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() < 6.0 + 0.2 and speed.max() > 3.0
    unit = lambda a: a / np.linalg.norm(a, axis=1, keepdims=True)  # noqa: E731
    heading = unit((1 - 2 * frac)[:, None] * unit(passed - before) + (2 * frac)[:, None] * unit(leg))
    fast = speed > 1.0
    assert np.all(np.einsum("ij,ij->i", unit(v[fast]), heading[fast]) > 0.99)  # turned from one leg to the next
    assert np.abs(sim.states[~later, :3] - centres[0]).max() < 0.2  # gate 1: hovering at the start
    assert np.abs(sim.states[~later, 3:6]).max() <= 0.1
    sim.step(np.tile(sim.hover_thrusts[:, None], (1, 4)))
    assert not sim.task_state[:, 3].any()  # no gate plane crossed by starting there


@pytest.mark.parametrize("start_gate", ["random", "through"])
def test_slalom_start_height_spread_raises_and_lowers_only_the_later_starts(start_gate):
    def start(**spread):
        sim = make_batch("slalom", 200, start_gate=start_gate, **spread)
        sim.seed(list(range(200)))
        sim.reset()
        return sim.states.copy(), sim.task_state[:, 0].astype(int)

    level, first = start()
    later = first > 0
    spread, _ = start(start_height_spread_m=1.0)
    assert np.array_equal(spread[:, [0, 1, 3, 4, 5]], level[:, [0, 1, 3, 4, 5]])  # only the heights move
    dz = spread[:, 2] - level[:, 2]
    assert not dz[~later].any()  # gate 1: the start itself
    assert np.abs(dz[later]).max() <= 1.0 and dz[later].min() < -0.8 and dz[later].max() > 0.8
    across, _ = start(start_lateral_spread_m=2.0)
    shift = across[:, :3] - level[:, :3]
    assert not shift[~later].any() and not shift[:, 2].any() and np.array_equal(across[:, 3:], level[:, 3:])
    centres = np.vstack([[0.0, 0.0, 2.0], make_batch("slalom", 1).task.gates[:, :3]])  # the start, then the gates
    leg = centres[first[later] + 1] - centres[first[later]]
    assert np.abs(np.einsum("ij,ij->i", shift[later], leg)).max() < 1e-9  # across the leg towards the gate
    size = np.linalg.norm(shift[later], axis=1)
    assert size.max() <= 2.0 and size.max() > 1.6
    low = make_batch("slalom", 200, start_gate=start_gate, course=[{"center": [0, 10 * k, 1.0]} for k in (1, 2, 3)],
                     start_height_spread_m=3.0)  # fmt: skip
    low.seed(list(range(200)))
    low.reset()
    assert low.states[:, 2].min() >= 0.2 + 0.5 - 1e-9  # never started in (or just above) the ground


@pytest.mark.parametrize("axis, turns, direction", [("roll", 1, 1), ("pitch", 1, 1), ("roll", 2, -1)])
def test_flip_start_rolled_starts_part_way_through_the_turn_and_counts_it(axis, turns, direction):
    kw = dict(recover=True, axis=axis, turns=turns, direction=direction)
    sim = make_batch("flip", 200, start_rolled=0.5, **kw)
    sim.seed(list(range(200)))
    sim.reset()
    phi = direction * sim.task_state[:, 0]
    rolled = phi > 0.25 * 2 * math.pi  # hover starts are within a few degrees of level
    assert 70 < rolled.sum() < 130  # about half
    goal = 2 * math.pi * turns
    assert phi[rolled].min() >= 0.5 * goal - 0.1 and phi[rolled].max() < goal + 0.1
    rate = sim.states[:, 10 if axis == "roll" else 11] * direction
    assert rate[rolled].min() > 3.8 and rate[rolled].max() < 16.2 and np.abs(rate[~rolled]).max() <= 0.1
    assert np.all((sim.states[rolled, 2] >= 1.5) & (sim.states[rolled, 2] <= 2.5))
    assert np.array_equal(sim.task_state[:, 14], np.floor(np.maximum(phi, 0) / (2 * math.pi) + 1e-9))
    plain = make_batch("flip", 200, **kw)
    plain.seed(list(range(200)))
    plain.reset()
    assert np.array_equal(sim.states[~rolled], plain.states[~rolled])  # the same hover starts
    before = sim.task_state[:, 0].copy()
    sim.step(np.tile(sim.hover_thrusts[:, None], (1, 4)))
    turned = direction * (sim.task_state[:, 0] - before)  # one step of the turn, no 360° jump
    assert np.all(np.abs(turned[rolled] - sim.dt * rate[rolled]) < 0.1) and not sim.success.any()


def test_slalom_end_on_miss_ends_the_episode_at_a_miss():
    for end_on_miss in (False, True):
        sim = make_batch("slalom", 1, end_on_miss=end_on_miss)
        sim.reset()
        prev, cur = np.zeros((1, 13)), np.zeros((1, 13))
        prev[0, :3], cur[0, :3] = [8.0, 14.8, 2.0], [8.0, 15.2, 2.0]
        prev[0, 6] = cur[0, 6] = 1.0
        sim.prev_states[:], sim.states[:] = prev, cur
        sim.score_states()
        assert bool(sim.terminated[0]) is end_on_miss and not sim.success[0]


def test_stopping_altitude_brakes_at_one_g():
    from agilequad.tasks.flip import stopping_altitude

    assert stopping_altitude(2.0, 1.0, 9.81) == 2.0  # climbing: stops no lower than now
    assert stopping_altitude(2.0, 0.0, 9.81) == 2.0
    assert stopping_altitude(2.0, -4.0, 9.81) == pytest.approx(2.0 - 16.0 / (2 * 9.81))


def test_flip_crash_is_split_into_before_and_after_the_roll():
    weights = {"crash_before_flip": -1.0, "crash_after_flip": -2.0}
    sim = make_batch("flip", 2, recover=True, reward_weights=weights)
    sim.reset()
    sim.task_state[1, 2] = 1.0  # drone 1 has already rolled through 360°
    sim.task_state[1, 0] = 2 * math.pi
    sim.states[:, 2] = 0.6  # both below the band: this step ends as a crash
    sim.step(np.zeros((2, 4)))
    before, after = (sim.task.term_names.index(n) for n in ("crash_before_flip", "crash_after_flip"))
    assert sim.terminated.all() and not sim.success.any()
    assert sim.terms[0, before] == -1.0 and sim.terms[0, after] == 0.0
    assert sim.terms[1, before] == 0.0 and sim.terms[1, after] == -2.0


def test_hold_gain_pays_one_in_total_over_a_full_recovery_hold():
    sim = make_batch("flip", 1, recover=True, reward_weights={"hold_gain": 1.0})
    sim.reset()
    sim.states[0] = 0.0
    sim.states[0, 2], sim.states[0, 6] = 2.0, 1.0  # exact hover at 2 m
    sim.task_state[0, 0:3] = (2 * math.pi, 0.0, 1.0)  # the roll is done, recovery starts
    col = sim.task.term_names.index("hold_gain")
    paid, steps = 0.0, 0
    while not sim.terminated[0]:
        sim.step(np.full((1, 4), sim.params.hover_thrust_n))
        paid += sim.terms[0, col]
        steps += 1
    assert sim.success[0] and steps == 20 and paid == pytest.approx(1.0)


def test_slalom_lookahead_observes_the_gates_after_the_next():
    import gymnasium as gym

    sim = make_batch("slalom", 1, lookahead=2)
    sim.reset()
    gates = sim.task.gates[:, :3]
    pos = sim.states[0, :3]
    assert sim.obs.shape == (1, 22)
    np.testing.assert_allclose(sim.obs[0, 13:].reshape(3, 3), gates[:3] - pos)
    sim.task_state[0, 0] = 4  # the last gate is next: the two after it do not exist
    sim.task.observe(sim.states, sim.thrusts, sim.task_state, sim.episode, sim.obs, np.array([0]))
    np.testing.assert_allclose(sim.obs[0, 13:16], gates[4] - pos)
    assert (sim.obs[0, 16:] == 0).all()
    env = gym.make("agilequad/Slalom-v0", lookahead=1)
    assert env.observation_space.shape == (19,) and env.reset(seed=0)[0].shape == (19,)
    assert make_batch("slalom", 1).obs.shape == (1, 16)  # the report's 16-value observation by default
    with pytest.raises(ValueError, match="option lookahead must be a whole number"):
        make_batch("slalom", 1, lookahead=-1)


def test_slalom_gate_normals_follow_each_observed_gate():
    course = [{"center": [0.0, 10.0, 2.0], "yaw_deg": 30.0}, {"center": [5.0, 20.0, 3.0], "yaw_deg": -45.0}]
    sim = make_batch("slalom", 1, course=course, lookahead=1, gate_normals=True)
    sim.reset()
    pos = sim.states[0, :3]
    assert sim.obs.shape == (1, 23)
    first, second = sim.obs[0, 13:18].copy(), sim.obs[0, 18:23].copy()
    np.testing.assert_allclose(
        first, [0.0 - pos[0], 10.0 - pos[1], 2.0 - pos[2], -np.sin(np.pi / 6), np.cos(np.pi / 6)]
    )
    np.testing.assert_allclose(
        second, [5.0 - pos[0], 20.0 - pos[1], 3.0 - pos[2], np.sin(np.pi / 4), np.cos(np.pi / 4)]
    )
    sim.task_state[0, 0] = 1  # the last gate is next: nothing after it
    sim.task.observe(sim.states, sim.thrusts, sim.task_state, sim.episode, sim.obs, np.array([0]))
    np.testing.assert_allclose(sim.obs[0, 13:18], second)
    assert (sim.obs[0, 18:] == 0).all()


def test_dive_horizontal_progress_sums_to_the_horizontal_approach():
    sim = make_batch("dive", 1, reward_weights={"horizontal_progress": 1.0})
    sim.seed([0])
    sim.reset()
    col = sim.task.term_names.index("horizontal_progress")
    start = np.hypot(*sim.states[0, :2])
    paid = 0.0
    for x in np.linspace(sim.states[0, 0], 3.0, 10):
        sim.states[0, 0] = x
        sim.prev_states[:] = sim.states
        sim.score_states()
        paid += sim.terms[0, col]
    assert paid == pytest.approx(start - np.hypot(3.0, sim.states[0, 1]))


def _scripted_turn(axis, direction, turns, steps_per_turn=20, spin=None, flown=None, **options):
    """Drive the flip's step evaluation with a pure rotation at 1 turn/s about the flip axis, at 2 m
    (``spin`` -1 the other way round, ``flown`` turns only)."""
    spin = direction if spin is None else spin
    flown = turns if flown is None else flown
    from agilequad.envs import make_batch

    sim = make_batch("flip", 1, axis=axis, direction=direction, turns=turns, max_episode_steps=10_000, **options)
    sim.seed([0])
    sim.reset()
    sim.states[0] = 0.0
    sim.states[0, 2], sim.states[0, 6] = 2.0, 1.0
    sim.task_state[0, 0] = sim.task_state[0, 1] = 0.0
    k = "roll pitch".split().index(axis)
    for step in range(1, steps_per_turn * flown + 1):
        sim.prev_states[:] = sim.states
        half = spin * np.pi * (step / steps_per_turn + 1e-9)  # a hair past each whole turn: no rounding ties
        sim.states[0, 6], sim.states[0, 7 + k] = np.cos(half), np.sin(half)
        sim.states[0, 10 + k] = spin * 2 * np.pi
        sim.score_states()
        if sim.terminated[0]:
            return step, sim
    return None, sim


@pytest.mark.parametrize("axis, direction, turns", [("roll", 1, 1), ("roll", -1, 1), ("roll", 1, 2),
                                                    ("pitch", 1, 1), ("pitch", -1, 1), ("pitch", -1, 2)])  # fmt: skip
def test_flip_variants_count_turns_about_their_axis(axis, direction, turns):
    # Z-Y-X pitch spans only ±90°: the pitch turn is the twist about body y, and it reaches 360°.
    step, sim = _scripted_turn(axis, direction, turns)
    assert step == 20 * turns and sim.success[0]
    assert np.degrees(sim.task_state[0, 0]) == pytest.approx(360 * turns * direction, abs=1e-5)
    assert sim.task.named_metrics(sim.task_state[0])["flip_time_s"] == pytest.approx(turns, abs=1e-9)


@pytest.mark.parametrize("axis, direction", [("roll", 1), ("pitch", -1)])
def test_the_turn_time_is_when_360_degrees_was_crossed_within_the_step(axis, direction):
    crossing = 0.63  # s: a uniform turn, so phi_cum is linear within each step and the crossing exact
    sim = make_batch("flip", 1, axis=axis, direction=direction, max_episode_steps=10_000)
    sim.reset()
    sim.states[0] = 0.0
    sim.states[0, 2], sim.states[0, 6] = 2.0, 1.0
    sim.task_state[0, 0] = sim.task_state[0, 1] = 0.0
    k = ("roll", "pitch").index(axis)
    for step in range(1, 20):
        sim.prev_states[:] = sim.states
        half = direction * np.pi * step * sim.dt / crossing
        sim.states[0, 6], sim.states[0, 7 + k] = np.cos(half), np.sin(half)
        sim.score_states()
    metrics = sim.task.named_metrics(sim.task_state[0])
    assert metrics["flip_time_s"] == pytest.approx(0.65, abs=1e-9)  # the end of the step that reached it
    assert metrics["turn_time_s"] == pytest.approx(crossing, abs=1e-9)


@pytest.mark.parametrize("axis", ["roll", "pitch"])
def test_the_observed_attitude_turns_smoothly_through_the_flip(axis):
    # The angle about the flip axis spans (-180°, 180°] and the other two stay at zero: Z-Y-X for a
    # roll, Z-X-Y for a pitch flip (Z-Y-X would flip roll and yaw by 180° as the pitch passes 90°).
    from agilequad.envs import make_batch

    k = "roll pitch".split().index(axis)
    sim = make_batch("flip", 1, axis=axis)
    sim.seed([0])
    sim.reset()
    for deg in np.arange(-175.0, 180.0, 5.0):
        half = np.radians(deg) / 2
        sim.states[0, 6:10] = 0.0
        sim.states[0, 6], sim.states[0, 7 + k] = np.cos(half), np.sin(half)
        sim.task.observe(sim.states, sim.thrusts, sim.task_state, sim.episode, sim.obs, np.array([0]))
        angles = np.degrees(sim.obs[0, 6:9])
        assert angles[k] == pytest.approx(deg, abs=1e-9)
        assert np.delete(angles, k) == pytest.approx([0.0, 0.0], abs=1e-9)


def test_a_turn_the_wrong_way_or_short_of_the_count_is_no_flip():
    for axis, direction in (("pitch", -1), ("roll", 1)):
        step, sim = _scripted_turn(axis, direction, 1, spin=-direction)
        assert step is None and sim.task_state[0, 0] * direction < 0 and not sim.success[0]
    step, sim = _scripted_turn("roll", 1, 2, flown=1)
    assert step is None and np.degrees(sim.task_state[0, 0]) == pytest.approx(360, abs=1e-5)


def test_flip_variant_options_are_checked():
    from agilequad.envs import make_batch
    from agilequad.errors import OptionError

    for kwargs, message in (({"axis": "yaw"}, "axis must be one of 'roll', 'pitch'"),
                            ({"direction": 0}, "direction must be one of 1, -1"),
                            ({"turns": 3}, "turns must be one of 1, 2")):  # fmt: skip
        with pytest.raises(OptionError, match=message):
            make_batch("flip", 1, **kwargs)


def test_zxy_angles_invert_the_z_x_y_composition():
    from agilequad.dynamics.rotations import quaternion_multiply
    from agilequad.tasks.common import zxy_angles

    def about(axis, angle):
        q = np.zeros(4)
        q[0], q[1 + axis] = np.cos(angle / 2), np.sin(angle / 2)
        return q

    rng = np.random.default_rng(0)
    for _ in range(200):
        roll, pitch, yaw = rng.uniform(-1.5, 1.5), rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi)
        q = quaternion_multiply(quaternion_multiply(about(2, yaw), about(0, roll)), about(1, pitch))
        x = np.zeros(13)
        x[6:10] = q
        assert zxy_angles(x) == pytest.approx((roll, pitch, yaw), abs=1e-9)


def test_hover_thrust_change_measures_how_far_the_thrusts_moved():
    sim = make_batch("hover", 1, reward_weights={"thrust_change": 1.0})
    sim.seed([0])
    sim.reset()
    k = sim.task.term_names.index("thrust_change")
    hover = sim.vehicle(0).hover_thrust_n
    changes = []
    for thrusts in ([hover] * 4, [hover + 0.3, hover, hover - 0.4, hover], [hover + 0.3, hover, hover - 0.4, hover]):
        sim.step(np.array([thrusts]))
        changes.append(sim.terms[0, k])
    assert changes == pytest.approx([0.0, 0.5, 0.0])


def test_hover_error_integral_sums_the_setpoint_error_and_is_clamped():
    limit, radius = 0.02, 0.6
    sim = make_batch("hover", 2, error_integral=True, error_integral_limit_ms=limit, error_integral_radius_m=radius)
    assert sim.obs_dim == 19 and make_batch("hover", 1).obs_dim == 16
    sim.seed([0, 1])
    sim.reset()
    assert np.array_equal(sim.obs[:, 16:19], np.zeros((2, 3)))
    total = np.zeros((2, 3))
    for _ in range(8):
        sim.step(np.full((2, 4), sim.params.hover_thrust_n))
        error = sim.episode["setpoint"] - sim.states[:, :3]
        near = np.linalg.norm(error, axis=1, keepdims=True) < radius
        total = np.where(near, np.clip(total + error * sim.dt, -limit, limit), total)
        assert sim.obs[:, 16:19] == pytest.approx(total, abs=1e-12)
    assert np.abs(total).max() == pytest.approx(limit)  # it reaches the clamp
    assert np.array_equal(total[0], np.zeros(3)) != np.array_equal(total[1], np.zeros(3)), total  # one is far


def test_turn_in_band_pays_each_whole_turn_once():
    paid = []
    for flown in (1, 2):
        step, sim = _scripted_turn("roll", 1, 2, flown=flown, reward_weights={"turn_in_band": 1.0})
        paid.append(sim.terms[0, sim.task.term_names.index("turn_in_band")])
    assert step == 40 and sim.success[0]
    assert paid == [1.0, 1.0]  # the last step of each flight completes a turn
    assert sim.task_state[0, sim.task.state_columns.index("turns_done")] == 2


def test_recovery_rate_change_sums_to_the_rate_at_the_end():
    # Potential-based: 0 before the flip, the rate on the step it completes, then each change.
    step, sim = _scripted_turn("roll", 1, 1, recover=True, reward_weights={"recovery_rate_change": 1.0})
    assert step is None  # the recovering flip goes on after the roll
    column = sim.task.term_names.index("recovery_rate_change")
    total = sim.terms[0, column]
    assert total == pytest.approx(2 * np.pi)  # the 20th step completes the turn, at 1 turn/s
    for rate in (9.0, 3.0, 0.5):
        sim.prev_states[:] = sim.states
        sim.states[0, 10:13] = (rate, 0.0, 0.0)
        sim.score_states()
        total += sim.terms[0, column]
    assert total == pytest.approx(0.5)
    assert sim.task_state[0, sim.task.state_columns.index("rate_after_flip")] == pytest.approx(0.5)


def test_progress_per_turn_pays_each_turn_of_a_double_flip_in_full():
    progress = {}
    for per_turn in (False, True):
        for flown in (1, 2):
            _, sim = _scripted_turn(
                "roll", 1, 2, flown=flown, progress_per_turn=per_turn, reward_weights={"progress": 1.0}
            )
            progress[per_turn, flown] = sim.terms[0, sim.task.term_names.index("progress")] ** 2
    assert progress == pytest.approx({(False, 1): 0.5, (False, 2): 1.0, (True, 1): 1.0, (True, 2): 2.0}, abs=1e-6)
