"""Track: follow a time-parameterised reference, the standard test of a low-level flight policy.

Each episode draws its reference: a figure-eight, a Lissajous curve (frequency ratios 1-3 per
axis, random phases) or a random smooth polynomial (a quartic from rest at the centre through a
random point of a box to another, at rest), with speed as an option (the mean speed along the
reference). The drone starts on the
reference, moving with it (slightly perturbed), and is observed against the next few reference
points. Success: no crash and an RMS position error over the whole episode below
``tolerance_rms_m``.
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
from agilequad.tasks.common import norm3, thrust_change, weighted_sum
from agilequad.tasks.layout import PackedConfig, slots
from agilequad.tasks.options import TaskOptions, option, positive
from agilequad.tasks.presentation import Camera, Line, PathPlot, Presentation, Reference, TimePlot

TRAJECTORIES = ("figure8", "lissajous", "polynomial", "random")
PREVIEW_S = (0.0, 0.25, 0.5, 1.0)
"""Times ahead (s) of the reference points in the observation."""
PREVIEW = np.array(PREVIEW_S)

TERMS = (
    "alive",  # 1 every step the drone has not crashed
    "position_error",  # ||reference - position||, m
    "velocity_error",  # ||reference velocity - velocity||, m/s
    "angular_velocity",  # ||omega||, rad/s
    "in_tolerance",  # 1 while within tolerance_m of the reference
    "crash",  # 1 on hitting the ground or falling max_error_m behind
    "thrust_change",  # ||F - F_prev||, N (0 on the first step)
)
T_ALIVE, T_POS, T_VEL, T_ANG, T_IN_TOL, T_CRASH, T_DTHRUST = slots(
    TERMS, "alive", "position_error", "velocity_error", "angular_velocity", "in_tolerance", "crash", "thrust_change"
)

COLUMNS = (
    "time_s",
    "error_m",  # current distance to the reference point
    "sum_sq_error",  # sum over steps of error^2, m^2
    "rms_error_m",  # RMS of the error over the steps so far
    "max_error_m",
    "crashed",
    "prev_thrust_0",  # the thrusts of the step before, N (NaN before the first step)
    "prev_thrust_1",
    "prev_thrust_2",
    "prev_thrust_3",
)
C_TIME, C_ERR, C_SUMSQ, C_RMS, C_MAX, C_CRASHED, C_PREV_F = slots(
    COLUMNS, "time_s", "error_m", "sum_sq_error", "rms_error_m", "max_error_m", "crashed", "prev_thrust_0"
)

# The reference of one drone (episode data ``reference``, 20 values): its kind, then
# Lissajous: centre (3), amplitudes (3), frequency multiples (3), phases (3), omega;
# polynomial: start (3), per axis the coefficients of tau, ..., tau^5 (15), and the rate of tau
# (1/s): tau = min(1, rate t).
R_KIND, R_CENTRE, R_AMP, R_FREQ, R_PHASE, R_OMEGA = 0, 1, 4, 7, 10, 13
R_COEF, R_RATE = 4, 19
N_REF = 20
KIND_LISSAJOUS, KIND_POLYNOMIAL = 0.0, 1.0

CONFIG = PackedConfig(
    tol="tolerance_m",
    tol_rms="tolerance_rms_m",
    ground_z="ground_altitude_m",
    max_err="max_error_m",
    duration=lambda task: task.episode_s,
)
K_TOL, K_TOL_RMS, K_GROUND_Z, K_MAX_ERR, K_DURATION = CONFIG.slots("tol", "tol_rms", "ground_z", "max_err", "duration")


@dataclass(frozen=True)
class TrackOptions(TaskOptions):
    """Options of the track (``agilequad/Track-v0``)."""

    trajectory: str = option(
        "random",
        "the reference: `figure8`, `lissajous`, `polynomial`, or `random` (one of the three per episode)",
        check=lambda v: None if v in TRAJECTORIES else f"must be one of {', '.join(TRAJECTORIES)}",
    )
    speed_mps: float = option(1.0, "mean speed along the reference", "m/s", positive)
    speed_spread_mps: float = option(
        0.0, "each episode's speed ~ U(speed - spread, speed + spread)", "m/s",
        lambda v: None if v >= 0.0 else "must be zero or more",
    )  # fmt: skip
    size_m: float = option(1.5, "half-width of the figure-eight and the Lissajous curves, and of the polynomial's box", "m",
                           positive)  # fmt: skip
    height_m: float = option(2.0, "the reference's centre height", "m", positive)
    tolerance_m: float = option(0.1, "`in_tolerance` pays while this near the reference", "m", positive)
    tolerance_rms_m: float = option(0.15, "success: the episode's RMS position error below this", "m", positive)
    ground_altitude_m: float = option(0.1, "below this the drone has hit the ground (a crash)", "m", positive)
    max_error_m: float = option(2.0, "this far from the reference the episode ends as a crash", "m", positive)
    start_error_m: float = option(0.05, "the start is on the reference, moved up to this per axis", "m", positive)


@nb.njit(cache=True, inline="always")
def _reference_at(r, t, duration, k):
    """Component k of the reference's position and velocity at time t."""
    if r[R_KIND] == KIND_LISSAJOUS:
        w = r[R_OMEGA] * r[R_FREQ + k]
        arg = w * t + r[R_PHASE + k]
        return r[R_CENTRE + k] + r[R_AMP + k] * math.sin(arg), r[R_AMP + k] * w * math.cos(arg)
    rate = r[R_RATE]
    tau = min(1.0, rate * t)
    p, dp = r[R_CENTRE + k], 0.0
    for j in range(5):
        c = r[R_COEF + 5 * k + j]
        p += c * tau ** (j + 1)
        dp += (j + 1) * c * tau**j * rate
    return p, (dp if tau < 1.0 else 0.0)


