"""Slalom (report §4.3): through five gates alternating left and right along world +y."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from functools import cached_property
from pathlib import Path

import numba as nb
import numpy as np

from agilequad.dynamics.vehicles import VEHICLES, airframe
from agilequad.errors import OptionError
from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Reset, Task
from agilequad.tasks.common import norm3, uniform_hover_start, weighted_sum
from agilequad.tasks.courses import (
    DEFAULT_START,
    RANDOM_MAX_GATES,
    check_gate,
    check_layout,
    check_start,
    course_bounds,
    random_course,
    read_course,
)
from agilequad.tasks.layout import PackedConfig, slots
from agilequad.tasks.options import (
    TaskOptions,
    boolean,
    count,
    non_negative,
    one_of,
    option,
    optional_positive,
    positive,
)
from agilequad.tasks.presentation import Camera, GateShape, Line, PathPlot, Presentation, Reference, TimePlot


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

    @classmethod
    def facing(cls, centre, yaw_deg: float = 0.0, width_m: float = 2.0, height_m: float = 2.0, frame_m: float = 0.1):
        """A gate whose normal is world +y rotated by ``yaw_deg`` about world z (counter-clockwise)."""
        yaw = math.radians(yaw_deg)
        return cls(tuple(float(c) for c in centre), (-math.sin(yaw), math.cos(yaw)), width_m, height_m, frame_m)

    @classmethod
    def from_dict(cls, d: dict, where: str = "gate") -> Gate:
        """A gate from plain data, checked (tasks/courses.py, :func:`check_gate`): ``center`` (or
        ``centre``) and optional ``normal`` or ``yaw_deg``, ``size`` [width, height] or
        ``width_m``/``height_m``, ``frame_m``."""
        d = check_gate(d, where)
        if "yaw_deg" in d:
            return cls.facing(d.pop("centre"), d.pop("yaw_deg"), **d)
        return cls(**d)


def report_course() -> tuple[Gate, ...]:
    """The report's course: gate k = 1..5 at y = 15 k, x = +5 (odd k) / -5 (even k), z = 2 m."""
    return tuple(Gate(centre=(5.0 if k % 2 else -5.0, 15.0 * k, 2.0)) for k in range(1, 6))


@dataclass(frozen=True)
class Bounds:
    """Flight box; leaving it ends the episode. The defaults are the report's, for its course."""

    min_x: float = -10.0
    max_x: float = 10.0
    min_y: float = -5.0
    max_y: float = 85.0
    max_z: float = 10.0
    ground_z: float = 0.2

    def row(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in BOUNDS_ROW], dtype=np.float64)


@dataclass(frozen=True)
class SlalomOptions(TaskOptions):
    """Options of the slalom (``agilequad/Slalom-v0``)."""

    course: tuple[Gate, ...] | str | None = option(
        None,
        "gates flown in order: Gates, dicts, a YAML/JSON course file, 'random' (a new course per "
        "drone per episode) or 'report'; None: the report's five gates",
    )
    bounds: Bounds | None = option(
        None,
        "flight box (min_x, max_x, min_y, max_y, max_z, ground_z); None: the report's for its course, "
        "else 10 m around the course's gates and start",
        "m",
    )
    start: tuple[float, float, float] | None = option(
        None, "start hover position; None: the course file's, else (0, 0, 2)", "m"
    )
    end_on_miss: bool = option(False, "a missed gate ends the episode (success is out of reach then)", check=boolean)
    lookahead: int = option(
        0, "also observe the centres of this many gates after the next one (3 values each)", "gates", count
    )
    gate_normals: bool = option(
        False, "also observe each observed gate's unit normal (x, y), after its centre", check=boolean
    )
    speed_limit_mps: float = option(6.0, "`overspeed` feature counts speed beyond this", "m/s", positive)
    start_gate: str = option(
        "first",
        "`first`: every episode starts at `start`; `random` (a training aid): in front of a gate drawn "
        "uniformly, hovering halfway from the gate before it (gate 1: at `start`), the gates before it counted as "
        "passed; `through` (a training aid): as `random`, but anywhere from the gate before it to halfway, a fraction "
        "s ~ U(0, 0.5) of the way, flying at U(0, `speed_limit_mps`) in a direction turned from the leg into the gate "
        "before (from the one before that, or `start`; at s = 0) to the leg towards the gate (at s = 0.5)",
        check=one_of("first", "random", "through"),
    )
    start_height_spread_m: float = option(
        0.0,
        "with `start_gate` `random` or `through`: the starts before gates after the first are raised or lowered by "
        "U(-h, h), so that gates are also practised from above and below their centre (never lower than 0.5 m above "
        "the box's ground)",
        "m",
        non_negative,
    )
    start_lateral_spread_m: float = option(
        0.0,
        "as `start_height_spread_m`, but moved by U(-h, h) horizontally across the leg towards the gate",
        "m",
        non_negative,
    )
    course_vehicle: str = option(
        "report",
        "the airframe the course's lengths are drawn for (a course file's `vehicle`; the report's and random "
        "courses are the report vehicle's)",
        check=one_of(*VEHICLES),
    )
    course_scale: float | None = option(
        None,
        "every length of the course (gate centres, openings and frames, random legs, the start, the flight box) "
        "times this; None: the flying airframe's tip-to-tip size over the course vehicle's (docs/vehicles.md), "
        "so 1 for the report vehicle",
        check=optional_positive,
    )


