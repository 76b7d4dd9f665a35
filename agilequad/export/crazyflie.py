"""``agilequad export --format crazyflie``: a hover pilot as a Crazyflie firmware out-of-tree
controller, one C99 file (docs/deployment.md).

The file holds the pilot's network (the C header of ``--format c``) and the glue the firmware
calls, ``controllerOutOfTreeInit``, ``controllerOutOfTreeTest`` and ``controllerOutOfTree``
(src/modules/interface/controller/controller.h of bitcraze/crazyflie-firmware):

- at the pilot's control rate (the firmware's main loop runs at 1000 Hz; the pilot's rate must
  divide it), it builds the hover observation of docs/conventions.md from the state estimate
  (``state_t``: position m, velocity m/s, attitude quaternion, all in the firmware's world frame,
  x forward, y left, z up, as ours) and the gyro (``sensorData_t``, deg/s, body frame as ours),
  and the commander's ``setpoint_t`` position: the state, setpoint - position, the error integral
  (the task's rule), the action and observation histories;
- it runs the network and turns its output into the firmware's per-motor commands, ``control_t``
  in ``controlModeForce``. Those ``normalizedForces`` are PWM ratios in [0, 1] (the power
  distribution multiplies them by 65535). A ``command`` pilot's output is that ratio already. A
  ``thrust`` pilot's newtons go through the airframe's thrust curve inverted, so it must have
  been trained on the Crazyflie (``vehicle: crazyflie``). A ``ctbr`` pilot's collective thrust
  and body rates go through the rate loop it was trained with (the steps of
  agilequad/dynamics/rate_control.py, on the gyro, at its rate: 500 Hz, every second tick of the
  main loop), whose four thrusts then go through the curve; it too must be the Crazyflie's;
- our motor order (FR, RL, FL, RR) becomes the firmware's M1 (front right), M2 (rear right), M3
  (rear left) and M4 (front left);
- between the pilot's steps the commands are held (a ctbr pilot's command is, and the rate loop
  runs on it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from agilequad.dynamics.vehicles import airframe
from agilequad.errors import UserError
from agilequad.evaluation.pilot import Pilot

FIRMWARE_ORDER = (0, 3, 1, 2)
"""The firmware's M1..M4 (FR, RR, RL, FL) as indices of our motor order (FR, RL, FL, RR)."""
MAIN_LOOP_HZ = 1000


def _number(x: float) -> str:
    return f"{float(x)!r}f"


def crazyflie_source(pilot: Pilot, header: bytes) -> bytes:
    """The out-of-tree controller (one C99 file) for ``pilot``, around its C ``header``."""
    text = header.decode()
    text = text.replace("/* agilequad pilot, exported by `agilequad export --format c` (C99).",
                        "/* agilequad pilot as a Crazyflie out-of-tree controller: `agilequad export --format crazyflie` (C99).", 1)  # fmt: skip
    return (text + _glue(_layout(pilot))).encode()


@dataclass(frozen=True)
class _Layout:
    """What the glue needs of a pilot: its action mode and rates, its observation's widths, and
    in the ctbr mode the on-board rate loop it was trained with (that loop runs in the glue)."""

    kw: dict[str, Any]
    mode: str
    rate: float
    integral: bool
    task_dim: int
    k_actions: int
    k_past: int
    control: tuple[float, ...] = ()  # the rate loop's row (agilequad.dynamics.rate_control), ctbr only
    high: tuple[float, ...] = ()  # the ctbr command's upper bounds: collective N, then rates rad/s
    loop_hz: float = 0.0


def _divides_main_loop(hz: float, what: str) -> float:
    """``hz``, after refusing, in one line, a rate that does not divide the firmware's main loop."""
    if abs(MAIN_LOOP_HZ / hz - round(MAIN_LOOP_HZ / hz)) > 1e-6:
        raise UserError(f"the pilot's {what} {hz:g} Hz must divide the firmware's {MAIN_LOOP_HZ} Hz main loop")
    return hz


