"""Slalom (report §4.3): through five gates alternating left and right along world +y."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Task
from agilequad.tasks.common import norm3, uniform_hover_start, weighted_sum


@dataclass(frozen=True)
class Gate:
    """A square opening in a vertical plane, with a frame around it."""

    centre: tuple[float, float, float]
    """Centre of the opening, m (world frame)."""
    normal: tuple[float, float] = (0.0, 1.0)
    """Horizontal direction of travel through the gate (x, y); normalised on use."""
    width_m: float = 2.0
    height_m: float = 2.0
    frame_m: float = 0.1
    """Thickness of the frame around the opening."""


def report_course() -> tuple[Gate, ...]:
    """The report's course: gate k = 1..5 at y = 15 k, x = +5 (odd k) / -5 (even k), z = 2 m."""
    return tuple(Gate(centre=(5.0 if k % 2 else -5.0, 15.0 * k, 2.0)) for k in range(1, 6))


@dataclass(frozen=True)
class Bounds:
    """Flight box; leaving it ends the episode."""

    max_abs_x: float = 10.0
    min_y: float = -5.0
    max_y: float = 85.0
    max_z: float = 10.0
    ground_z: float = 0.2


# Packed gate row: centre xyz, unit normal (x, y), half width, half height, frame.
G_CX, G_CY, G_CZ, G_NX, G_NY, G_HW, G_HH, G_FRAME = range(8)


def pack_course(gates) -> np.ndarray:
    rows = []
    for g in gates:
        n = np.asarray(g.normal, float)
        if np.linalg.norm(n) == 0 or g.width_m <= 0 or g.height_m <= 0 or g.frame_m < 0:
            raise ValueError(f"invalid gate {g}: need a non-zero normal and positive opening size")
        n = n / np.linalg.norm(n)
        rows.append([*g.centre, n[0], n[1], g.width_m / 2, g.height_m / 2, g.frame_m])
    if not rows:
        raise ValueError("a slalom course needs at least one gate")
    return np.array(rows, dtype=np.float64)


TERMS = (
    "approach",  # d_prev - d to the gate targeted at the start of the step, m
    "distance",  # distance to the next gate's centre, m
    "gate_passed",  # 1 per gate passed
    "course_completed",  # 1 when the last gate is passed with all gates passed
    "gate_missed",  # 1 per gate plane crossed outside the gate
    "collision",  # 1 on ground (z < 0.2 m) or gate-frame contact
    "out_of_bounds",  # 1 on leaving the flight box
    "crash",  # 1 on any terminating collision or out-of-bounds event
    "overspeed",  # max(0, ||v|| - 6 m/s): speed beyond what the turns between gates allow
)
T_APPROACH, T_DIST, T_PASSED, T_COMPLETED, T_MISSED, T_COLLISION, T_OOB, T_CRASH, T_OVERSPEED = range(len(TERMS))
SPEED_LIMIT_MPS = 6.0

COLUMNS = (
    "next_gate",
    "prev_distance",
    "gates_passed",
    "gates_missed",
    "collisions",
    "time_s",
    "course_time_s",
    "crashed",
)
C_NEXT, C_PREV_D, C_PASSED, C_MISSED, C_COLLISIONS, C_TIME, C_COURSE_TIME, C_CRASHED = range(len(COLUMNS))

# Outcome of crossing a gate plane.
NO_CROSSING, PASSED, FRAME_HIT, MISSED = 0, 1, 2, 3