# Packed config: the options as the kernels read them.
CONFIG = PackedConfig(end_on_miss="end_on_miss", lookahead="lookahead", speed_limit="speed_limit_mps",
                      normals="gate_normals")  # fmt: skip
K_END_ON_MISS, K_LOOKAHEAD, K_SPEED_LIMIT, K_NORMALS = CONFIG.slots(
    "end_on_miss", "lookahead", "speed_limit", "normals"
)
# Per-drone flight box (episode data "bounds"): it follows each drone's course.
BOUNDS_ROW = ("min_x", "max_x", "min_y", "max_y", "max_z", "ground_z")  # the fields of Bounds, in order
B_MIN_X, B_MAX_X, B_MIN_Y, B_MAX_Y, B_MAX_Z, B_GROUND_Z = slots(BOUNDS_ROW, *BOUNDS_ROW)

# A spread start is at least this far above the flight box's ground.
START_CLEARANCE_M = 0.5

# Packed gate row: centre xyz, unit normal (x, y), half width, half height, frame.
GATE_ROW = ("cx", "cy", "cz", "nx", "ny", "half_width", "half_height", "frame")
G_CX, G_CY, G_CZ, G_NX, G_NY, G_HW, G_HH, G_FRAME = slots(GATE_ROW, *GATE_ROW)


def pack_course(gates) -> np.ndarray:
    rows = []
    for g in gates:
        n = np.asarray(g.normal, float)
        if np.linalg.norm(n) == 0 or g.width_m <= 0 or g.height_m <= 0 or g.frame_m < 0:
            raise OptionError(f"invalid gate {g}: need a non-zero normal and positive opening size")
        n = n / np.linalg.norm(n)
        rows.append([*g.centre, n[0], n[1], g.width_m / 2, g.height_m / 2, g.frame_m])
    if not rows:
        raise OptionError("a slalom course needs at least one gate")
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
    "height_approach",  # |z_c - z_prev| - |z_c - z| to the gate targeted at the start of the step, m
    "time",  # 1 every step: the minimum-time objective of the dial's fast end
)
(T_APPROACH, T_DIST, T_PASSED, T_COMPLETED, T_MISSED, T_COLLISION, T_OOB, T_CRASH, T_OVERSPEED, T_HEIGHT, T_TIME) = (
    slots(
        TERMS,
        "approach",
        "distance",
        "gate_passed",
        "course_completed",
        "gate_missed",
        "collision",
        "out_of_bounds",
        "crash",
        "overspeed",
        "height_approach",
        "time",
    )
)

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
C_NEXT, C_PREV_D, C_PASSED, C_MISSED, C_COLLISIONS, C_TIME, C_COURSE_TIME, C_CRASHED = slots(
    COLUMNS,
    "next_gate",
    "prev_distance",
    "gates_passed",
    "gates_missed",
    "collisions",
    "time_s",
    "course_time_s",
    "crashed",
)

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
def _observe_one(x, gates, n_gates, s, lookahead, normals, out):
    """State (13), then per observed gate (the next one and ``lookahead`` more) its centre -
    position (3) and, with ``normals``, its unit normal (x, y); zeros stand in for gates beyond
    the last."""
    for j in range(13):
        out[j] = x[j]
    k = int(s[C_NEXT])
    width = 5 if normals else 3
    for m in range(lookahead + 1):
        base = 13 + width * m
        g = k + m
        there = g < n_gates
        out[base] = gates[g, G_CX] - x[0] if there else 0.0
        out[base + 1] = gates[g, G_CY] - x[1] if there else 0.0
        out[base + 2] = gates[g, G_CZ] - x[2] if there else 0.0
        if normals:
            out[base + 3] = gates[g, G_NX] if there else 0.0
            out[base + 4] = gates[g, G_NY] if there else 0.0