def _layout(pilot: Pilot) -> _Layout:
    """``pilot``'s :class:`_Layout`, after refusing, in one line, a pilot the firmware cannot fly."""
    kw: dict[str, Any] = pilot.env_kwargs
    if pilot.task != "hover":
        raise UserError(f"--format crazyflie exports hover pilots (position hold to the setpoint); this is a {pilot.task} pilot")  # fmt: skip
    mode = pilot.action_mode
    vehicle = kw.get("vehicle")
    if mode in ("thrust", "ctbr") and vehicle != "crazyflie":
        raise UserError(f"a {mode} pilot's newtons are the Crazyflie's only if it was trained on it (vehicle: crazyflie); this one flies {vehicle or 'report'}")  # fmt: skip
    if kw.get("aggressiveness") is not None:
        raise UserError("--format crazyflie exports pilots without the speed-safety dial")
    if kw.get("observation_filters"):
        raise UserError("--format crazyflie exports pilots without observation_filters (the glue keeps histories, not moving averages)")  # fmt: skip
    if kw.get("airframe_observation"):
        raise UserError("--format crazyflie exports pilots that read no airframe features (airframe_observation is a teacher's)")  # fmt: skip
    rate = _divides_main_loop(float(kw.get("control_rate_hz") or 20.0), "control rate")
    integral = bool(kw.get("error_integral", False))
    task_dim = 19 if integral else 16
    k_actions = int(kw.get("action_history", 0))
    k_past = int(kw.get("observation_history", 0))
    if task_dim * (1 + k_past) + 4 * k_actions != pilot.obs_dim:
        raise UserError(f"the pilot's observation ({pilot.obs_dim}) is not the hover layout its options give")
    layout = _Layout(kw, mode, rate, integral, task_dim, k_actions, k_past)
    if mode != "ctbr":
        return layout
    from agilequad.envs import make_batch

    sim = make_batch("hover", 1, **{k: v for k, v in kw.items() if k != "realism"})
    loop_hz = _divides_main_loop(sim.substeps / sim.dt, "rate loop")  # it runs at every physics substep
    high = (4.0 * float(sim.max_thrusts[0]), *(float(r) for r in sim.ctbr_max_rates))
    return replace(layout, control=tuple(float(c) for c in sim._control[0]), high=high, loop_hz=loop_hz)


def _glue(lay: _Layout) -> str:
    """The C around the network: the firmware's state and setpoint into the pilot's observation,
    its outputs out as PWM ratios through the Crazyflie's thrust curve, at the pilot's rate (and
    in the ctbr mode through the rate loop, at the rate it was trained with)."""
    return _c_definitions(lay) + _C_OBSERVE + (_c_rate_loop(lay) if lay.mode == "ctbr" else "") + _c_step(lay)


def _c_definitions(lay: _Layout) -> str:
    """The glue's constants and state, and the thrust curve inverted."""
    curve = airframe("crazyflie").thrust_curve
    order = ", ".join(str(i) for i in FIRMWARE_ORDER)
    return f"""
/* ---- the Crazyflie glue: agilequad export --format crazyflie (docs/deployment.md) ---------------- */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>
#include "controller.h"

#define AQ_RATE_HZ {int(round(lay.rate))}
#define AQ_DT {_number(1.0 / lay.rate)}
#define AQ_TASK_DIM {lay.task_dim}
#define AQ_ACTIONS {lay.k_actions}
#define AQ_PAST {lay.k_past}
#define AQ_INTEGRAL {int(lay.integral)}
#define AQ_COMMANDS {int(lay.mode == "command")} /* 1: the network's outputs are motor commands */
#define AQ_CTBR {int(lay.mode == "ctbr")} /* 1: collective thrust N and body rates rad/s, into the rate loop */
static const float aq_integral_radius = {_number(lay.kw.get("error_integral_radius_m", 0.3))};
static const float aq_integral_limit = {_number(lay.kw.get("error_integral_limit_ms", 1.0))};
static const float aq_curve[3] = {{{", ".join(_number(c) for c in curve)}}}; /* thrust N = c0 + c1 u + c2 u^2 */
static const int aq_firmware_order[4] = {{{order}}}; /* M1..M4 from FR, RL, FL, RR */

static float aq_obs[AGILEQUAD_OBS_DIM];
static float aq_task[AQ_TASK_DIM];
static float aq_out[4];
static float aq_forces[4]; /* held between the pilot's steps, firmware order */
static float aq_integral[3];
#if AQ_ACTIONS > 0
static float aq_history[AQ_ACTIONS][4]; /* newest first, our order, in the network's units */
#endif
#if AQ_PAST > 0
static float aq_past[AQ_PAST][AQ_TASK_DIM]; /* newest first */
#endif
static bool aq_started;

/* the motor command u in [0, 1] at which a Crazyflie motor gives thrust t (the curve inverted) */
static float aq_command_of(float t) {{
    float c0 = aq_curve[0], c1 = aq_curve[1], c2 = aq_curve[2];
    float top = c0 + c1 + c2;
    float u;
    if (t <= 0.0f) return 0.0f;
    if (t >= top) return 1.0f;
    if (c2 == 0.0f) u = (t - c0) / c1;
    else u = (-c1 + sqrtf(c1 * c1 + 4.0f * c2 * (t - c0))) / (2.0f * c2);
    return u < 0.0f ? 0.0f : (u > 1.0f ? 1.0f : u);
}}

void controllerOutOfTreeInit(void) {{
    aq_started = false;
    memset(aq_integral, 0, sizeof aq_integral);
    memset(aq_forces, 0, sizeof aq_forces);
}}

bool controllerOutOfTreeTest(void) {{ return true; }}
"""