@nb.njit(cache=True)
def _observe_one(x, r, t, duration, preview, out):
    for j in range(13):
        out[j] = x[j]
    for m in range(preview.shape[0]):
        for k in range(3):
            out[13 + 3 * m + k] = _reference_at(r, t + preview[m], duration, k)[0] - x[k]
    base = 13 + 3 * preview.shape[0]
    for k in range(3):
        out[base + k] = _reference_at(r, t, duration, k)[1]


def _observe(states, refs, ts, duration, preview, obs, idx):
    for k in nb.prange(idx.shape[0]):  # resets, and the sensed states under noise: threaded for large batches
        i = idx[k]
        _observe_one(states[i], refs[i], ts[i, C_TIME], duration, preview, obs[i])


_observe = BatchedKernel(_observe)


def _score(states, thrusts, ts, weights, cfg, refs, preview, dt, obs, reward, terms, terminated, success):
    duration = cfg[K_DURATION]
    for i in nb.prange(states.shape[0]):
        x = states[i]
        s = ts[i]
        t = terms[i]
        r = refs[i]
        s[C_TIME] += dt
        ex, vx = _reference_at(r, s[C_TIME], duration, 0)
        ey, vy = _reference_at(r, s[C_TIME], duration, 1)
        ez, vz = _reference_at(r, s[C_TIME], duration, 2)
        err = norm3(ex - x[0], ey - x[1], ez - x[2])
        steps = round(s[C_TIME] / dt)
        s[C_ERR] = err
        s[C_SUMSQ] += err * err
        s[C_RMS] = math.sqrt(s[C_SUMSQ] / steps)
        s[C_MAX] = max(s[C_MAX], err)
        crashed = x[2] < cfg[K_GROUND_Z] or err > cfg[K_MAX_ERR]
        if crashed:
            s[C_CRASHED] = 1.0
        t[T_ALIVE] = 0.0 if crashed else 1.0
        t[T_POS] = err
        t[T_VEL] = norm3(vx - x[3], vy - x[4], vz - x[5])
        t[T_ANG] = norm3(x[10], x[11], x[12])
        t[T_IN_TOL] = 1.0 if err < cfg[K_TOL] else 0.0
        t[T_CRASH] = 1.0 if crashed else 0.0
        t[T_DTHRUST] = thrust_change(s, C_PREV_F, thrusts[i])
        terminated[i] = crashed
        finished = s[C_TIME] >= duration - 0.5 * dt
        success[i] = (not crashed) and finished and s[C_RMS] < cfg[K_TOL_RMS]
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, r, s[C_TIME], duration, preview, obs[i])


_score = BatchedKernel(_score)


@nb.njit(cache=True)
def _references_at(refs, t, duration, p, v):
    for i in range(refs.shape[0]):
        for k in range(3):
            p[i, k], v[i, k] = _reference_at(refs[i], t, duration, k)


