"""Roll flip (report §4.1): one full roll about body x from 0° to 360°, holding 2 m altitude.

Variants: ``axis="pitch"`` flips about body y, ``direction=-1`` the other way round, ``turns=2``
twice. The turn angle phi_cum is counted per axis: about x, the unwrapped Z-Y-X roll (the
report's, and what the bundled roll pilots were trained on); about y, the unwrapped twist of the
attitude about body y (Z-Y-X pitch spans only ±90°). The observation's attitude triple follows
the axis too: Z-Y-X angles for a roll, Z-X-Y for a pitch flip, so that the angle that turns spans
(-180°, 180°] and the other two stay continuous through the flip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba as nb
import numpy as np

from agilequad.dynamics.rotations import euler_to_quaternion, quaternion_multiply, quaternion_to_euler
from agilequad.errors import OptionError
from agilequad.kernels import BatchedKernel
from agilequad.tasks.base import Reset, Task
from agilequad.tasks.common import (
    cos_tilt,
    norm3,
    uniform_hover_start,
    weighted_sum,
    wrap_angle,
    zxy_angles,
    zyx_angles,
)
from agilequad.tasks.layout import PackedConfig, slots
from agilequad.tasks.options import (
    TaskOptions,
    boolean,
    finite,
    fraction,
    one_of,
    option,
    optional_boolean,
    positive,
)
from agilequad.tasks.presentation import Camera, Line, MarkerShape, Presentation, Reference, TimePlot

TWO_PI = 2.0 * math.pi

TERMS = (
    "progress",  # sqrt(clip(phi_cum / 360°, 0, 1)), paid every step (report)
    "progress_gain",  # increase of clip(phi_cum / 360°, 0, 1) this step, while 1 m <= z <= 3 m has held
    "altitude",  # 1 if |z - 2| < 0.25
    "flip",  # 1 once, on the step phi_cum first reaches 360°
    "flip_in_band",  # 1 once, on that step, if 1 m <= z <= 3 m has held (the report-style success)
    "position",  # |z - 2|, m
    "low_altitude",  # max(0, 1.5 - z), m: how far below 1.5 m
    "velocity",  # ||v||, m/s
    "angular_velocity",  # ||(q, r)|| (roll axis) or ||(p, r)|| (pitch axis): rates off the flip axis, rad/s
    "efficiency",  # Var(F), N^2
    "orientation",  # |pitch| + |yaw| (roll axis), or the angle between body y and world y (pitch axis), rad
    "crash",  # 1 on a crash, too-high or too-fast termination (or leaving 1-3 m with band_termination)
    "recovery_tilt",  # tilt (rad) while recovering after the roll (recover=True)
    "recovery_rate",  # ||omega|| (rad/s) while recovering after the roll (recover=True)
    "recovered",  # 1 on the step the recovery completes, if 1 m <= z <= 3 m throughout (recover=True)
    "safe_progress_gain",  # progress_gain scaled by clip((z_stop - 1 m) / 0.5 m, 0, 1)
    "low_stop_altitude",  # max(0, 1.5 - z_stop), m: how far below 1.5 m the drone would stop
    "hold_gain",  # increase of the longest level hold after the roll, as a fraction of 1 s (recover=True)
    "crash_before_flip",  # crash, before phi_cum reached 360°
    "crash_after_flip",  # crash, after phi_cum reached 360° (only possible with recover=True)
    "turn_in_band",  # 1 on each step a further whole turn is completed, while 1 m <= z <= 3 m has held
    "recovery_rate_change",  # change of ||omega|| since the step before, from the step phi_cum reached 360° on
    "turning",  # 1 on every step that ends before phi_cum reached 360°: the time the turn takes, in steps
)
(T_PROGRESS, T_GAIN, T_ALT, T_FLIP, T_FLIP_OK) = slots(
    TERMS, "progress", "progress_gain", "altitude", "flip", "flip_in_band"
)
(T_POS, T_LOW, T_VEL, T_ANG, T_EFF, T_ORI, T_CRASH, T_RTILT, T_RRATE, T_RECOVERED) = slots(
    TERMS,
    "position",
    "low_altitude",
    "velocity",
    "angular_velocity",
    "efficiency",
    "orientation",
    "crash",
    "recovery_tilt",
    "recovery_rate",
    "recovered",
)
(T_SAFE_GAIN, T_LOW_STOP, T_HOLD_GAIN, T_CRASH_BEFORE, T_CRASH_AFTER, T_TURN_OK, T_RRATE_CHANGE, T_TURNING) = slots(
    TERMS,
    "safe_progress_gain",
    "low_stop_altitude",
    "hold_gain",
    "crash_before_flip",
    "crash_after_flip",
    "turn_in_band",
    "recovery_rate_change",
    "turning",
)

COLUMNS = (
    "phi_cum",  # cumulative unwrapped turn angle about the flip axis, rad (signed)
    "prev_roll",  # turn angle at the previous step, rad (Z-Y-X roll, or the twist about body y)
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
    "turns_done",  # whole turns completed in the flip's direction so far (at most `turns`)
    "rate_after_flip",  # ||omega|| at the last step once phi_cum has reached 360°, 0 before
    "turn_time_s",  # time phi_cum crossed 360°, linear in phi_cum within the step; NaN before
)
(C_PHI, C_PREV_ROLL, C_FLIPPED, C_HOLD, C_RECOVERED, C_ALT_OK) = slots(
    COLUMNS, "phi_cum", "prev_roll", "flipped", "hold_steps", "recovered", "altitude_ok"
)
(C_MAX_ALT, C_MAX_PITCH, C_MAX_YAW, C_FLIP_TIME, C_TIME, C_CRASHED, C_FLIP_OK) = slots(
    COLUMNS,
    "max_altitude_error_m",
    "max_abs_pitch_deg",
    "max_abs_yaw_deg",
    "flip_time_s",
    "time_s",
    "crashed",
    "report_flip_success",
)
C_MAX_HOLD, C_TURNS_DONE, C_RATE_AFTER, C_TURN_TIME = slots(
    COLUMNS, "max_hold_steps", "turns_done", "rate_after_flip", "turn_time_s"
)

# Packed config: the options as the kernels read them.
AXES = ("roll", "pitch")
CONFIG = PackedConfig(
    target_z="target_altitude_m",
    min_z="crash_altitude_m",
    max_z="ceiling_m",
    max_speed="max_speed_mps",
    band_lo="band_low_m",
    band_hi="band_high_m",
    bonus_band="altitude_bonus_band_m",
    recover="recover",
    band_stop=lambda task: task.band_termination,
    recover_tilt=lambda task: math.radians(task.options.recover_tilt_deg),
    recover_rate="recover_rate_radps",
    recover_alt_band="recover_altitude_band_m",
    recover_hold_s="recover_hold_s",
    stop_decel="stop_decel_mps2",
    safe_stop_z="safe_stop_altitude_m",
    safe_stop_ramp="safe_stop_ramp_m",
    low_z="low_altitude_m",
    axis=lambda task: AXES.index(task.options.axis),
    direction="direction",
    turns="turns",
    per_turn="progress_per_turn",
)
(K_TARGET_Z, K_MIN_Z, K_MAX_Z, K_MAX_SPEED, K_BAND_LO, K_BAND_HI, K_BONUS_BAND) = CONFIG.slots(
    "target_z", "min_z", "max_z", "max_speed", "band_lo", "band_hi", "bonus_band"
)
(K_RECOVER, K_BAND_STOP, K_RECOVER_TILT, K_RECOVER_RATE, K_RECOVER_ALT_BAND, K_RECOVER_HOLD_S) = CONFIG.slots(
    "recover", "band_stop", "recover_tilt", "recover_rate", "recover_alt_band", "recover_hold_s"
)
(K_STOP_DECEL, K_SAFE_STOP_Z, K_SAFE_STOP_RAMP, K_LOW_Z) = CONFIG.slots(
    "stop_decel", "safe_stop_z", "safe_stop_ramp", "low_z"
)
(K_AXIS, K_DIRECTION, K_TURNS, K_PER_TURN) = CONFIG.slots("axis", "direction", "turns", "per_turn")


@dataclass(frozen=True)
class FlipOptions(TaskOptions):
    """Options of the flip (``agilequad/Flip-v0``)."""

    recover: bool = option(
        False, "after the roll, also level out and hold near the target altitude for `recover_hold_s`", check=boolean
    )
    axis: str = option("roll", "flip about body x (`roll`) or body y (`pitch`)", check=one_of(*AXES))
    direction: int = option(
        1,
        "+1: positive rotation about the axis (a roll to the right; a pitch nose-down), -1: the other way",
        check=one_of(1, -1),
    )
    turns: int = option(1, "full turns to fly (1 or 2); success needs direction * phi_cum >= 360° x turns",
                        check=one_of(1, 2))  # fmt: skip
    progress_per_turn: bool = option(
        False,
        "progress features count turns (clip(phi_cum / 360°, 0, turns): each turn pays in full) instead of "
        "the fraction of the goal (clip(phi_cum / (360° x turns), 0, 1))",
        check=boolean,
    )
    band_termination: bool | None = option(
        None,
        "end the episode (as a crash) when z leaves the success band; None: same as `recover`",
        check=optional_boolean,
    )
    target_altitude_m: float = option(2.0, "altitude to hold", "m", positive)
    band_low_m: float = option(1.0, "success band, lower edge: z must stay above it throughout", "m", positive)
    band_high_m: float = option(3.0, "success band, upper edge", "m", positive)
    crash_altitude_m: float = option(0.5, "below this the drone has crashed", "m", positive)
    ceiling_m: float = option(5.0, "above this the episode ends (too high)", "m", positive)
    max_speed_mps: float = option(10.0, "above this speed the episode ends", "m/s", positive)
    altitude_bonus_band_m: float = option(
        0.25, "`altitude` feature: 1 while abs(z - target) is below this", "m", positive
    )
    recover_tilt_deg: float = option(10.0, "recovered: tilt below this ...", "deg", positive)
    recover_rate_radps: float = option(1.0, "... and body-rate norm below this ...", "rad/s", positive)
    recover_altitude_band_m: float = option(0.5, "... and abs(z - target) below this ...", "m", positive)
    recover_hold_s: float = option(1.0, "... held for this long", "s", positive)
    stop_decel_mps2: float = option(
        9.81, "braking used for the stopping altitude z_stop = z - v_z^2 / (2 a) while sinking", "m/s^2", positive
    )
    safe_stop_altitude_m: float = option(
        1.0, "`safe_progress_gain` pays nothing with z_stop below this ...", "m", finite
    )
    safe_stop_ramp_m: float = option(0.5, "... and in full from this much higher", "m", positive)
    low_altitude_m: float = option(1.5, "`low_altitude` and `low_stop_altitude` count below this height", "m", finite)
    start_rolled: float = option(
        0.0,
        "fraction of episodes that start part-way through the turn, to practise its end and the recovery: "
        "turned U(0.5, 1) x 360° x `turns` about the flip axis, turning on at U(4, 16) rad/s, z ~ U(1.5, 2.5) m, "
        "v_z ~ U(-2, 1) m/s, horizontal speed up to 1 m/s per axis; the others start from hover",
        check=fraction,
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.crash_altitude_m < self.band_low_m < self.target_altitude_m < self.band_high_m < self.ceiling_m:
            raise OptionError(
                "flip options need crash_altitude_m < band_low_m < target_altitude_m < band_high_m < ceiling_m, got "
                f"{self.crash_altitude_m} < {self.band_low_m} < {self.target_altitude_m} < {self.band_high_m} < {self.ceiling_m}"
            )


@nb.njit(cache=True)
def stopping_altitude(z, vz, decel):
    """Height at which a drone at z sinking at -vz would stop, braking at ``decel`` m/s^2."""
    if vz >= 0.0:
        return z
    return z - vz * vz / (2.0 * decel)


@nb.njit(cache=True, inline="always")
def turn_angle(x, axis):
    """The angle counted for the flip: Z-Y-X roll about x (axis 0), the twist about body y (axis 1)."""
    if axis == 0:
        w, qx, qy, qz = x[6], x[7], x[8], x[9]
        return math.atan2(2.0 * (w * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    return 2.0 * math.atan2(x[8], x[6])


@nb.njit(cache=True)
def _observe_one(x, f, ts, axis, out):
    if axis == 0:
        roll, pitch, yaw = zyx_angles(x)
    else:  # about body y the pitch is the angle that spans the turn
        roll, pitch, yaw = zxy_angles(x)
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


def _observe(states, thrusts, ts, axis, obs, idx):
    for k in nb.prange(idx.shape[0]):  # resets, and the sensed states under noise: threaded for large batches
        i = idx[k]
        _observe_one(states[i], thrusts[i], ts[i], axis, obs[i])


_observe = BatchedKernel(_observe)


@nb.njit(cache=True, inline="always")
def _turn_and_band(s, cfg, z, speed, sign, goal, band_stop, phi_prev, dt):
    """The turn's and the band's bookkeeping for one step: (the turn completed on this step, a
    crash, whole turns newly completed inside the band). ``phi_prev``: phi_cum before the step."""
    just_flipped = s[C_FLIPPED] == 0.0 and sign * s[C_PHI] >= goal
    if just_flipped:
        s[C_FLIPPED] = 1.0
        s[C_FLIP_TIME] = s[C_TIME]
        turned = sign * (s[C_PHI] - phi_prev)  # > 0: the step crossed the goal from below
        within = (goal - sign * phi_prev) / turned if turned > 0.0 else 1.0
        s[C_TURN_TIME] = s[C_TIME] - dt * (1.0 - min(1.0, max(0.0, within)))
    crashed = z < cfg[K_MIN_Z] or z > cfg[K_MAX_Z] or speed > cfg[K_MAX_SPEED]
    if z < cfg[K_BAND_LO] or z > cfg[K_BAND_HI]:
        s[C_ALT_OK] = 0.0
        crashed = crashed or band_stop  # success is out of reach: end the episode as a crash
    if just_flipped and s[C_ALT_OK] == 1.0 and not crashed:
        s[C_FLIP_OK] = 1.0
    turns_now = min(cfg[K_TURNS], math.floor(max(0.0, sign * s[C_PHI]) / TWO_PI + 1e-9))
    new_turns = turns_now - s[C_TURNS_DONE] if s[C_ALT_OK] == 1.0 and not crashed else 0.0
    s[C_TURNS_DONE] = max(s[C_TURNS_DONE], turns_now)
    return just_flipped, crashed, new_turns


@nb.njit(cache=True, inline="always")
def _off_axis(x, s, pitch, yaw, axis):
    """The attitude off the flip axis (rad), recording the largest pitch and yaw so far."""
    if axis == 0:
        s[C_MAX_PITCH] = max(s[C_MAX_PITCH], abs(math.degrees(pitch)))
        s[C_MAX_YAW] = max(s[C_MAX_YAW], abs(math.degrees(yaw)))
        return abs(pitch) + abs(yaw)
    # body y against world y: Z-Y-X roll and yaw jump by 180° as the pitch passes 90°
    off_axis = math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * (x[7] * x[7] + x[9] * x[9]))))
    s[C_MAX_PITCH] = max(s[C_MAX_PITCH], math.degrees(off_axis))
    s[C_MAX_YAW] = s[C_MAX_PITCH]
    return off_axis


@nb.njit(cache=True, inline="always")
def _hold_level(s, cfg, tilt, rates, alt_err, hold_needed):
    """One step of the level hold after the roll; True on the step the recovery completes."""
    if tilt < cfg[K_RECOVER_TILT] and rates < cfg[K_RECOVER_RATE] and alt_err < cfg[K_RECOVER_ALT_BAND]:
        s[C_HOLD] += 1.0
    else:
        s[C_HOLD] = 0.0
    s[C_MAX_HOLD] = max(s[C_MAX_HOLD], min(s[C_HOLD], float(hold_needed)))
    if s[C_HOLD] >= hold_needed:
        s[C_RECOVERED] = 1.0
        return True
    return False


@nb.njit(cache=True, inline="always")
def _thrust_variance(f):
    mean_f = 0.25 * (f[0] + f[1] + f[2] + f[3])
    var_f = 0.0
    for j in range(4):
        var_f += 0.25 * (f[j] - mean_f) ** 2
    return var_f


def _score(states, thrusts, ts, weights, cfg, dt, obs, reward, terms, terminated, success):
    hold_needed = int(math.ceil(cfg[K_RECOVER_HOLD_S] / dt - 1e-9))
    recover = cfg[K_RECOVER] != 0.0
    band_stop = cfg[K_BAND_STOP] != 0.0
    target_z = cfg[K_TARGET_Z]
    axis = int(cfg[K_AXIS])
    sign = cfg[K_DIRECTION]
    goal = TWO_PI * cfg[K_TURNS]
    unit = TWO_PI if cfg[K_PER_TURN] != 0.0 else goal  # what one unit of progress is
    cap = goal / unit
    for i in nb.prange(states.shape[0]):
        x = states[i]
        s = ts[i]
        t = terms[i]
        roll, pitch, yaw = zyx_angles(x)
        angle = turn_angle(x, axis)
        gain_prev = min(cap, max(0.0, sign * s[C_PHI] / unit))
        phi_prev = s[C_PHI]
        s[C_PHI] += wrap_angle(angle - s[C_PREV_ROLL])
        s[C_PREV_ROLL] = angle
        s[C_TIME] += dt
        progress = min(cap, max(0.0, sign * s[C_PHI] / unit))
        z = x[2]
        alt_err = abs(z - target_z)
        speed = norm3(x[3], x[4], x[5])
        rates = norm3(x[10], x[11], x[12])
        tilt = math.acos(min(1.0, max(-1.0, cos_tilt(x))))

        just_flipped, crashed, new_turns = _turn_and_band(s, cfg, z, speed, sign, goal, band_stop, phi_prev, dt)
        s[C_MAX_ALT] = max(s[C_MAX_ALT], alt_err)
        off_axis = _off_axis(x, s, pitch, yaw, axis)
        recovering = recover and s[C_FLIPPED] == 1.0 and s[C_RECOVERED] == 0.0
        hold_prev = s[C_MAX_HOLD]
        just_recovered = recovering and _hold_level(s, cfg, tilt, rates, alt_err, hold_needed)
        finished = s[C_FLIPPED] == 1.0 and (not recover or s[C_RECOVERED] == 1.0)
        if crashed:
            s[C_CRASHED] = 1.0
        terminated[i] = crashed or finished
        success[i] = finished and not crashed and s[C_ALT_OK] == 1.0

        var_f = _thrust_variance(thrusts[i])
        t[T_PROGRESS] = math.sqrt(progress)
        t[T_GAIN] = (progress - gain_prev) * s[C_ALT_OK]
        t[T_ALT] = 1.0 if alt_err < cfg[K_BONUS_BAND] else 0.0
        t[T_FLIP] = 1.0 if just_flipped else 0.0
        t[T_FLIP_OK] = 1.0 if just_flipped and s[C_FLIP_OK] == 1.0 else 0.0
        t[T_POS] = alt_err
        t[T_LOW] = max(0.0, cfg[K_LOW_Z] - z)
        z_stop = stopping_altitude(z, x[5], cfg[K_STOP_DECEL])
        t[T_SAFE_GAIN] = t[T_GAIN] * min(1.0, max(0.0, (z_stop - cfg[K_SAFE_STOP_Z]) / cfg[K_SAFE_STOP_RAMP]))
        t[T_LOW_STOP] = max(0.0, cfg[K_LOW_Z] - z_stop)
        t[T_HOLD_GAIN] = (s[C_MAX_HOLD] - hold_prev) / hold_needed * s[C_ALT_OK]
        t[T_VEL] = speed
        off = x[10] if axis == 1 else x[11]  # the body rate about the other horizontal axis
        t[T_ANG] = math.sqrt(off * off + x[12] * x[12])
        t[T_EFF] = var_f
        t[T_ORI] = off_axis
        t[T_CRASH] = 1.0 if crashed else 0.0
        t[T_CRASH_BEFORE] = t[T_CRASH] * (1.0 - s[C_FLIPPED])
        t[T_CRASH_AFTER] = t[T_CRASH] * s[C_FLIPPED]
        t[T_TURN_OK] = max(0.0, new_turns)
        t[T_RTILT] = tilt if recovering and not just_recovered else 0.0
        t[T_RRATE] = rates if recovering and not just_recovered else 0.0
        t[T_RECOVERED] = 1.0 if just_recovered and s[C_ALT_OK] == 1.0 else 0.0
        # Potential-based: summed over an episode it is the rate at its end, so a fast spin
        # that ends in a crash is charged as much as braking first would be, no more.
        rate_after = rates if s[C_FLIPPED] == 1.0 else 0.0
        t[T_RRATE_CHANGE] = rate_after - s[C_RATE_AFTER]
        s[C_RATE_AFTER] = rate_after
        t[T_TURNING] = 1.0 - s[C_FLIPPED]
        reward[i] = weighted_sum(t, weights)
        _observe_one(x, thrusts[i], s, axis, obs[i])


_score = BatchedKernel(_score)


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
    env_name = "Flip"
    summary = "one full roll about body x from hover, holding 2 m (report §4.1); recover=True also levels out"
    Options = FlipOptions
    obs_dim = 18
    episode_s = 20.0
    term_names = TERMS
    feature_docs = {  # what each reward feature is, as docs/conventions.md shows it (generated)
        "progress": "√clip(φ_cum / 360°, 0, 1)",
        "progress_gain": "increase of clip(φ_cum / 360°, 0, 1) this step, while the 1–3 m band has held",
        "altitude": "1 if \\|z − target\\| < `altitude_bonus_band_m`",
        "flip": "1 once, on the step φ_cum first reaches 360°",
        "flip_in_band": "as `flip`, if the band has held",
        "position": "\\|z − target\\|, m",
        "low_altitude": "max(0, `low_altitude_m` − z), m",
        "velocity": "‖v‖, m/s",
        "angular_velocity": "‖(q, r)‖ (roll axis) or ‖(p, r)‖ (pitch axis): the rates off the flip axis, rad/s",
        "efficiency": "variance of the four thrusts, N²",
        "orientation": (
            "\\|pitch\\| + \\|yaw\\| (roll axis), or the angle between body y and world y (pitch axis; "
            "Z-Y-X roll and yaw jump by 180° as the pitch passes 90°), rad"
        ),
        "crash": "1 on a crash termination",
        "recovery_tilt": "tilt (rad) while recovering",
        "recovery_rate": "‖ω‖ (rad/s) while recovering",
        "recovered": "1 on the step the recovery completes, if the band has held",
        "safe_progress_gain": (
            "`progress_gain` × clip((z_stop − `safe_stop_altitude_m`) / `safe_stop_ramp_m`, 0, 1), "
            "z_stop = z − v_z² / (2 `stop_decel_mps2`) while sinking, else z"
        ),
        "low_stop_altitude": "max(0, `low_altitude_m` − z_stop), m",
        "hold_gain": (
            "increase of the longest level hold after the roll, as a fraction of the hold time, while the band has held"
        ),
        "crash_before_flip": "`crash` split by whether φ_cum had reached 360°",
        "crash_after_flip": "`crash` split by whether φ_cum had reached 360°",
        "turn_in_band": (
            "1 on each step a further whole turn (360°) in the flip's direction is completed, while the"
            " 1–3 m band has held (weight 0 in every variant; for `turns=2`)"
        ),
        "recovery_rate_change": (
            "‖ω‖ − (‖ω‖ of the step before), rad/s, counting ‖ω‖ as 0 on the steps before φ_cum reached"
            " 360° (on the step it does: ‖ω‖); summed over an episode it is ‖ω‖ at its end: a "
            "potential-based charge for the spin after the roll (weight 0 in every variant)"
        ),
        "turning": (
            "1 on each step that ends before φ_cum reached 360° (× `turns`): the turn's time in steps "
            "(weight 0 in every variant; the dial's fast end)"
        ),
    }
    failure_term = "crash"
    failure_column = "crashed"
    state_columns = COLUMNS
    metric_names = (
        "flipped",
        "recovered",
        "max_altitude_error_m",
        "max_abs_pitch_deg",
        "max_abs_yaw_deg",
        "flip_time_s",
        "turn_time_s",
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
        # Our fix for the recovering flip (docs/notebook/results.md), trained after "roll": a roll from
        # hover ends lower and sinking, too low to brake inside the band. Progress now pays only
        # while the stopping altitude z_stop (where the drone would come to rest braking at 1 g)
        # stays above 1 m, in full above 1.5 m, and the low-altitude cost is charged on z_stop:
        # a roll pays only if the drone climbed first. Each new step of the level hold after the
        # roll pays, so a hold that breaks still shows the way.
        "default": {**_SHARED_WEIGHTS, "safe_progress_gain": 300.0, "low_stop_altitude": -200.0, "hold_gain": 300.0},
    }

    # The dial's fast end (aggressiveness 1): each step before the turn is complete costs 30, so
    # that the time to 360° is what is minimised; the recovery and its tests stay as they are.
    fast_end = {"turning": -30.0}

    def packed_config(self):
        return CONFIG.pack(self)

    @property
    def recover(self) -> bool:
        return self.options.recover

    @property
    def band_termination(self) -> bool:
        """End the episode when z leaves the success band (defaults to ``recover``)."""
        bt = self.options.band_termination
        return self.options.recover if bt is None else bt

    def sample(self, rngs):
        states = uniform_hover_start(rngs, (0.0, 0.0, self.options.target_altitude_m))
        rows = np.zeros((len(rngs), len(COLUMNS)))
        turned = self._start_rolled(rngs, states) if self.options.start_rolled > 0.0 else np.zeros(len(rngs))
        if self.options.axis == "roll":
            angle = quaternion_to_euler(states[:, 6:10])[:, 0]
        else:
            angle = 2.0 * np.arctan2(states[:, 8], states[:, 6])
        rows[:, C_PHI] = angle + TWO_PI * np.round((turned - angle) / TWO_PI)  # the angle, unwrapped to the turn
        rows[:, C_PREV_ROLL] = angle
        rows[:, C_TURNS_DONE] = np.floor(np.maximum(0.0, self.options.direction * rows[:, C_PHI]) / TWO_PI + 1e-9)
        rows[:, C_ALT_OK] = 1.0
        rows[:, C_FLIP_TIME] = rows[:, C_TURN_TIME] = np.nan
        return Reset(states, rows, {})

    def _start_rolled(self, rngs, states) -> np.ndarray:
        """Turn a `start_rolled` share of the hover starts part-way through the flip (in place); returns
        each drone's signed turn so far (0 for those left at hover). Drawn after the hover start, seven
        numbers per drone whether it is turned or not: a seed gives the same hover starts either way."""
        o = self.options
        axis = AXES.index(o.axis)  # body x or y: the Euler column, and the body-rate index 10 + axis
        u = np.array([rng.uniform(0.0, 1.0, 7) for rng in rngs]).reshape(len(rngs), 7)
        on = u[:, 0] < o.start_rolled
        turned = np.where(on, o.direction * TWO_PI * o.turns * (0.5 + 0.5 * u[:, 1]), 0.0)
        about = np.zeros((int(on.sum()), 3))
        about[:, axis] = turned[on]  # one rotation about the body axis, after the hover attitude
        states[on, 6:10] = quaternion_multiply(states[on, 6:10], euler_to_quaternion(about))
        states[on, 10 + axis] += o.direction * (4.0 + 12.0 * u[on, 2])
        states[on, 2] = 1.5 + u[on, 3]
        states[on, 5] = -2.0 + 3.0 * u[on, 4]
        states[on, 3:5] += -1.0 + 2.0 * u[on, 5:7]
        return turned

    def score_step(self, step, out):
        _score(
            step.states.shape[0], step.states, step.thrusts, step.task_state, self.kernel_weights, self.config_array, step.dt,
            out.obs, out.reward, out.terms, out.terminated, out.success,
        )  # fmt: skip

    def observe(self, states, thrusts, task_state, episode, obs, idx):
        _observe(len(idx), states, thrusts, task_state, int(self.config_array[K_AXIS]), obs, idx)

    def scenery(self, data):
        return [MarkerShape((0.0, 1.0, self.options.target_altitude_m), "target altitude", 0.02)]

    @cached_property  # the options are frozen: built once per task
    def presentation(self) -> Presentation:
        o = self.options
        target = 360 * o.turns * o.direction
        roll = o.axis == "roll"
        off_axis = {"max_abs_pitch_deg": "max |pitch| [deg]", "max_abs_yaw_deg": "max |yaw| [deg]"} if roll else {
            "max_abs_pitch_deg": "max tilt of body y off world y [deg]"}  # fmt: skip
        altitude_refs = [
            Reference(f"target {o.target_altitude_m:g} m", value=o.target_altitude_m),
            Reference(
                f"success band {o.band_low_m:g}-{o.band_high_m:g} m (must hold throughout)",
                low=o.band_low_m,
                high=o.band_high_m,
            ),  # fmt: skip
        ]
        if o.recover:
            band = o.recover_altitude_band_m
            altitude_refs.append(Reference(f"recovery: within ±{band:g} m of target",
                                           low=o.target_altitude_m - band, high=o.target_altitude_m + band))  # fmt: skip
        return Presentation(
            plots=(
                TimePlot(
                    "flip_attitude",
                    "flip: attitude (Z-Y-X angles, roll unwrapped)"
                    if roll
                    else "flip: pitch turn (twist about body y, unwrapped)",
                    "angle [deg]",
                    (
                        Line("roll (cumulative)", lambda ep: np.degrees(ep.column("phi_cum"))),
                        Line("pitch", lambda ep: np.degrees(quaternion_to_euler(ep.states[:, 6:10])[:, 1])),
                        Line("yaw", lambda ep: np.degrees(quaternion_to_euler(ep.states[:, 6:10])[:, 2])),
                    )
                    if roll
                    else (Line("pitch turn (cumulative)", lambda ep: np.degrees(ep.column("phi_cum"))),),
                    (Reference(f"{target}° target", value=float(target)),),
                ),
                TimePlot(
                    "flip_altitude",
                    "flip: altitude",
                    "altitude z [m]",
                    (Line("altitude z", lambda ep: ep.states[:, 2]),),
                    tuple(altitude_refs),
                ),
            ),  # fmt: skip
            # beside the flip axis: the flip is seen face-on
            camera=Camera(eye_offset=(0.0, -1.1, 0.25) if roll else (1.1, 0.0, 0.25)),
            summary={
                "report_flip_success": "report-style flip success",
                "max_altitude_error_m": "max altitude error [m]",
                **off_axis,
                "flip_time_s": "flip time [s]",
                "turn_time_s": "time 360° was crossed [s]",
            },
            key_metric=("flip_time_s", "flip time {:.2f} s"),
            overlay=lambda ep, k: _overlay(ep, k, o.axis, target),
            also_evaluate={f"evaluation_with_recover_{str(not o.recover).lower()}": {"recover": not o.recover}},
        )


def _overlay(ep, k: int, axis: str = "roll", target: int = 360) -> str:
    text = f"{axis} {math.degrees(ep.column('phi_cum')[k]):6.0f} / {target} deg"
    return text + ("  recovered" if ep.column("recovered")[k] == 1.0 else "")