_C_OBSERVE = """
static void aq_observe(const setpoint_t *setpoint, const sensorData_t *sensors, const state_t *state) {
    const float deg = 0.017453292519943295f;
    float e0 = setpoint->position.x - state->position.x;
    float e1 = setpoint->position.y - state->position.y;
    float e2 = setpoint->position.z - state->position.z;
    aq_task[0] = state->position.x; aq_task[1] = state->position.y; aq_task[2] = state->position.z;
    aq_task[3] = state->velocity.x; aq_task[4] = state->velocity.y; aq_task[5] = state->velocity.z;
    aq_task[6] = state->attitudeQuaternion.w; aq_task[7] = state->attitudeQuaternion.x;
    aq_task[8] = state->attitudeQuaternion.y; aq_task[9] = state->attitudeQuaternion.z;
    aq_task[10] = sensors->gyro.x * deg; aq_task[11] = sensors->gyro.y * deg; aq_task[12] = sensors->gyro.z * deg;
    aq_task[13] = e0; aq_task[14] = e1; aq_task[15] = e2;
#if AQ_INTEGRAL
    /* after each step within the radius, the integral adds (setpoint - position) dt, clamped */
    if (aq_started && sqrtf(e0 * e0 + e1 * e1 + e2 * e2) < aq_integral_radius) {
        float e[3] = {e0, e1, e2};
        for (int j = 0; j < 3; ++j) {
            float v = aq_integral[j] + e[j] * AQ_DT;
            aq_integral[j] = v > aq_integral_limit ? aq_integral_limit : (v < -aq_integral_limit ? -aq_integral_limit : v);
        }
    }
    aq_task[16] = aq_integral[0]; aq_task[17] = aq_integral[1]; aq_task[18] = aq_integral[2];
#endif
}
"""


def _c_rate_loop(lay: _Layout) -> str:
    """The ctbr mode's on-board rate loop (agilequad.dynamics.rate_control, the same steps): the
    torque the held rates ask for on the gyro's rates, mixed into four thrusts, attitude first."""
    ixx, iyy, izz, half_arm, torque_ratio, fmax, kp, kq, kr = (_number(c) for c in lay.control)
    return f"""
#define AQ_LOOP_TICKS {int(round(MAIN_LOOP_HZ / lay.loop_hz))} /* the rate loop at {lay.loop_hz:g} Hz, as trained */
static const float aq_high[4] = {{{", ".join(_number(h) for h in lay.high)}}}; /* collective N, p q r rad/s */
static float aq_ctbr[4]; /* the held command, clipped to [0, aq_high] and [-aq_high, aq_high] */

static float aq_clip(float v, float lo, float hi) {{ return v < lo ? lo : (v > hi ? hi : v); }}
static float aq_max4(float a, float b, float c, float d) {{ return fmaxf(fmaxf(a, b), fmaxf(c, d)); }}
static float aq_min4(float a, float b, float c, float d) {{ return fminf(fminf(a, b), fminf(c, d)); }}

/* four thrusts f (N, our order FR, RL, FL, RR) for the held command on body rates w (rad/s) */
static void aq_rate_loop(const float w[3], float f[4]) {{
    const float jx = {ixx} * w[0], jy = {iyy} * w[1], jz = {izz} * w[2];
    const float fmax = {fmax};
    float tx = {ixx} * {kp} * (aq_ctbr[1] - w[0]) + (w[1] * jz - w[2] * jy);
    float ty = {iyy} * {kq} * (aq_ctbr[2] - w[1]) + (w[2] * jx - w[0] * jz);
    float tz = {izz} * {kr} * (aq_ctbr[3] - w[2]) + (w[0] * jy - w[1] * jx);
    float bx = tx / (4.0f * {half_arm}), by = ty / (4.0f * {half_arm}), bz = tz / (4.0f * {torque_ratio});
    float d[4] = {{-bx - by, bx + by, bx - by, -bx + by}};
    float spread = aq_max4(d[0], d[1], d[2], d[3]) - aq_min4(d[0], d[1], d[2], d[3]);
    if (spread > fmax) {{ /* roll and pitch alone exceed the range: scale them, no yaw */
        for (int m = 0; m < 4; ++m) d[m] *= fmax / spread;
        bz = 0.0f;
    }} else {{
        float full = aq_max4(d[0] - bz, d[1] - bz, d[2] + bz, d[3] + bz) - aq_min4(d[0] - bz, d[1] - bz, d[2] + bz, d[3] + bz);
        if (full > fmax) bz *= (fmax - spread) / (full - spread);
    }}
    float u[4] = {{d[0] - bz, d[1] - bz, d[2] + bz, d[3] + bz}};
    float a = aq_clip(0.25f * aq_ctbr[0], -aq_min4(u[0], u[1], u[2], u[3]), fmax - aq_max4(u[0], u[1], u[2], u[3]));
    for (int m = 0; m < 4; ++m) f[m] = aq_clip(a + u[m], 0.0f, fmax);
}}

/* the rate loop on the gyro, its thrusts as PWM ratios in the firmware's order */
static void aq_run_rate_loop(const sensorData_t *sensors) {{
    const float deg = 0.017453292519943295f;
    float w[3] = {{sensors->gyro.x * deg, sensors->gyro.y * deg, sensors->gyro.z * deg}};
    float f[4];
    aq_rate_loop(w, f);
    for (int m = 0; m < 4; ++m) aq_forces[m] = aq_command_of(f[aq_firmware_order[m]]);
}}
"""