@nb.njit(cache=True)
def gate_plane_crossing(p0, p1, gate):
    """Outcome of the straight segment p0 -> p1 (3,) against one packed gate row (8,)."""
    nx, ny = gate[G_NX], gate[G_NY]
    s0 = (p0[0] - gate[G_CX]) * nx + (p0[1] - gate[G_CY]) * ny
    s1 = (p1[0] - gate[G_CX]) * nx + (p1[1] - gate[G_CY]) * ny
    if not (s0 < 0.0 <= s1):
        return NO_CROSSING
    a = s0 / (s0 - s1)
    cx = p0[0] + a * (p1[0] - p0[0])
    cy = p0[1] + a * (p1[1] - p0[1])
    cz = p0[2] + a * (p1[2] - p0[2])
    lateral = abs((cx - gate[G_CX]) * -ny + (cy - gate[G_CY]) * nx)
    vertical = abs(cz - gate[G_CZ])
    if lateral <= gate[G_HW] and vertical <= gate[G_HH]:
        return PASSED
    if lateral <= gate[G_HW] + gate[G_FRAME] and vertical <= gate[G_HH] + gate[G_FRAME]:
        return FRAME_HIT
    return MISSED


@nb.njit(cache=True, inline="always")
def _distance_to(x, gate):
    return norm3(gate[G_CX] - x[0], gate[G_CY] - x[1], gate[G_CZ] - x[2])


@nb.njit(cache=True)
def _observe_one(x, gates, s, lookahead, out):
    """State (13), then the centre of the next gate - position (3), then ``lookahead`` more gates
    (3 each); zeros stand in for gates beyond the last."""
    for j in range(13):
        out[j] = x[j]
    k = int(s[C_NEXT])
    for m in range(lookahead + 1):
        base = 13 + 3 * m
        if k + m < gates.shape[0]:
            out[base] = gates[k + m, G_CX] - x[0]
            out[base + 1] = gates[k + m, G_CY] - x[1]
            out[base + 2] = gates[k + m, G_CZ] - x[2]
        else:
            out[base] = 0.0
            out[base + 1] = 0.0
            out[base + 2] = 0.0


@nb.njit(cache=True)
def _observe(states, gates, ts, lookahead, obs, idx):
    for i in idx:
        _observe_one(states[i], gates, ts[i], lookahead, obs[i])


def _evaluate(
    prev_states, states, ts, weights, gates, bounds, end_on_miss, lookahead, dt, obs, reward, terms, terminated,
    success,
):  # fmt: skip
    n_gates = gates.shape[0]
    for i in nb.prange(states.shape[0]):
        x = states[i]
        s = ts[i]
        t = terms[i]
        for j in range(t.shape[0]):
            t[j] = 0.0
        s[C_TIME] += dt
        k = int(s[C_NEXT])
        collided = False
        if k < n_gates:
            outcome = gate_plane_crossing(prev_states[i], x, gates[k])
            t[T_APPROACH] = s[C_PREV_D] - _distance_to(x, gates[k])
            if outcome == PASSED:
                s[C_PASSED] += 1.0
                t[T_PASSED] = 1.0
            elif outcome == MISSED:
                s[C_MISSED] += 1.0
                t[T_MISSED] = 1.0
            elif outcome == FRAME_HIT:
                collided = True
            if outcome == PASSED or outcome == MISSED:
                k += 1
                s[C_NEXT] = k
        finished = k >= n_gates
        completed = finished and s[C_PASSED] == n_gates
        if completed and t[T_PASSED] == 1.0:
            t[T_COMPLETED] = 1.0
            s[C_COURSE_TIME] = s[C_TIME]
        d = _distance_to(x, gates[k]) if not finished else 0.0
        s[C_PREV_D] = d
        t[T_DIST] = d
        if x[2] < bounds[4]:
            collided = True
        oob = abs(x[0]) > bounds[0] or x[1] < bounds[1] or x[1] > bounds[2] or x[2] > bounds[3]
        if collided:
            s[C_COLLISIONS] += 1.0
            t[T_COLLISION] = 1.0
        if oob:
            t[T_OOB] = 1.0
        if collided or oob:
            t[T_CRASH] = 1.0
            s[C_CRASHED] = 1.0
        t[T_OVERSPEED] = max(0.0, norm3(x[3], x[4], x[5]) - SPEED_LIMIT_MPS)
        missed = end_on_miss and t[T_MISSED] == 1.0
        terminated[i] = finished or collided or oob or missed
        success[i] = completed and not (collided or oob)
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, gates, s, lookahead, obs[i])