def _observe(states, gates, n_gates, ts, lookahead, normals, obs, idx):
    for k in nb.prange(idx.shape[0]):  # resets, and the sensed states under noise: threaded for large batches
        i = idx[k]
        _observe_one(states[i], gates[i], int(n_gates[i]), ts[i], lookahead, normals, obs[i])


_observe = BatchedKernel(_observe)


def _score(
    prev_states, states, ts, weights, cfg, all_gates, all_n_gates, all_bounds, dt, obs, reward, terms, terminated,
    success,
):  # fmt: skip
    end_on_miss = cfg[K_END_ON_MISS] != 0.0
    lookahead = int(cfg[K_LOOKAHEAD])
    normals = cfg[K_NORMALS] != 0.0
    for i in nb.prange(states.shape[0]):
        gates = all_gates[i]
        n_gates = int(all_n_gates[i])
        box = all_bounds[i]
        x = states[i]
        s = ts[i]
        t = terms[i]
        for j in range(t.shape[0]):
            t[j] = 0.0
        s[C_TIME] += dt
        t[T_TIME] = 1.0
        k = int(s[C_NEXT])
        collided = False
        if k < n_gates:
            outcome = gate_plane_crossing(prev_states[i], x, gates[k])
            t[T_APPROACH] = s[C_PREV_D] - _distance_to(x, gates[k])
            t[T_HEIGHT] = abs(gates[k, G_CZ] - prev_states[i, 2]) - abs(gates[k, G_CZ] - x[2])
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
        if x[2] < box[B_GROUND_Z]:
            collided = True
        oob = x[0] < box[B_MIN_X] or x[0] > box[B_MAX_X] or x[1] < box[B_MIN_Y] or x[1] > box[B_MAX_Y]
        oob = oob or x[2] > box[B_MAX_Z]
        if collided:
            s[C_COLLISIONS] += 1.0
            t[T_COLLISION] = 1.0
        if oob:
            t[T_OOB] = 1.0
        if collided or oob:
            t[T_CRASH] = 1.0
            s[C_CRASHED] = 1.0
        t[T_OVERSPEED] = max(0.0, norm3(x[3], x[4], x[5]) - cfg[K_SPEED_LIMIT])
        missed = end_on_miss and t[T_MISSED] == 1.0
        terminated[i] = finished or collided or oob or missed
        success[i] = completed and not (collided or oob)
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, gates, n_gates, s, lookahead, normals, obs[i])


_score = BatchedKernel(_score)


