"""Hover: recover to a random setpoint and hold it (drone RL's usual first task).

Start within 1 m of a setpoint 1.5-3 m high, moving up to 1 m/s per axis, rolled and pitched up
to ±30°, any yaw, body rates up to ±1 rad/s. Success: no crash and, for the last 2 s of the
5 s episode, within 0.1 m and 0.2 m/s of the setpoint with tilt below 10° (holding against a
1 m/s^2 wind takes 5.8°).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

from agilequad.dynamics.rotations import euler_to_quaternion
from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Reset, Task
from agilequad.tasks.common import cos_tilt, norm3, thrust_change, weighted_sum
from agilequad.tasks.layout import PackedConfig, slots
from agilequad.tasks.options import TaskOptions, boolean, option, positive
from agilequad.tasks.presentation import Camera, Line, MarkerShape, PathPlot, Presentation, Reference, TimePlot

TERMS = (
    "alive",  # 1 every step the drone has not crashed
    "position_error",  # ||setpoint - position||, m
    "velocity",  # ||v||, m/s
    "angular_velocity",  # ||omega||, rad/s
    "tilt",  # 1 - cos(tilt)
    "in_tolerance",  # 1 while within the position, speed and tilt tolerances
    "crash",  # 1 on hitting the ground or straying beyond max_distance_m
    "thrust_change",  # ||F - F_prev||, N: how much the four thrusts moved this step (0 on the first)
)
T_ALIVE, T_POS, T_VEL, T_ANG, T_TILT, T_IN_TOL, T_CRASH, T_DTHRUST = slots(
    TERMS, "alive", "position_error", "velocity", "angular_velocity", "tilt", "in_tolerance", "crash", "thrust_change"
)

COLUMNS = (
    "time_s",
    "hold_steps",  # consecutive steps within tolerance
    "hold_s",  # the same, in seconds
    "distance_m",  # current distance to the setpoint
    "speed_mps",  # current speed
    "tilt_deg",  # current tilt
    "first_in_tolerance_s",  # time the drone was first within tolerance, NaN before
    "crashed",
    "prev_thrust_0",  # the thrusts of the step before, N (NaN before the first step)
    "prev_thrust_1",
    "prev_thrust_2",
    "prev_thrust_3",
    "error_integral_x",  # integral of setpoint - position over the episode, m s (clamped; option error_integral)
    "error_integral_y",
    "error_integral_z",
)
C_TIME, C_HOLD, C_HOLD_S, C_DIST, C_SPEED, C_TILT, C_FIRST, C_CRASHED, C_PREV_F, C_INT = slots(
    COLUMNS,
    "time_s",
    "hold_steps",
    "hold_s",
    "distance_m",
    "speed_mps",
    "tilt_deg",
    "first_in_tolerance_s",
    "crashed",
    "prev_thrust_0",
    "error_integral_x",
)  # the four previous thrusts and the three integrals follow their first

CONFIG = PackedConfig(
    tol_pos="tolerance_m",
    tol_speed="tolerance_speed_mps",
    tol_tilt=lambda task: math.radians(task.options.tolerance_tilt_deg),
    hold_s="hold_s",
    ground_z="ground_altitude_m",
    max_dist="max_distance_m",
    int_on="error_integral",
    int_limit="error_integral_limit_ms",
    int_radius="error_integral_radius_m",
)
K_TOL_POS, K_TOL_SPEED, K_TOL_TILT, K_HOLD_S, K_GROUND_Z, K_MAX_DIST, K_INT_ON, K_INT_LIMIT, K_INT_RADIUS = (
    CONFIG.slots(
        "tol_pos", "tol_speed", "tol_tilt", "hold_s", "ground_z", "max_dist", "int_on", "int_limit", "int_radius"
    )
)


@dataclass(frozen=True)
class HoverOptions(TaskOptions):
    """Options of the hover (``agilequad/Hover-v0``)."""

    setpoint_spread_m: float = option(2.0, "setpoint x, y ~ U(-spread, spread)", "m", positive)
    setpoint_min_altitude_m: float = option(1.5, "setpoint z ~ U(min, max): min", "m", positive)
    setpoint_max_altitude_m: float = option(3.0, "setpoint z ~ U(min, max): max", "m", positive)
    start_distance_m: float = option(
        1.0, "start position uniform in the ball of this radius around the setpoint", "m", positive
    )
    start_speed_mps: float = option(1.0, "start velocity ~ U(-v, v) per axis", "m/s", positive)
    start_tilt_deg: float = option(
        30.0, "start roll and pitch ~ U(-a, a); yaw uniform in (-180°, 180°]", "deg", positive
    )
    start_rate_radps: float = option(1.0, "start body rates ~ U(-w, w) per axis", "rad/s", positive)
    tolerance_m: float = option(0.1, "success: distance to the setpoint below this ...", "m", positive)
    tolerance_speed_mps: float = option(0.2, "... and speed below this ...", "m/s", positive)
    tolerance_tilt_deg: float = option(10.0, "... and tilt below this ...", "deg", positive)
    hold_s: float = option(2.0, "... for this long at the end of the episode", "s", positive)
    ground_altitude_m: float = option(0.1, "below this the drone has hit the ground (episode ends)", "m", positive)
    max_distance_m: float = option(
        5.0, "beyond this distance from the setpoint the episode ends as a crash", "m", positive
    )
    error_integral: bool = option(
        False,
        "append the integral of setpoint - position (3 values, m s) to the observation: a PID's integral, "
        "for holding against wind; it sums only within `error_integral_radius_m` of the setpoint (no wind-up "
        "on the way there), each axis clamped to ±`error_integral_limit_ms`",
        check=boolean,
    )
    error_integral_limit_ms: float = option(1.0, "clamp of each error integral", "m s", positive)
    error_integral_radius_m: float = option(
        0.3, "the error integral sums only while the distance to the setpoint is below this", "m", positive
    )


@nb.njit(cache=True)
def _observe_one(x, sp, s, integral, out):
    for j in range(13):
        out[j] = x[j]
    out[13] = sp[0] - x[0]
    out[14] = sp[1] - x[1]
    out[15] = sp[2] - x[2]
    if integral:
        for j in range(3):
            out[16 + j] = s[C_INT + j]


def _observe(states, setpoints, ts, integral, obs, idx):
    for k in nb.prange(idx.shape[0]):  # resets, and the sensed states under noise: threaded for large batches
        i = idx[k]
        _observe_one(states[i], setpoints[i], ts[i], integral, obs[i])


_observe = BatchedKernel(_observe)


def _score(states, thrusts, ts, weights, cfg, setpoints, dt, obs, reward, terms, terminated, success):
    hold_needed = int(math.ceil(cfg[K_HOLD_S] / dt - 1e-9))
    cos_tol = math.cos(cfg[K_TOL_TILT])
    integral, limit, radius = cfg[K_INT_ON] != 0.0, cfg[K_INT_LIMIT], cfg[K_INT_RADIUS]
    for i in nb.prange(states.shape[0]):
        x = states[i]
        s = ts[i]
        t = terms[i]
        sp = setpoints[i]
        s[C_TIME] += dt
        dist = norm3(sp[0] - x[0], sp[1] - x[1], sp[2] - x[2])
        if dist < radius:  # of the true state, as the flip's phi_cum is (docs/conventions.md)
            for j in range(3):
                s[C_INT + j] = min(limit, max(-limit, s[C_INT + j] + (sp[j] - x[j]) * dt))
        speed = norm3(x[3], x[4], x[5])
        c = cos_tilt(x)
        inside = dist < cfg[K_TOL_POS] and speed < cfg[K_TOL_SPEED] and c > cos_tol
        if inside:
            s[C_HOLD] += 1.0
            if s[C_FIRST] != s[C_FIRST]:  # NaN: first time inside
                s[C_FIRST] = s[C_TIME]
        else:
            s[C_HOLD] = 0.0
        s[C_HOLD_S] = s[C_HOLD] * dt
        s[C_DIST] = dist
        s[C_SPEED] = speed
        s[C_TILT] = math.degrees(math.acos(min(1.0, max(-1.0, c))))
        crashed = x[2] < cfg[K_GROUND_Z] or dist > cfg[K_MAX_DIST]
        if crashed:
            s[C_CRASHED] = 1.0
        t[T_ALIVE] = 0.0 if crashed else 1.0
        t[T_POS] = dist
        t[T_VEL] = speed
        t[T_ANG] = norm3(x[10], x[11], x[12])
        t[T_TILT] = 1.0 - c
        t[T_IN_TOL] = 1.0 if inside else 0.0
        t[T_CRASH] = 1.0 if crashed else 0.0
        t[T_DTHRUST] = thrust_change(s, C_PREV_F, thrusts[i])
        terminated[i] = crashed
        success[i] = (not crashed) and s[C_HOLD] >= hold_needed
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, sp, s, integral, obs[i])


_score = BatchedKernel(_score)


class HoverTask(Task):
    """Recover from a perturbed start to a random setpoint and hold it."""

    name = "hover"
    env_name = "Hover"
    summary = "recover to a random setpoint 1.5-3 m high and hold it within 0.1 m for the last 2 s of 5 s"
    Options = HoverOptions
    episode_s = 5.0
    term_names = TERMS
    feature_docs = {  # what each reward feature is, as docs/conventions.md shows it (generated)
        "alive": "1 every step without a crash",
        "position_error": "distance to the setpoint, m",
        "velocity": "‖v‖, m/s",
        "angular_velocity": "‖ω‖, rad/s",
        "tilt": "1 − cos(tilt)",
        "in_tolerance": "1 while within the position, speed and tilt tolerances",
        "crash": "1 on a crash",
        "thrust_change": "‖F − F_prev‖ over the four applied thrusts, N (0 on an episode's first step)",
    }
    failure_term = "crash"
    failure_column = "crashed"
    state_columns = COLUMNS
    metric_names = ("distance_m", "speed_mps", "tilt_deg", "hold_s", "first_in_tolerance_s", "time_s", "crashed")
    variants = {
        # Within 2 m of the setpoint staying alive pays more than the position error costs, and the
        # crash's -200 outweighs the steps left beyond it; being inside the tolerance pays on top,
        # which is what the success test asks for. (A heavier position_error moves that 2 m in:
        # at -4, from 0.5 m out a step costs more than it pays, and a policy may learn to crash.)
        "default": {
            "alive": 2.0,
            "position_error": -1.0,
            "velocity": -0.2,
            "angular_velocity": -0.05,
            "tilt": -1.0,
            "in_tolerance": 1.0,
            "crash": -200.0,
            "thrust_change": 0.0,
        },
    }

    @property
    def obs_dim(self) -> int:
        return 19 if self.options.error_integral else 16

    @property
    def episode_fields(self):
        return {"setpoint": (3,)}

    def packed_config(self):
        return CONFIG.pack(self)

    def sample(self, rngs):
        o = self.options
        m = len(rngs)
        # Two draws per drone from its own generator (a batch samples what single envs do); the
        # rest is array arithmetic over the batch.
        u = np.array([rng.random(13) for rng in rngs]).reshape(m, 13)  # U[0, 1)
        direction = np.array([rng.normal(size=3) for rng in rngs]).reshape(m, 3)
        direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
        setpoints = np.empty((m, 3))
        setpoints[:, :2] = o.setpoint_spread_m * (2.0 * u[:, 0:2] - 1.0)
        setpoints[:, 2] = o.setpoint_min_altitude_m + (o.setpoint_max_altitude_m - o.setpoint_min_altitude_m) * u[:, 2]
        states = np.zeros((m, 13))
        radius = o.start_distance_m * np.cbrt(u[:, 3:4])  # uniform in the ball
        states[:, 0:3] = setpoints + radius * direction
        states[:, 3:6] = o.start_speed_mps * (2.0 * u[:, 4:7] - 1.0)
        tilt = math.radians(o.start_tilt_deg)
        angles = np.c_[tilt * (2.0 * u[:, 7:9] - 1.0), math.pi * (2.0 * u[:, 9] - 1.0)]
        states[:, 6:10] = euler_to_quaternion(angles)
        states[:, 10:13] = o.start_rate_radps * (2.0 * u[:, 10:13] - 1.0)
        rows = np.zeros((m, len(COLUMNS)))
        rows[:, C_DIST] = np.linalg.norm(setpoints - states[:, :3], axis=1)
        rows[:, C_FIRST] = np.nan
        rows[:, C_PREV_F : C_PREV_F + 4] = np.nan
        return Reset(states, rows, {"setpoint": setpoints})

    def score_step(self, step, out):
        _score(
            step.states.shape[0], step.states, step.thrusts, step.task_state, self.kernel_weights, self.config_array,
            step.episode["setpoint"], step.dt, out.obs, out.reward, out.terms, out.terminated, out.success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, episode, obs, idx):
        _observe(len(idx), states, episode["setpoint"], task_state, self.options.error_integral, obs, idx)

    def scenery(self, data):
        return [MarkerShape(tuple(data["setpoint"]), "setpoint", 0.05)]

    @cached_property  # the options are frozen: built once per task
    def presentation(self) -> Presentation:
        o = self.options

        def distance(ep):
            return np.linalg.norm(ep.data["setpoint"] - ep.states[:, :3], axis=1)

        return Presentation(
            plots=(
                TimePlot(
                    "hover_error",
                    "hover: distance to the setpoint",
                    "distance [m]",
                    (Line("distance to setpoint", distance),),
                    (Reference(f"tolerance {o.tolerance_m:g} m", value=o.tolerance_m),),
                ),
                TimePlot(
                    "hover_speed_tilt",
                    "hover: speed and tilt",
                    "speed [m/s]",
                    (Line("speed", lambda ep: ep.speed),),
                    (Reference(f"speed tolerance {o.tolerance_speed_mps:g} m/s", value=o.tolerance_speed_mps),),
                    "tilt [deg]",
                    (Line("tilt", lambda ep: ep.tilt_deg),),
                    (Reference(f"tilt tolerance {o.tolerance_tilt_deg:g}°", value=o.tolerance_tilt_deg),),
                ),
                PathPlot("hover_trajectory", "hover: path to the setpoint"),
            ),  # fmt: skip
            camera=Camera(eye_offset=(0.0, -1.4, 0.5)),
            summary={
                "distance_m": "final distance to setpoint [m]",
                "speed_mps": "final speed [m/s]",
                "hold_s": "held within tolerance at the end [s]",
                "first_in_tolerance_s": "first within tolerance [s]",
            },
            key_metric=("hold_s", "held {:.2f} s at the end"),
            overlay=lambda ep, k: (
                f"error {ep.column('distance_m')[k]:5.2f} m  speed {ep.speed[k]:4.2f} m/s  "
                f"held {ep.column('hold_s')[k]:3.1f} s"
            ),  # fmt: skip
        )