_evaluate = BatchedKernel(_evaluate)


class SlalomTask(Task):
    """Fly a course of gates in order; the default course is the report's five gates."""

    name = "slalom"
    obs_dim = 16
    max_episode_steps = 400
    term_names = TERMS
    state_columns = COLUMNS
    metric_names = ("gates_passed", "gates_missed", "collisions", "course_time_s", "time_s", "crashed")
    variants = {
        # Report §4.3, Tables 6-7, exactly.
        "report": {
            "approach": 1.0,
            "distance": -0.1,
            "gate_passed": 100.0,
            "course_completed": 200.0,
            "gate_missed": -50.0,
            "collision": -100.0,
            "out_of_bounds": -100.0,
            "crash": -50.0,
        },
    }
    # Our fix (docs/results.md): as in the dive, the report's crash penalties (-150 in all) cost
    # less than flying on while the distance penalty accrues, which makes crashing early pay; with
    # crashes made expensive the pilot hovers at the start, so approaching pays 10 per metre; then
    # racing straight past all five gates pays (10 x 15 m per gate > 50 per miss), so a miss
    # costs 300 and, in the default training profile, ends the episode (``end_on_miss``): with
    # misses that do not end it, passing gate 1 was worth less than hovering in front of it,
    # because the pilot then missed gate 2 at -500. Paid 10 per metre, it then raced through gate 1
    # at 21 m/s and could not turn for gate 2: speed beyond 6 m/s costs 5 per m/s per step.
    # With a gate worth 100, two of three seeds then stopped for good in front of gate 3 or 4:
    # hovering there costs almost nothing, while passing leads on to a gate the pilot may still
    # miss (-300). A gate passed pays 300.
    variants["default"] = {
        **variants["report"],
        "gate_passed": 300.0,
        "approach": 10.0,
        "gate_missed": -300.0,
        "crash": -1000.0,
        "overspeed": -5.0,
    }

    def __init__(
        self,
        reward_variant="default",
        course=None,
        bounds: Bounds | None = None,
        end_on_miss: bool = False,
        lookahead: int = 0,
        params=None,
        reward_weights=None,
    ):
        """``end_on_miss``: a missed gate ends the episode (success is out of reach then).
        ``lookahead``: also observe the centres of this many gates after the next one (relative
        to the drone, 3 values each), so a pilot can plan its exit from a gate; SPEC's
        observation is ``lookahead=0`` (16 values)."""
        super().__init__(reward_variant, params, reward_weights)
        self.end_on_miss = bool(end_on_miss)
        if isinstance(lookahead, bool) or not isinstance(lookahead, int) or lookahead < 0:
            raise ValueError(f"lookahead must be a non-negative integer (gates), got {lookahead!r}")
        self.lookahead = lookahead
        self.obs_dim = 16 + 3 * lookahead
        self.course = tuple(course) if course is not None else report_course()
        self.gates = pack_course(self.course)
        self.bounds = bounds or Bounds()
        b = self.bounds
        self._bounds = np.array([b.max_abs_x, b.min_y, b.max_y, b.max_z, b.ground_z])

    def sample_initial(self, rngs):
        states = uniform_hover_start(rngs, (0.0, 0.0, 2.0))
        rows = np.zeros((len(rngs), len(COLUMNS)))
        rows[:, C_PREV_D] = np.linalg.norm(self.gates[0, :3] - states[:, :3], axis=1)
        rows[:, C_COURSE_TIME] = np.nan
        return states, rows

    def evaluate(self, prev_states, states, thrusts, task_state, dt, obs, reward, terms, terminated, success):
        _evaluate(
            states.shape[0], prev_states, states, task_state, self.weights, self.gates, self._bounds, self.end_on_miss,
            self.lookahead, dt, obs, reward, terms, terminated, success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, obs, idx):
        _observe(states, self.gates, task_state, self.lookahead, obs, idx)

    def config(self):
        return {**super().config(), "end_on_miss": self.end_on_miss, "lookahead": self.lookahead}
