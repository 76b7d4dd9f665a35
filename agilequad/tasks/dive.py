"""Dive (report §4.2): from about 20 m down to a landing zone at (0, 0, 1) m."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Task
from agilequad.tasks.common import cos_tilt, norm3, weighted_sum

TARGET = np.array([0.0, 0.0, 1.0])
MAX_TILT = math.radians(60.0)
ARENA_RADIUS_M = 20.0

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
(T_PROG, T_DONE, T_DRIFT, T_ANG, T_TILT, T_INV, T_GROUND, T_TIME, T_OOB, T_HPROG) = range(len(TERMS))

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
C_PREV_DZ, C_TIME, C_TTT, C_MAX_TILT, C_LAND_SPEED, C_REACHED, C_CRASHED, C_PREV_H = range(len(COLUMNS))


@nb.njit(cache=True)
def _observe_one(x, tx, ty, tz, out):
    for j in range(13):
        out[j] = x[j]
    out[13] = tx - x[0]
    out[14] = ty - x[1]
    out[15] = tz - x[2]


@nb.njit(cache=True)
def _observe(states, target, obs, idx):
    for i in idx:
        _observe_one(states[i], target[0], target[1], target[2], obs[i])


def _evaluate(states, ts, weights, target, dt, obs, reward, terms, terminated, success):
    cos_max = math.cos(MAX_TILT)
    tx, ty, tz = target[0], target[1], target[2]
    for i in nb.prange(states.shape[0]):
        x = states[i]
        s = ts[i]
        t = terms[i]
        s[C_TIME] += dt
        dz = abs(x[2] - tz)
        horizontal = math.sqrt((x[0] - tx) ** 2 + (x[1] - ty) ** 2)
        c = cos_tilt(x)
        tilt = math.acos(min(1.0, max(-1.0, c)))
        s[C_MAX_TILT] = max(s[C_MAX_TILT], math.degrees(tilt))
        reached = dz < 0.5 and horizontal < 1.5 and abs(x[5]) < 1.0
        ground = x[2] < 0.5
        oob = horizontal > ARENA_RADIUS_M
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
        t[T_TILT] = (cos_max - c) if tilt > MAX_TILT else 0.0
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


_evaluate = BatchedKernel(_evaluate)


class DiveTask(Task):
    """Descend from z0 ~ N(20, 3²) m to a hover-slow arrival in the zone around (0, 0, 1) m."""

    name = "dive"
    obs_dim = 16
    max_episode_steps = 600
    term_names = TERMS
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
    # Our fix (docs/results.md): under the report's table a crash (-150) costs what surviving the
    # episode without landing costs (time and drift), so PPO settles on falling; a crash or
    # leaving the arena must cost clearly more. With that alone the pilot hovers high up, afraid
    # of the ground: 1.5 per metre of descent is too little pull, so progress pays 15 per metre.
    variants["default"] = {
        **variants["report"],
        "altitude_progress": 15.0,
        "ground_collision": -1000.0,
        "out_of_bounds": -1000.0,
    }

    def __init__(self, reward_variant: str = "default", params=None, reward_weights=None) -> None:
        super().__init__(reward_variant, params, reward_weights)
        self.target = TARGET.copy()

    def sample_initial(self, rngs):
        states = np.zeros((len(rngs), 13))
        for j, rng in enumerate(rngs):
            states[j, 0:2] = rng.uniform(-1.0, 1.0, 2)
            states[j, 2] = rng.normal(20.0, 3.0)
        np.clip(states[:, 2], 10.0, 30.0, out=states[:, 2])
        states[:, 6] = 1.0
        rows = np.zeros((len(rngs), len(COLUMNS)))
        rows[:, C_PREV_DZ] = np.abs(states[:, 2] - self.target[2])
        rows[:, C_PREV_H] = np.linalg.norm(states[:, :2] - self.target[:2], axis=1)
        rows[:, C_TTT] = np.nan
        rows[:, C_LAND_SPEED] = np.nan
        return states, rows

    def evaluate(self, prev_states, states, thrusts, task_state, dt, obs, reward, terms, terminated, success):
        _evaluate(
            states.shape[0], states, task_state, self.weights, self.target, dt, obs, reward, terms, terminated, success
        )

    def observe(self, states, thrusts, task_state, obs, idx):
        _observe(states, self.target, obs, idx)
