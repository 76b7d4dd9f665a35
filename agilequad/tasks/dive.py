"""Dive (report §4.2): from about 20 m down to a landing zone at (0, 0, 1) m."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Reset, Task
from agilequad.tasks.common import cos_tilt, norm3, weighted_sum
from agilequad.tasks.layout import PackedConfig, slots
from agilequad.tasks.options import TaskOptions, option, positive, vector3
from agilequad.tasks.presentation import Camera, Line, PathPlot, Presentation, Reference, TimePlot, ZoneShape

TERMS = (
    "altitude_progress",  # d_z,prev - d_z, m
    "completion",  # 1 on success
    "horizontal_drift",  # ||(x, y) - (x_t, y_t)||, m
    "angular_velocity",  # ||omega||, rad/s
    "excessive_tilt",  # cos(theta_max) - cos(theta) when theta > theta_max
    "inverted",  # 1 if cos(theta) < 0
    "ground_collision",  # 1 if z < 0.5 m
    "time",  # 1 every step
    "out_of_bounds",  # 1 on leaving the 20 m radius
    "horizontal_progress",  # h_prev - h, m: horizontal approach to the target this step
)
(T_PROG, T_DONE, T_DRIFT, T_ANG, T_TILT, T_INV, T_GROUND, T_TIME, T_OOB, T_HPROG) = slots(
    TERMS,
    "altitude_progress",
    "completion",
    "horizontal_drift",
    "angular_velocity",
    "excessive_tilt",
    "inverted",
    "ground_collision",
    "time",
    "out_of_bounds",
    "horizontal_progress",
)

COLUMNS = (
    "prev_dz",
    "time_s",
    "time_to_target_s",  # NaN until success
    "max_tilt_deg",
    "landing_speed_mps",  # ||v|| at success, NaN before
    "reached",
    "crashed",
    "prev_horizontal",  # horizontal distance to the target at the previous step, m
)
C_PREV_DZ, C_TIME, C_TTT, C_MAX_TILT, C_LAND_SPEED, C_REACHED, C_CRASHED, C_PREV_H = slots(
    COLUMNS,
    "prev_dz",
    "time_s",
    "time_to_target_s",
    "max_tilt_deg",
    "landing_speed_mps",
    "reached",
    "crashed",
    "prev_horizontal",
)

# Packed config: the options as the kernels read them.
CONFIG = PackedConfig(
    max_tilt=lambda task: math.radians(task.options.max_tilt_deg),
    arena="arena_radius_m",
    zone_half_height="zone_half_height_m",
    zone_radius="zone_radius_m",
    max_vz="max_vertical_speed_mps",
    ground_z="ground_altitude_m",
)
K_MAX_TILT, K_ARENA, K_ZONE_HALF_HEIGHT, K_ZONE_RADIUS, K_MAX_VZ, K_GROUND_Z = CONFIG.slots(
    "max_tilt", "arena", "zone_half_height", "zone_radius", "max_vz", "ground_z"
)


@dataclass(frozen=True)
class DiveOptions(TaskOptions):
    """Options of the dive (``agilequad/Dive-v0``)."""

    target: tuple[float, float, float] = option(
        (0.0, 0.0, 1.0), "centre of the landing zone (world frame)", "m", vector3
    )
    zone_half_height_m: float = option(0.5, "success: abs(z - target z) below this ...", "m", positive)
    zone_radius_m: float = option(1.5, "... and horizontal distance to the target below this ...", "m", positive)
    max_vertical_speed_mps: float = option(1.0, "... and abs(v_z) below this", "m/s", positive)
    start_altitude_mean_m: float = option(20.0, "start altitude z0 ~ N(mean, std^2), mean", "m", positive)
    start_altitude_std_m: float = option(3.0, "start altitude z0, standard deviation", "m", positive)
    start_altitude_min_m: float = option(10.0, "start altitude z0 is clipped to [min, max]: min", "m", positive)
    start_altitude_max_m: float = option(30.0, "start altitude z0 clip: max", "m", positive)
    start_spread_m: float = option(1.0, "start x, y ~ U(-spread, spread)", "m", positive)
    max_tilt_deg: float = option(60.0, "`excessive_tilt` counts beyond this tilt", "deg", positive)
    arena_radius_m: float = option(
        20.0, "leaving this horizontal radius around the target ends the episode", "m", positive
    )
    ground_altitude_m: float = option(0.5, "below this the drone has hit the ground", "m", positive)


@nb.njit(cache=True)
def _observe_one(x, tx, ty, tz, out):
    for j in range(13):
        out[j] = x[j]
    out[13] = tx - x[0]
    out[14] = ty - x[1]
    out[15] = tz - x[2]


def _observe(states, targets, obs, idx):
    for k in nb.prange(idx.shape[0]):  # resets, and the sensed states under noise: threaded for large batches
        i = idx[k]
        _observe_one(states[i], targets[i, 0], targets[i, 1], targets[i, 2], obs[i])


_observe = BatchedKernel(_observe)


def _score(states, ts, weights, cfg, targets, dt, obs, reward, terms, terminated, success):
    max_tilt = cfg[K_MAX_TILT]
    cos_max = math.cos(max_tilt)
    for i in nb.prange(states.shape[0]):
        tx, ty, tz = targets[i, 0], targets[i, 1], targets[i, 2]
        x = states[i]
        s = ts[i]
        t = terms[i]
        s[C_TIME] += dt
        dz = abs(x[2] - tz)
        horizontal = math.sqrt((x[0] - tx) ** 2 + (x[1] - ty) ** 2)
        c = cos_tilt(x)
        tilt = math.acos(min(1.0, max(-1.0, c)))
        s[C_MAX_TILT] = max(s[C_MAX_TILT], math.degrees(tilt))
        reached = dz < cfg[K_ZONE_HALF_HEIGHT] and horizontal < cfg[K_ZONE_RADIUS] and abs(x[5]) < cfg[K_MAX_VZ]
        ground = x[2] < cfg[K_GROUND_Z]
        oob = horizontal > cfg[K_ARENA]
        if reached:
            s[C_REACHED] = 1.0
            s[C_TTT] = s[C_TIME]
            s[C_LAND_SPEED] = norm3(x[3], x[4], x[5])
        if ground or oob:
            s[C_CRASHED] = 1.0
        t[T_PROG] = s[C_PREV_DZ] - dz
        t[T_DONE] = 1.0 if reached else 0.0
        t[T_DRIFT] = horizontal
        t[T_ANG] = norm3(x[10], x[11], x[12])
        t[T_TILT] = (cos_max - c) if tilt > max_tilt else 0.0
        t[T_INV] = 1.0 if c < 0.0 else 0.0
        t[T_GROUND] = 1.0 if ground else 0.0
        t[T_TIME] = 1.0
        t[T_OOB] = 1.0 if oob else 0.0
        t[T_HPROG] = s[C_PREV_H] - horizontal
        s[C_PREV_DZ] = dz
        s[C_PREV_H] = horizontal
        terminated[i] = reached or ground or oob
        success[i] = reached
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, tx, ty, tz, obs[i])


_score = BatchedKernel(_score)


class DiveTask(Task):
    """Descend from z0 ~ N(20, 3²) m to a hover-slow arrival in the zone around (0, 0, 1) m."""

    name = "dive"
    env_name = "Dive"
    summary = "descend from about 20 m and arrive slowly in the zone around (0, 0, 1) m (report §4.2)"
    Options = DiveOptions
    obs_dim = 16
    episode_s = 30.0
    term_names = TERMS
    feature_docs = {  # what each reward feature is, as docs/conventions.md shows it (generated)
        "altitude_progress": "d_z,prev − d_z (m), d_z = \\|z − z_t\\|",
        "completion": "1 on success",
        "horizontal_drift": "horizontal distance to the target, m",
        "angular_velocity": "‖ω‖, rad/s",
        "excessive_tilt": "cos(θ_max) − cos(tilt) when tilt > θ_max (`max_tilt_deg`, 60°)",
        "inverted": "1 if cos(tilt) < 0",
        "ground_collision": "1 if z < `ground_altitude_m`",
        "time": "1 every step",
        "out_of_bounds": "1 on leaving the arena",
        "horizontal_progress": "horizontal approach to the target this step, m",
    }
    failure_term = "ground_collision"
    failure_column = "crashed"
    state_columns = COLUMNS
    metric_names = ("reached", "time_to_target_s", "max_tilt_deg", "landing_speed_mps", "time_s", "crashed")
    variants = {
        # Report §4.2, Tables 4-5, exactly (leaving the arena ends the episode without a penalty).
        "report": {
            "altitude_progress": 1.5,
            "completion": 250.0,
            "horizontal_drift": -0.15,
            "angular_velocity": -0.01,
            "excessive_tilt": -10.0,
            "inverted": -150.0,
            "ground_collision": -150.0,
            "time": -0.1,
        },
    }
    # Our fix (docs/notebook/results.md): under the report's table a crash (-150) costs what surviving the
    # episode without landing costs (time and drift), so PPO settles on falling; a crash or
    # leaving the arena must cost clearly more. With that alone the pilot hovers high up, afraid
    # of the ground: 1.5 per metre of descent is too little pull, so progress pays 15 per metre.
    variants["default"] = {
        **variants["report"],
        "altitude_progress": 15.0,
        "ground_collision": -1000.0,
        "out_of_bounds": -1000.0,
    }

    # The dial's fast end (aggressiveness 1): every step until the arrival costs 3 (60 per second),
    # so that the time to target is what is minimised, and a crash costs 300, not 1000: a pilot
    # that cannot tell a heavy, weak vehicle from the nominal one keeps the braking margin the
    # weakest needs unless crashing it costs less than the time saved (docs/agility.md).
    fast_end = {"time": -3.0, "ground_collision": -300.0, "out_of_bounds": -300.0}

    def packed_config(self):
        return CONFIG.pack(self)

    @classmethod
    def coerce_options(cls, values):
        return {**values, "target": tuple(values["target"])} if "target" in values else values

    @property
    def episode_fields(self):
        return {"target": (3,)}

    @property
    def target(self) -> np.ndarray:
        return np.array(self.options.target, dtype=np.float64)

    def sample(self, rngs):
        o = self.options
        states = np.zeros((len(rngs), 13))
        for j, rng in enumerate(rngs):
            states[j, 0:2] = rng.uniform(-o.start_spread_m, o.start_spread_m, 2)
            states[j, 2] = rng.normal(o.start_altitude_mean_m, o.start_altitude_std_m)
        np.clip(states[:, 2], o.start_altitude_min_m, o.start_altitude_max_m, out=states[:, 2])
        states[:, 6] = 1.0
        target = np.tile(self.target, (len(rngs), 1))
        rows = np.zeros((len(rngs), len(COLUMNS)))
        rows[:, C_PREV_DZ] = np.abs(states[:, 2] - target[:, 2])
        rows[:, C_PREV_H] = np.linalg.norm(states[:, :2] - target[:, :2], axis=1)
        rows[:, C_TTT] = np.nan
        rows[:, C_LAND_SPEED] = np.nan
        return Reset(states, rows, {"target": target})

    def score_step(self, step, out):
        _score(
            step.states.shape[0], step.states, step.task_state, self.kernel_weights, self.config_array,
            step.episode["target"], step.dt, out.obs, out.reward, out.terms, out.terminated, out.success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, episode, obs, idx):
        _observe(len(idx), states, episode["target"], obs, idx)

    def scenery(self, data):
        o = self.options
        return [ZoneShape(tuple(data["target"]), o.zone_radius_m, o.zone_half_height_m, "success zone")]

    @cached_property  # the options are frozen: built once per task
    def presentation(self) -> Presentation:
        o = self.options
        tz = o.target[2]
        return Presentation(
            plots=(
                TimePlot(
                    "dive_altitude",
                    "dive: altitude",
                    "altitude z [m]",
                    (Line("altitude z", lambda ep: ep.states[:, 2]),),
                    (
                        Reference(f"target {tz:g} m", value=tz),
                        Reference(
                            f"success zone ±{o.zone_half_height_m:g} m",
                            low=tz - o.zone_half_height_m,
                            high=tz + o.zone_half_height_m,
                        ),
                    ),
                ),
                PathPlot("dive_trajectory", "dive: trajectory and target zone"),
                TimePlot(
                    "dive_speed_tilt",
                    "dive: speed and tilt",
                    "speed [m/s]",
                    (Line("speed", lambda ep: ep.speed),),
                    (),
                    "tilt [deg]",
                    (Line("tilt", lambda ep: ep.tilt_deg),),
                    (Reference(f"{o.max_tilt_deg:g}° tilt limit", value=o.max_tilt_deg),),
                ),
            ),  # fmt: skip
            camera=Camera(eye_offset=(-0.9, -0.9, 0.55), target_offset=(0.0, 0.0, -0.1), minimap="side"),
            summary={
                "time_to_target_s": "time to target [s]",
                "max_tilt_deg": "max tilt [deg]",
                "landing_speed_mps": "landing speed [m/s]",
            },
            key_metric=("time_to_target_s", "time to target {:.2f} s"),
            overlay=lambda ep, k: f"altitude {ep.states[k, 2]:5.1f} m  speed {ep.speed[k]:4.1f} m/s",
        )