class SlalomTask(Task):
    """Fly a course of gates in order; the default course is the report's five gates."""

    name = "slalom"
    env_name = "Slalom"
    summary = "through five gates alternating left and right along world +y (report §4.3)"
    Options = SlalomOptions
    episode_s = 20.0
    term_names = TERMS
    feature_docs = {  # what each reward feature is, as docs/conventions.md shows it (generated)
        "approach": "d_prev − d to the gate targeted at the start of the step, m",
        "distance": "distance to the next gate's centre, m",
        "gate_passed": "1 per gate passed",
        "course_completed": "1 when the last gate is passed with all passed",
        "gate_missed": "1 per gate missed",
        "collision": "1 on ground or frame contact",
        "out_of_bounds": "1 on leaving the flight box",
        "crash": "1 on any collision or out-of-bounds termination",
        "overspeed": "max(0, ‖v‖ − `speed_limit_mps`)",
        "height_approach": (
            "\\|z_c − z_prev\\| − \\|z_c − z\\|, z_c the height of the gate targeted at the start of the step, m"
        ),
        "time": "1 every step (weight 0 in every variant; the dial's fast end)",
    }
    failure_term = "crash"
    failure_column = "crashed"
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
    # Our fix (docs/notebook/results.md): as in the dive, the report's crash penalties (-150 in all) cost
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

    # The dial's fast end (aggressiveness 1): no speed cap, and every step costs 2 (40 per second),
    # so that the course time is what is minimised, as in the racing literature's progress
    # rewards; 20 s of hovering (-800) still cost less than a crash (-1000).
    fast_end = {"overspeed": 0.0, "time": -2.0}

    def __init__(self, reward_variant="default", reward_weights=None, options=None, fast_weights=None, **option_values):
        super().__init__(reward_variant, reward_weights, options, fast_weights, **option_values)
        o = self.options
        self.random = o.course == "random"
        self._drawn_start = tuple(o.start) if o.start is not None else DEFAULT_START  # in the course's lengths
        if self.random:
            self.course, self._drawn_gates = None, None
            self._max_gates = RANDOM_MAX_GATES
        else:
            self.course = o.course or report_course()
            self._drawn_gates = pack_course(self.course)
            self._max_gates = len(self._drawn_gates)
        if o.bounds is not None:
            self._drawn_bounds = o.bounds.row()
        elif o.course is None:
            self._drawn_bounds = Bounds().row()
        else:
            self._drawn_bounds = None if self.random else course_bounds(self._drawn_gates, self._drawn_start)
        self.scale_course(1.0 if o.course_scale is None else o.course_scale)

    def scale_course(self, scale: float) -> None:
        """Fly the course with every length times ``scale`` (docs/vehicles.md, "Courses and
        airframes"): gate centres, openings and frames, the start and the flight box; the gates'
        normals stay."""
        self.scale = float(scale)
        """What the course's lengths are multiplied by (1: as drawn)."""
        self.start = tuple(self.scale * c for c in self._drawn_start)
        """Where the drones start, m."""
        self.gates = None if self._drawn_gates is None else _scaled_rows(self._drawn_gates, self.scale)
        """(G, 8) packed gate rows of the course as flown (None for random courses)."""
        self._bounds = None if self._drawn_bounds is None else self.scale * self._drawn_bounds
        self.episode_s = type(self).episode_s * max(1.0, self.scale)
        """The time limit, s: a longer course is given longer, at the same speeds (the safe end's
        speed charge starts at the same ``speed_limit_mps``); a shorter one keeps the 20 s."""

    def fit_vehicle(self, flown) -> None:
        """Scale the course to the airframe ``flown`` unless ``course_scale`` is given: by its
        tip-to-tip size over that of the airframe the course was drawn for."""
        if self.options.course_scale is None:
            self.scale_course(flown.size_m / airframe(self.options.course_vehicle).size_m)

    @classmethod
    def coerce_options(cls, values):
        values = dict(values)
        course = values.get("course")
        if course == "report":  # the report's five gates, by name
            values["course"] = course = None
        if course is not None and course != "random":
            if isinstance(course, Path):
                course = str(course)
            if isinstance(course, bytes) or not (isinstance(course, str) or hasattr(course, "__iter__")):
                raise OptionError(
                    f"course must be a list of gates, a course file, 'random' or 'report', got {course!r}"
                )
            if isinstance(course, (str, dict)):
                gates, start, vehicle = read_course(course)
                if start is not None and values.get("start") is None:
                    values["start"] = start
                if vehicle is not None and values.get("course_vehicle") is None:
                    values["course_vehicle"] = vehicle
            else:
                gates = list(course)
            values["course"] = tuple(g if isinstance(g, Gate) else Gate.from_dict(g, f"gate {k}") for k, g in enumerate(gates, 1))  # fmt: skip
        if values.get("start") is not None:
            values["start"] = check_start(values["start"], "start")
        if values.get("course") not in (None, "random"):
            check_layout(pack_course(values["course"]), values.get("start") or DEFAULT_START)
        if isinstance(values.get("bounds"), dict):
            try:
                values["bounds"] = Bounds(**values["bounds"])
            except TypeError:
                raise OptionError(
                    f"bounds takes {', '.join(f.name for f in fields(Bounds))}; got {values['bounds']!r}"
                ) from None
        return values

    @property
    def obs_dim(self) -> int:
        return 13 + (5 if self.options.gate_normals else 3) * (1 + self.options.lookahead)

    @property
    def end_on_miss(self) -> bool:
        return self.options.end_on_miss

    @property
    def lookahead(self) -> int:
        return self.options.lookahead

    @property
    def episode_fields(self):
        return {"gates": (self._max_gates, 8), "n_gates": (), "bounds": (6,)}

    def packed_config(self):
        return CONFIG.pack(self)

    def sample(self, rngs):
        states = uniform_hover_start(rngs, self.start)
        m = len(rngs)
        if self.random:  # drawn after the start, from the same generator: a seed gives one course
            drawn = [random_course(rng, self._drawn_start) for rng in rngs]
            gates = _scaled_rows(np.array([g for g, _ in drawn]).reshape(m, RANDOM_MAX_GATES, 8), self.scale)
            n_gates = np.array([float(n) for _, n in drawn])
            bounds = self.scale * np.array([course_bounds(g[:n], self._drawn_start) for g, n in drawn]).reshape(m, 6)
            if self._bounds is not None:
                bounds[:] = self._bounds
        else:
            gates = np.broadcast_to(self.gates, (m, *self.gates.shape)).copy()
            n_gates = np.full(m, float(len(self.gates)))
            bounds = np.tile(self._bounds, (m, 1))
        rows = np.zeros((m, len(COLUMNS)))
        if self.options.start_gate != "first":  # drawn last: a seed gives the same course either way
            first = np.array([rng.integers(0, int(n)) for rng, n in zip(rngs, n_gates)])
            later = first > 0  # gate 0: the task's own start
            drones = np.arange(m)[later]
            passed, target = gates[drones, first[later] - 1, :3], gates[drones, first[later], :3]
            later_rngs = np.asarray(rngs)[later]
            if self.options.start_gate == "random":
                states[later, :3] += 0.5 * (passed + target) - np.asarray(self.start)
            else:  # between the gate before and halfway, flying on at a random speed
                before = np.where(
                    (first[later] > 1)[:, None], gates[drones, np.maximum(first[later] - 2, 0), :3], self.start
                )
                draws = np.array([rng.uniform(0.0, 1.0, 2) for rng in later_rngs]).reshape(-1, 2)
                frac, speed = 0.5 * draws[:, :1], self.options.speed_limit_mps * draws[:, 1:]
                leg_in, leg_out = _unit(passed - before), _unit(target - passed)
                states[later, :3] += passed + frac * (target - passed) - np.asarray(self.start)
                states[later, 3:6] += _unit((1.0 - 2.0 * frac) * leg_in + 2.0 * frac * leg_out) * speed
            o = self.options
            if o.start_height_spread_m > 0.0 or o.start_lateral_spread_m > 0.0:
                # drawn after the rest: the positions and speeds stay those without it
                h = np.array([o.start_lateral_spread_m, o.start_height_spread_m])
                u = np.array([rng.uniform(-1.0, 1.0, 2) for rng in later_rngs]).reshape(-1, 2) * h
                leg = target - passed
                side = _unit(np.column_stack([-leg[:, 1], leg[:, 0], np.zeros(len(leg))]))
                states[later, :3] += u[:, :1] * side
                floor = bounds[later, B_GROUND_Z] + START_CLEARANCE_M  # never a start in the ground
                states[later, 2] = np.maximum(states[later, 2] + u[:, 1], floor)
            rows[:, C_NEXT] = rows[:, C_PASSED] = first
        next_centres = gates[np.arange(m), rows[:, C_NEXT].astype(int), :3]
        rows[:, C_PREV_D] = np.linalg.norm(next_centres - states[:, :3], axis=1)
        rows[:, C_COURSE_TIME] = np.nan
        return Reset(states, rows, {"gates": gates, "n_gates": n_gates, "bounds": bounds})

    def score_step(self, step, out):
        _score(
            step.states.shape[0], step.prev_states, step.states, step.task_state, self.kernel_weights, self.config_array,
            step.episode["gates"], step.episode["n_gates"], step.episode["bounds"], step.dt,
            out.obs, out.reward, out.terms, out.terminated, out.success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, episode, obs, idx):
        o = self.options
        _observe(
            len(idx), states, episode["gates"], episode["n_gates"], task_state, o.lookahead, o.gate_normals, obs, idx
        )

    def options_config(self):
        out = super().options_config()
        if self.options.course is not None and not self.random:
            out["course"] = [_gate_dict(g) for g in self.options.course]
        return out

    def scenery(self, data):
        n = int(data["n_gates"])
        return [
            GateShape((g[G_CX], g[G_CY], g[G_CZ]), (g[G_NX], g[G_NY]), g[G_HW], g[G_HH], g[G_FRAME], f"{k + 1}")
            for k, g in enumerate(data["gates"][:n])
        ]

    @cached_property  # the options are frozen: built once per task
    def presentation(self) -> Presentation:
        n = "3-7" if self.random else len(self.gates)
        return Presentation(
            plots=(
                PathPlot("slalom_topdown", "slalom: top-down path", view="top"),
                PathPlot("slalom_trajectory", "slalom: 3D trajectory and gates"),
                TimePlot(
                    "slalom_gates",
                    "slalom: gates over time",
                    "gates",
                    (
                        Line("gates passed", lambda ep: ep.column("gates_passed"), step=True),
                        Line("gates missed", lambda ep: ep.column("gates_missed"), step=True),
                    ),
                    lambda ep: (Reference(f"all {int(ep.data['n_gates'])} gates", value=float(ep.data["n_gates"])),),
                ),
            ),  # fmt: skip
            camera=Camera(eye_offset=(0.0, -1.6, 0.7), target_offset=(0.0, 1.0, 0.0), minimap="top"),
            summary={
                "gates_passed": f"gates passed (of {n})",
                "course_time_s": "course time [s]",
                "collisions": "collisions",
            },
            key_metric=("gates_passed", "gates passed {:.0f}/" + str(n)),
            # the report's env, where misses go on
            also_evaluate={"evaluation_with_end_on_miss_false": {"end_on_miss": False}} if self.end_on_miss else {},
            overlay=lambda ep, k: (
                f"gates {int(ep.column('gates_passed')[k])}/{int(ep.data['n_gates'])}  speed {ep.speed[k]:4.1f} m/s"
            ),  # fmt: skip
        )


def _scaled_rows(rows: np.ndarray, scale: float) -> np.ndarray:
    """Packed gate rows (..., 8) with their lengths (centre, half sizes, frame) times ``scale``."""
    if scale == 1.0:
        return rows
    out = rows * scale
    out[..., [G_NX, G_NY]] = rows[..., [G_NX, G_NY]]
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (M, 3) scaled to length 1 (zero rows stay zero)."""
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def _gate_dict(g: Gate) -> dict:
    return {"centre": list(g.centre), "normal": list(g.normal), "width_m": g.width_m, "height_m": g.height_m,
            "frame_m": g.frame_m}  # fmt: skip