def references_at(refs: np.ndarray, t: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (M, 3) of the references ``refs`` (M, 16) at time ``t``."""
    p, v = np.empty((len(refs), 3)), np.empty((len(refs), 3))
    _references_at(np.ascontiguousarray(refs, np.float64), float(t), float(duration), p, v)
    return p, v


def _lissajous(u: np.ndarray, figure8: np.ndarray, speeds: np.ndarray, o: TrackOptions) -> np.ndarray:
    """References (M, 16): a figure-eight where ``figure8``, else a random Lissajous curve."""
    m = len(u)
    r = np.zeros((m, N_REF))
    r[:, R_KIND] = KIND_LISSAJOUS
    r[:, R_CENTRE + 2] = o.height_m
    r[:, R_AMP : R_AMP + 3] = o.size_m * np.c_[np.ones(m), np.ones(m), np.full(m, 1.0 / 3.0)]
    r[:, R_FREQ : R_FREQ + 3] = 1.0 + np.floor(3.0 * u[:, 0:3])  # 1, 2 or 3 per axis
    r[:, R_PHASE : R_PHASE + 3] = 2.0 * math.pi * u[:, 3:6]
    eight = figure8
    r[eight, R_AMP : R_AMP + 3] = o.size_m * np.array([1.0, 0.5, 0.0])
    r[eight, R_FREQ : R_FREQ + 3] = [1.0, 2.0, 1.0]
    r[eight, R_PHASE : R_PHASE + 3] = 0.0
    # omega: the mean speed over one period of the slowest axis is the episode's speed
    phase = np.linspace(0.0, 2.0 * math.pi, 257)[:-1]
    for i in range(m):
        v = (
            r[i, R_AMP : R_AMP + 3, None]
            * r[i, R_FREQ : R_FREQ + 3, None]
            * np.cos(r[i, R_FREQ : R_FREQ + 3, None] * phase + r[i, R_PHASE : R_PHASE + 3, None])
        )
        r[i, R_OMEGA] = speeds[i] / np.linalg.norm(v, axis=0).mean()
    return r


def _polynomial(points: np.ndarray, speeds: np.ndarray) -> np.ndarray:
    """References (M, 20): per axis the quartic in tau from the first of ``points`` (M, 3, 3) at
    rest through the second at tau = 1/2 to the third at rest, flown at the episode's mean speed
    (tau's rate is speed / the curve's length; the tau^5 coefficients are 0). Its peak speed is
    about 1.7 times the mean (a quintic also starting with no acceleration: 2 times)."""
    m = len(points)
    A = np.array([
        [1.0, 0.0, 0.0, 0.0, 0.0],  # p(0)
        [0.0, 1.0, 0.0, 0.0, 0.0],  # p'(0) = 0
        [0.5**k for k in range(5)],  # p(1/2)
        [1.0] * 5,  # p(1)
        [0.0, 1.0, 2.0, 3.0, 4.0],  # p'(1) = 0
    ])  # fmt: skip
    rhs = np.zeros((m, 5, 3))
    rhs[:, 0], rhs[:, 2], rhs[:, 3] = points[:, 0], points[:, 1], points[:, 2]
    coef = np.zeros((m, 6, 3))
    coef[:, :5] = np.linalg.solve(A, rhs)
    fine = np.linspace(0.0, 1.0, 401)
    path = np.einsum("tk,mkd->mtd", np.vander(fine, 6, increasing=True), coef)
    length = np.linalg.norm(np.diff(path, axis=1), axis=2).sum(axis=1)
    r = np.zeros((m, N_REF))
    r[:, R_KIND] = KIND_POLYNOMIAL
    r[:, R_CENTRE : R_CENTRE + 3] = coef[:, 0, :]
    r[:, R_COEF : R_COEF + 15] = coef[:, 1:, :].transpose(0, 2, 1).reshape(m, 15)
    r[:, R_RATE] = speeds / np.maximum(length, 1e-9)
    return r


class TrackTask(Task):
    """Follow a figure-eight, a Lissajous curve or a random smooth polynomial."""

    name = "track"
    env_name = "Track"
    summary = "follow a figure-eight, Lissajous or random polynomial reference; RMS error over 10 s below 0.15 m"
    Options = TrackOptions
    episode_s = 10.0
    term_names = TERMS
    feature_docs = {
        "alive": "1 every step without a crash",
        "position_error": "distance to the reference point, m",
        "velocity_error": "‖v_ref − v‖, m/s",
        "angular_velocity": "‖ω‖, rad/s",
        "in_tolerance": "1 while within `tolerance_m` of the reference",
        "crash": "1 on a crash (the ground, or `max_error_m` from the reference)",
        "thrust_change": "‖F − F_prev‖ over the four applied thrusts, N (0 on an episode's first step)",
    }
    failure_term = "crash"
    failure_column = "crashed"
    state_columns = COLUMNS
    metric_names = ("rms_error_m", "max_error_m", "time_s", "crashed")
    variants = {
        # Staying alive pays more than the error costs within max_error_m, so crashing never pays.
        "default": {
            "alive": 2.0,
            "position_error": -2.0,
            "velocity_error": -0.3,
            "angular_velocity": -0.05,
            "in_tolerance": 1.0,
            "crash": -200.0,
            "thrust_change": 0.0,
        },
    }

    @property
    def obs_dim(self) -> int:
        return 13 + 3 * len(PREVIEW_S) + 3

    @property
    def episode_fields(self):
        return {"reference": (N_REF,)}

    def packed_config(self):
        return CONFIG.pack(self)

    def sample(self, rngs):
        o = self.options
        m = len(rngs)
        u = np.array([rng.random(16) for rng in rngs]).reshape(m, 16)  # U[0, 1): one draw per drone
        kind = {"figure8": 0, "lissajous": 1, "polynomial": 2}.get(o.trajectory)
        kinds = np.floor(3.0 * u[:, 6]).astype(int) if kind is None else np.full(m, kind)
        speeds = o.speed_mps + o.speed_spread_mps * (2.0 * u[:, 13] - 1.0)
        if (speeds <= 0).any():
            raise ValueError("track: speed_mps - speed_spread_mps must stay above 0")
        refs = _lissajous(u, kinds == 0, speeds, o)
        poly = kinds == 2
        if poly.any():
            box = np.array([o.size_m, o.size_m, o.size_m / 3.0])
            corners = np.array([rng.random((2, 3)) for rng, p in zip(rngs, poly) if p]).reshape(-1, 2, 3)
            points = np.zeros((poly.sum(), 3, 3))
            points[:, 1:] = box * (2.0 * corners - 1.0)
            points[:, :, 2] += o.height_m
            points[:, 0, 2] = o.height_m
            refs[poly] = _polynomial(points, speeds[poly])
        states = np.zeros((m, 13))
        rows = np.zeros((m, len(COLUMNS)))
        p, v = references_at(refs, 0.0, self.episode_s)
        states[:, 0:3] = p + o.start_error_m * (2.0 * u[:, 7:10] - 1.0)
        states[:, 3:6] = v
        angles = np.c_[math.radians(3.0) * (2.0 * u[:, 10:12] - 1.0), math.pi * (2.0 * u[:, 12] - 1.0)]
        states[:, 6:10] = euler_to_quaternion(angles)
        rows[:, C_ERR] = np.linalg.norm(states[:, :3] - p, axis=1)
        rows[:, C_PREV_F : C_PREV_F + 4] = np.nan
        return Reset(states, rows, {"reference": refs})

    def score_step(self, step, out):
        _score(
            step.states.shape[0], step.states, step.thrusts, step.task_state, self.kernel_weights, self.config_array,
            step.episode["reference"], PREVIEW, step.dt, out.obs, out.reward, out.terms, out.terminated,
            out.success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, episode, obs, idx):
        _observe(len(idx), states, episode["reference"], task_state, self.episode_s, PREVIEW, obs, idx)

    def scenery(self, data):
        return []

    @cached_property
    def presentation(self) -> Presentation:
        o = self.options

        def error(ep):
            return ep.column("error_m")

        return Presentation(
            plots=(
                TimePlot(
                    "track_error",
                    "track: distance to the reference",
                    "error [m]",
                    (Line("position error", error), Line("RMS so far", lambda ep: ep.column("rms_error_m"))),
                    (Reference(f"RMS tolerance {o.tolerance_rms_m:g} m", value=o.tolerance_rms_m),),
                ),
                PathPlot("track_trajectory", "track: the flown path"),
            ),
            camera=Camera(eye_offset=(0.0, -1.4, 0.5)),
            summary={
                "rms_error_m": "RMS position error [m]",
                "max_error_m": "max position error [m]",
            },
            key_metric=("rms_error_m", "RMS error {:.3f} m"),
            overlay=lambda ep, k: f"error {ep.column('error_m')[k]:5.2f} m  RMS {ep.column('rms_error_m')[k]:5.3f} m",
        )
