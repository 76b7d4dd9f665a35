"""Roll flip (report §4.1): one full roll about body x from 0° to 360°, holding 2 m altitude."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from agilequad.dynamics.rotations import quaternion_to_euler
from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Task
from agilequad.tasks.common import cos_tilt, norm3, uniform_hover_start, weighted_sum, wrap_angle, zyx_angles

TWO_PI = 2.0 * math.pi
TARGET_Z = 2.0

TERMS = (
    "progress",  # sqrt(clip(phi_cum / 360°, 0, 1)), paid every step (report)
    "progress_gain",  # increase of clip(phi_cum / 360°, 0, 1) this step, while 1 m <= z <= 3 m has held
    "altitude",  # 1 if |z - 2| < 0.25
    "flip",  # 1 once, on the step phi_cum first reaches 360°
    "flip_in_band",  # 1 once, on that step, if 1 m <= z <= 3 m has held (the report-style success)
    "position",  # |z - 2|, m
    "low_altitude",  # max(0, 1.5 - z), m: how far below 1.5 m
    "velocity",  # ||v||, m/s
    "angular_velocity",  # ||(q, r)||, rad/s
    "efficiency",  # Var(F), N^2
    "orientation",  # |pitch| + |yaw|, rad
    "crash",  # 1 on a crash, too-high or too-fast termination (or leaving 1-3 m with band_termination)
    "recovery_tilt",  # tilt (rad) while recovering after the roll (recover=True)
    "recovery_rate",  # ||omega|| (rad/s) while recovering after the roll (recover=True)
    "recovered",  # 1 on the step the recovery completes, if 1 m <= z <= 3 m throughout (recover=True)
    "safe_progress_gain",  # progress_gain scaled by clip((z_stop - 1 m) / 0.5 m, 0, 1)
    "low_stop_altitude",  # max(0, 1.5 - z_stop), m: how far below 1.5 m the drone would stop
    "hold_gain",  # increase of the longest level hold after the roll, as a fraction of 1 s (recover=True)
    "crash_before_flip",  # crash, before phi_cum reached 360°
    "crash_after_flip",  # crash, after phi_cum reached 360° (only possible with recover=True)
)
(T_PROGRESS, T_GAIN, T_ALT, T_FLIP, T_FLIP_OK) = range(5)
(T_POS, T_LOW, T_VEL, T_ANG, T_EFF, T_ORI, T_CRASH, T_RTILT, T_RRATE, T_RECOVERED) = range(5, 15)
(T_SAFE_GAIN, T_LOW_STOP, T_HOLD_GAIN, T_CRASH_BEFORE, T_CRASH_AFTER) = range(15, len(TERMS))

COLUMNS = (
    "phi_cum",  # cumulative unwrapped roll, rad
    "prev_roll",  # roll at the previous step, rad
    "flipped",  # 1 once phi_cum >= 360°
    "hold_steps",  # consecutive level steps after the roll
    "recovered",  # 1 once recovered
    "altitude_ok",  # 1 while 1 m <= z <= 3 m throughout
    "max_altitude_error_m",
    "max_abs_pitch_deg",
    "max_abs_yaw_deg",
    "flip_time_s",  # time phi_cum reached 360°, NaN before
    "time_s",
    "crashed",
    "report_flip_success",  # 1 if the roll reached 360° with 1 m <= z <= 3 m all the way
    "max_hold_steps",  # longest level hold after the roll so far
)
(C_PHI, C_PREV_ROLL, C_FLIPPED, C_HOLD, C_RECOVERED, C_ALT_OK) = range(6)
(C_MAX_ALT, C_MAX_PITCH, C_MAX_YAW, C_FLIP_TIME, C_TIME, C_CRASHED, C_FLIP_OK) = range(6, 13)
C_MAX_HOLD = 13

# Recovery after the roll (recover=True): level, slow and near 2 m for one second.
RECOVER_TILT = math.radians(10.0)
RECOVER_RATE = 1.0
RECOVER_ALT_BAND = 0.5
RECOVER_HOLD_S = 1.0

# Stopping altitude z_stop = z - v_z^2 / (2 a) while sinking: where the drone would come to rest
# braking at a = 1 g (half of what full thrust gives when upright, leaving time to turn upright).
STOP_DECEL = 9.81
SAFE_STOP_Z = 1.0  # progress pays nothing when z_stop is below this ...
SAFE_STOP_RAMP = 0.5  # ... and in full from SAFE_STOP_Z + SAFE_STOP_RAMP up
LOW_Z = 1.5  # low_altitude and low_stop_altitude count below this height


@nb.njit(cache=True)
def stopping_altitude(z, vz):
    """Height at which a drone at z sinking at -vz would stop, braking at STOP_DECEL."""
    if vz >= 0.0:
        return z
    return z - vz * vz / (2.0 * STOP_DECEL)


@nb.njit(cache=True)
def _observe_one(x, f, ts, out):
    roll, pitch, yaw = zyx_angles(x)
    for j in range(6):
        out[j] = x[j]
    out[6] = roll
    out[7] = pitch
    out[8] = yaw
    out[9] = x[10]
    out[10] = x[11]
    out[11] = x[12]
    for j in range(4):
        out[12 + j] = f[j]
    out[16] = ts[C_PHI]
    out[17] = ts[C_PHI] / TWO_PI


@nb.njit(cache=True)
def _observe(states, thrusts, ts, obs, idx):
    for i in idx:
        _observe_one(states[i], thrusts[i], ts[i], obs[i])


def _evaluate(states, thrusts, ts, weights, dt, recover, band_stop, obs, reward, terms, terminated, success):
    hold_needed = int(math.ceil(RECOVER_HOLD_S / dt - 1e-9))
    for i in nb.prange(states.shape[0]):
        x = states[i]
        s = ts[i]
        t = terms[i]
        roll, pitch, yaw = zyx_angles(x)
        gain_prev = min(1.0, max(0.0, s[C_PHI] / TWO_PI))
        s[C_PHI] += wrap_angle(roll - s[C_PREV_ROLL])
        s[C_PREV_ROLL] = roll
        s[C_TIME] += dt
        progress = min(1.0, max(0.0, s[C_PHI] / TWO_PI))
        z = x[2]
        alt_err = abs(z - TARGET_Z)
        speed = norm3(x[3], x[4], x[5])
        rates = norm3(x[10], x[11], x[12])
        tilt = math.acos(min(1.0, max(-1.0, cos_tilt(x))))

        just_flipped = s[C_FLIPPED] == 0.0 and s[C_PHI] >= TWO_PI
        if just_flipped:
            s[C_FLIPPED] = 1.0
            s[C_FLIP_TIME] = s[C_TIME]
        crashed = z < 0.5 or z > 5.0 or speed > 10.0
        if z < 1.0 or z > 3.0:
            s[C_ALT_OK] = 0.0
            crashed = crashed or band_stop  # success is out of reach: end the episode as a crash
        if just_flipped and s[C_ALT_OK] == 1.0 and not crashed:
            s[C_FLIP_OK] = 1.0
        s[C_MAX_ALT] = max(s[C_MAX_ALT], alt_err)
        s[C_MAX_PITCH] = max(s[C_MAX_PITCH], abs(math.degrees(pitch)))
        s[C_MAX_YAW] = max(s[C_MAX_YAW], abs(math.degrees(yaw)))

        just_recovered = False
        recovering = recover and s[C_FLIPPED] == 1.0 and s[C_RECOVERED] == 0.0
        hold_prev = s[C_MAX_HOLD]
        if recovering:
            if tilt < RECOVER_TILT and rates < RECOVER_RATE and alt_err < RECOVER_ALT_BAND:
                s[C_HOLD] += 1.0
            else:
                s[C_HOLD] = 0.0
            s[C_MAX_HOLD] = max(s[C_MAX_HOLD], min(s[C_HOLD], float(hold_needed)))
            if s[C_HOLD] >= hold_needed:
                s[C_RECOVERED] = 1.0
                just_recovered = True
        finished = s[C_FLIPPED] == 1.0 and (not recover or s[C_RECOVERED] == 1.0)
        if crashed:
            s[C_CRASHED] = 1.0
        terminated[i] = crashed or finished
        success[i] = finished and not crashed and s[C_ALT_OK] == 1.0

        mean_f = 0.25 * (thrusts[i, 0] + thrusts[i, 1] + thrusts[i, 2] + thrusts[i, 3])
        var_f = 0.0
        for j in range(4):
            var_f += 0.25 * (thrusts[i, j] - mean_f) ** 2
        t[T_PROGRESS] = math.sqrt(progress)
        t[T_GAIN] = (progress - gain_prev) * s[C_ALT_OK]
        t[T_ALT] = 1.0 if alt_err < 0.25 else 0.0
        t[T_FLIP] = 1.0 if just_flipped else 0.0
        t[T_FLIP_OK] = 1.0 if just_flipped and s[C_FLIP_OK] == 1.0 else 0.0
        t[T_POS] = alt_err
        t[T_LOW] = max(0.0, LOW_Z - z)
        z_stop = stopping_altitude(z, x[5])
        t[T_SAFE_GAIN] = t[T_GAIN] * min(1.0, max(0.0, (z_stop - SAFE_STOP_Z) / SAFE_STOP_RAMP))
        t[T_LOW_STOP] = max(0.0, LOW_Z - z_stop)
        t[T_HOLD_GAIN] = (s[C_MAX_HOLD] - hold_prev) / hold_needed * s[C_ALT_OK]
        t[T_VEL] = speed
        t[T_ANG] = math.sqrt(x[11] * x[11] + x[12] * x[12])
        t[T_EFF] = var_f
        t[T_ORI] = abs(pitch) + abs(yaw)
        t[T_CRASH] = 1.0 if crashed else 0.0
        t[T_CRASH_BEFORE] = t[T_CRASH] * (1.0 - s[C_FLIPPED])
        t[T_CRASH_AFTER] = t[T_CRASH] * s[C_FLIPPED]
        t[T_RTILT] = tilt if recovering and not just_recovered else 0.0
        t[T_RRATE] = rates if recovering and not just_recovered else 0.0
        t[T_RECOVERED] = 1.0 if just_recovered and s[C_ALT_OK] == 1.0 else 0.0
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, thrusts[i], s, obs[i])


_evaluate = BatchedKernel(_evaluate)


# Weights the "roll" and "default" variants share.
_SHARED_WEIGHTS = {
    "flip_in_band": 500.0,
    "position": -10.0,
    "velocity": -0.5,
    "angular_velocity": -2.0,
    "efficiency": -0.1,
    "orientation": -10.0,
    "crash": -1000.0,
    "recovery_tilt": -5.0,
    "recovery_rate": -10.0,
    "recovered": 500.0,
}


class FlipTask(Task):
    """Roll through 360° about body x; with ``recover=True``, then level out and hold 2 m."""

    name = "flip"
    obs_dim = 18
    max_episode_steps = 400
    term_names = TERMS
    state_columns = COLUMNS
    metric_names = (
        "flipped",
        "recovered",
        "max_altitude_error_m",
        "max_abs_pitch_deg",
        "max_abs_yaw_deg",
        "flip_time_s",
        "time_s",
        "crashed",
        "report_flip_success",
    )
    variants = {
        # Report §4.1, Tables 2-3, exactly.
        "report": {
            "progress": 100.0,
            "altitude": 5.0,
            "flip": 500.0,
            "position": -100.0,
            "velocity": -0.5,
            "angular_velocity": -2.0,
            "efficiency": -0.1,
            "orientation": -10.0,
        },
        # The first curriculum stage of the recovering flip, and the reward of the plain flip
        # (recover=False). Progress is paid once, as it is made, so hovering short of 360° earns
        # nothing; progress and the flip bonus count only while 1 m <= z <= 3 m has held (the
        # success test), so a roll that falls out of the band earns nothing; a crash costs more
        # than a flip earns; sinking below 1.5 m costs steeply.
        "roll": {**_SHARED_WEIGHTS, "progress_gain": 300.0, "low_altitude": -200.0},
        # Our fix for the recovering flip (docs/results.md), trained after "roll": a roll from
        # hover ends lower and sinking, too low to brake inside the band. Progress now pays only
        # while the stopping altitude z_stop (where the drone would come to rest braking at 1 g)
        # stays above 1 m, in full above 1.5 m, and the low-altitude cost is charged on z_stop:
        # a roll pays only if the drone climbed first. Each new step of the level hold after the
        # roll pays, so a hold that breaks still shows the way.
        "default": {**_SHARED_WEIGHTS, "safe_progress_gain": 300.0, "low_stop_altitude": -200.0, "hold_gain": 300.0},
    }

    def __init__(
        self,
        reward_variant="default",
        recover: bool = False,
        band_termination: bool | None = None,
        params=None,
        reward_weights=None,
    ) -> None:
        """``band_termination``: also end the episode (as a crash) when z leaves [1, 3] m, where
        success is no longer possible; defaults to ``recover``."""
        super().__init__(reward_variant, params, reward_weights)
        self.recover = bool(recover)
        self.band_termination = self.recover if band_termination is None else bool(band_termination)

    def sample_initial(self, rngs):
        states = uniform_hover_start(rngs, (0.0, 0.0, TARGET_Z))
        rows = np.zeros((len(rngs), len(COLUMNS)))
        roll = quaternion_to_euler(states[:, 6:10])[:, 0]
        rows[:, C_PHI] = roll
        rows[:, C_PREV_ROLL] = roll
        rows[:, C_ALT_OK] = 1.0
        rows[:, C_FLIP_TIME] = np.nan
        return states, rows

    def evaluate(self, prev_states, states, thrusts, task_state, dt, obs, reward, terms, terminated, success):
        _evaluate(
            states.shape[0], states, thrusts, task_state, self.weights, dt, self.recover, self.band_termination,
            obs, reward, terms, terminated, success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, obs, idx):
        _observe(states, thrusts, task_state, obs, idx)

    def config(self):
        return {**super().config(), "recover": self.recover, "band_termination": self.band_termination}