def _c_step(lay: _Layout) -> str:
    """``controllerOutOfTree``: the pilot's step at its rate, the outputs held (or the rate loop
    run on the held command) between."""
    hover = airframe("crazyflie").hover_thrust_n
    return f"""
void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep) {{
    control->controlMode = controlModeForce;
    if (aq_started && (stabilizerStep % ({MAIN_LOOP_HZ} / AQ_RATE_HZ)) != 0) {{
#if AQ_CTBR
        if (stabilizerStep % AQ_LOOP_TICKS == 0) aq_run_rate_loop(sensors);
#endif
        for (int m = 0; m < 4; ++m) control->normalizedForces[m] = aq_forces[m];
        return;
    }}
#if AQ_PAST > 0
    if (aq_started) {{ /* the observation this step replaces becomes the newest earlier one */
        memmove(aq_past[1], aq_past[0], sizeof(float) * AQ_TASK_DIM * (AQ_PAST - 1));
        memcpy(aq_past[0], aq_task, sizeof aq_task);
    }}
#endif
    aq_observe(setpoint, sensors, state);
    if (!aq_started) {{ /* the episode's start: the hover command sent, the earlier observations this one */
#if AQ_CTBR
        const float h[4] = {{{_number(4.0 * hover)}, 0.0f, 0.0f, 0.0f}};
#else
        float t = {_number(hover)};
        float u = AQ_COMMANDS ? aq_command_of(t) : t;
        const float h[4] = {{u, u, u, u}};
#endif
#if AQ_ACTIONS > 0
        for (int k = 0; k < AQ_ACTIONS; ++k) memcpy(aq_history[k], h, sizeof h);
#endif
#if AQ_PAST > 0
        for (int k = 0; k < AQ_PAST; ++k) memcpy(aq_past[k], aq_task, sizeof aq_task);
#endif
        (void)h;
        aq_started = true;
    }}
    memcpy(aq_obs, aq_task, sizeof aq_task);
#if AQ_ACTIONS > 0
    memcpy(aq_obs + AQ_TASK_DIM, aq_history, sizeof aq_history);
#endif
#if AQ_PAST > 0
    memcpy(aq_obs + AQ_TASK_DIM + 4 * AQ_ACTIONS, aq_past, sizeof aq_past);
#endif
    agilequad_policy(aq_obs, aq_out);
#if AQ_CTBR
    aq_ctbr[0] = aq_clip(aq_out[0], 0.0f, aq_high[0]);
    for (int j = 1; j < 4; ++j) aq_ctbr[j] = aq_clip(aq_out[j], -aq_high[j], aq_high[j]);
    memcpy(aq_out, aq_ctbr, sizeof aq_out); /* the history holds the command as sent, clipped */
    aq_run_rate_loop(sensors);
#else
    for (int m = 0; m < 4; ++m) {{
        float v = aq_out[aq_firmware_order[m]];
        aq_forces[m] = AQ_COMMANDS ? (v < 0.0f ? 0.0f : (v > 1.0f ? 1.0f : v)) : aq_command_of(v);
    }}
#endif
#if AQ_ACTIONS > 0
    memmove(aq_history[1], aq_history[0], sizeof(float) * 4 * (AQ_ACTIONS - 1));
    memcpy(aq_history[0], aq_out, sizeof aq_out);
#endif
    for (int m = 0; m < 4; ++m) control->normalizedForces[m] = aq_forces[m];
}}
"""


__all__ = ["FIRMWARE_ORDER", "crazyflie_source"]
