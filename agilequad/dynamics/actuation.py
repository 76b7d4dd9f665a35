"""The vehicle as it really flies: motor lag, actuation latency, per-motor thrust gain, wind and
drag, integrated per drone at the physics substep. Also per-drone random streams for gusts and
sensor noise, so a batch of N still equals N single envs.

Used when an env's realism model is switched on or it flies the ``ctbr`` action mode; the ideal
vehicle with per-motor commands keeps the plain integrator of :mod:`agilequad.dynamics.rigid_body`
(and its numbers, bit for bit).

Per drone, each substep of h seconds:
1. the command in force is the one sent ``latency`` seconds ago (commands are held over a control
   step, so in each step one switch happens, ``latency mod dt`` into it, and it is resolved
   exactly in time); in the ``ctbr`` action mode it is a collective thrust and body rates, and the
   on-board rate loop (:mod:`agilequad.dynamics.rate_control`) samples the setpoint in force at
   the start of each substep and turns it into four motor commands held over the substep;
2. each motor's command, times the motor's gain, is followed by its thrust as a first-order lag
   with time constant ``tau_up`` while rising and ``tau_down`` while falling, solved exactly
   (piecewise exponential, through the switch);
3. the body is integrated by RK4 with the thrust at the start and the end of the substep and, at
   the middle stages, the value that makes RK4's (1, 4, 1) / 6 weights reproduce the substep's
   exact mean thrust — the impulse is exact however fast the motors are — plus an external
   world-frame force per unit mass (wind, gusts) and linear drag, -drag * v.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from agilequad.dynamics.rate_control import N_CONTROL, mix_ctbr
from agilequad.dynamics.rigid_body import FLYING, NON_FINITE, OVER_RATE, STATE_DIM, derivative, normalise_quaternion
from agilequad.kernels import BatchedKernel

# Columns of the per-drone actuation array (N, A).
A_GAIN0 = 0  # 4 columns: thrust gain of each motor, action order
A_TAU_UP, A_TAU_DOWN, A_LATENCY, A_DRAG = 4, 5, 6, 7
N_ACTUATION = 8


@nb.njit(cache=True, inline="always")
def _lag_factors(tau, t):
    """(decay, mean factor) of a first-order lag with time constant ``tau`` over ``t`` s: the gap to
    the target shrinks by ``decay``, its mean over the interval by ``mean factor`` (0, 0 for an
    ideal motor, tau = 0; 1, 1 for t = 0)."""
    if t <= 0.0:
        return 1.0, 1.0
    if tau <= 0.0:
        return 0.0, 0.0
    decay = math.exp(-t / tau)
    return decay, (tau / t) * (1.0 - decay)


@nb.njit(cache=True, inline="always")
def _lag(m, target, up, down):
    """A motor from thrust ``m`` toward ``target``: (thrust after, mean thrust), with the
    ``(decay, mean factor)`` pairs of :func:`_lag_factors` for rising and falling. The motor moves
    monotonically, so one time constant holds for the whole interval."""
    decay, mean = up if target > m else down
    gap = m - target
    return target + gap * decay, target + gap * mean


@nb.njit(cache=True)
def _derivative_external(x, f, p, accel, drag, dx):
    derivative(x, f, p, dx)
    dx[3] += accel[0] - drag * x[3]
    dx[4] += accel[1] - drag * x[4]
    dx[5] += accel[2] - drag * x[5]


# Columns of the per-drone lag table (N, N_LAG): what a drone's motor time constants and latency
# make of a control step. They are fixed over an episode, so they are worked out once at reset
# (:func:`lag_table`) and not in every step (the exponentials cost as much as the rigid body).
L_UP_H, L_DOWN_H = 0, 2  # (decay, mean factor) over a whole substep, rising and falling
L_UP_A, L_DOWN_A = 4, 6  # ... from the substep's start to the command switch
L_UP_B, L_DOWN_B = 8, 10  # ... from the switch to the substep's end
L_LATE, L_SWITCH, L_K_SWITCH, L_SPLIT = 12, 13, 14, 15  # whole steps of latency; switch time, substep, offset
N_LAG = 16


@nb.njit(cache=True, inline="always")
def lag_row(act, dt, substeps, o):
    """Write one drone's lag table row ``o`` (N_LAG,) from its actuation row ``act``."""
    h = dt / substeps
    latency = act[A_LATENCY]
    tau_up, tau_down = act[A_TAU_UP], act[A_TAU_DOWN]
    # The command sent `back` steps ago is in force from latency - back * dt on: in a step the
    # one from `late + 1` steps ago until `switch` s into it, then the one from `late` steps ago.
    late = int(math.floor(latency / dt + 1e-9))
    switch = latency - late * dt
    if switch < 1e-9 * dt:
        switch = 0.0
    k_switch = int(switch / h)  # the substep the switch falls in (if it is inside one)
    split = switch - k_switch * h
    o[L_UP_H], o[L_UP_H + 1] = _lag_factors(tau_up, h)
    o[L_DOWN_H], o[L_DOWN_H + 1] = _lag_factors(tau_down, h)
    o[L_UP_A], o[L_UP_A + 1] = _lag_factors(tau_up, split)
    o[L_DOWN_A], o[L_DOWN_A + 1] = _lag_factors(tau_down, split)
    o[L_UP_B], o[L_UP_B + 1] = _lag_factors(tau_up, h - split)
    o[L_DOWN_B], o[L_DOWN_B + 1] = _lag_factors(tau_down, h - split)
    o[L_LATE], o[L_SWITCH], o[L_K_SWITCH], o[L_SPLIT] = late, switch, k_switch, split


def _lag_table(actuation, dt, substeps, out):
    for i in nb.prange(actuation.shape[0]):
        lag_row(actuation[i], dt, substeps, out[i])


_lag_table_kernel = BatchedKernel(_lag_table)


def lag_table(actuation: np.ndarray, dt: float, substeps: int) -> np.ndarray:
    """The lag table (N, N_LAG) of drones with ``actuation`` (N, N_ACTUATION) at control step
    ``dt`` s in ``substeps`` substeps (recompute it whenever a drone's actuation changes)."""
    out = np.empty((actuation.shape[0], N_LAG))
    _lag_table_kernel(
        actuation.shape[0], np.ascontiguousarray(actuation, dtype=np.float64), float(dt), int(substeps), out
    )
    return out


CHUNK = 64
"""Drones per scratch allocation: allocating per drone costs more than the arithmetic at N = 4096."""


def _integrate_actuated(states, motors, history, params, actuation, lags, accel, dt, substeps, method, max_rate,
                        status, ctbr, control, applied, disturb, wind, gusts, gust_sigma, gust_tau, rng_state, noisy,
                        sigma, sensed, sent):  # fmt: skip
    n = states.shape[0]
    depth = history.shape[1]
    push = sent.shape[0] == n
    for c in nb.prange((n + CHUNK - 1) // CHUNK):
        k1 = np.empty(STATE_DIM)
        k2 = np.empty(STATE_DIM)
        k3 = np.empty(STATE_DIM)
        k4 = np.empty(STATE_DIM)
        tmp = np.empty(STATE_DIM)
        f0 = np.empty(4)
        fm = np.empty(4)
        f1 = np.empty(4)
        command = np.empty(4)
        for i in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            if push:  # this step's commands become the newest in the history
                for k in range(depth - 1, 0, -1):
                    for j in range(4):
                        history[i, k, j] = history[i, k - 1, j]
                for j in range(4):
                    history[i, 0, j] = sent[i, j]
            if disturb:  # this step's gusts, then wind + gusts as the external acceleration
                _gust_one(i, gusts, gust_sigma, gust_tau, dt, rng_state)
                for j in range(3):
                    accel[i, j] = wind[i, j] + gusts[i, j]
            _actuated_one(i, states, motors, history, params, actuation, lags, accel, dt, substeps, method, max_rate,
                          status, ctbr, control, applied, k1, k2, k3, k4, tmp, f0, fm, f1, command)  # fmt: skip
            if noisy:  # what the sensors make of the new state
                _sense_one(i, states, sigma, rng_state, sensed)


@nb.njit(cache=True, inline="always")
def _advance(x, f0, fm, f1, p, accel, drag, h, method, k1, k2, k3, k4, tmp):
    """One substep of h seconds of one drone: RK4 with the thrusts ``f0`` at its start, ``fm`` at
    its middle stages and ``f1`` at its end (Euler: ``fm``), external ``accel`` and ``drag``."""
    if method == 0:
        _derivative_external(x, fm, p, accel, drag, k1)
        for j in range(STATE_DIM):
            x[j] += h * k1[j]
        return
    _derivative_external(x, f0, p, accel, drag, k1)
    for j in range(STATE_DIM):
        tmp[j] = x[j] + 0.5 * h * k1[j]
    _derivative_external(tmp, fm, p, accel, drag, k2)
    for j in range(STATE_DIM):
        tmp[j] = x[j] + 0.5 * h * k2[j]
    _derivative_external(tmp, fm, p, accel, drag, k3)
    for j in range(STATE_DIM):
        tmp[j] = x[j] + h * k3[j]
    _derivative_external(tmp, f1, p, accel, drag, k4)
    for j in range(STATE_DIM):
        x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@nb.njit(cache=True)
def _actuated_one(i, states, motors, history, params, actuation, lags, accel, dt, substeps, method, max_rate, status,
                  ctbr, control, applied, k1, k2, k3, k4, tmp, f0, fm, f1, command):  # fmt: skip
    """One drone's control step with the realism model (see the module docstring)."""
    x = states[i]
    m = motors[i]
    act = actuation[i]
    lag = lags[i]
    h = dt / substeps
    drag = act[A_DRAG]
    up_h, down_h = (lag[L_UP_H], lag[L_UP_H + 1]), (lag[L_DOWN_H], lag[L_DOWN_H + 1])
    up_a, down_a = (lag[L_UP_A], lag[L_UP_A + 1]), (lag[L_DOWN_A], lag[L_DOWN_A + 1])
    up_b, down_b = (lag[L_UP_B], lag[L_UP_B + 1]), (lag[L_DOWN_B], lag[L_DOWN_B + 1])
    late, switch = int(lag[L_LATE]), lag[L_SWITCH]
    k_switch, split = int(lag[L_K_SWITCH]), lag[L_SPLIT]
    status[i] = FLYING
    if ctbr:
        for j in range(4):
            applied[i, j] = 0.0
    for k in range(substeps):
        t0 = k * h
        back = late + 1 if t0 < switch - 1e-12 else late
        if ctbr:  # the rate loop samples the setpoint in force and holds its motor commands
            mix_ctbr(history[i, back], x, control[i], command)
            for j in range(4):
                applied[i, j] += command[j] / substeps
        switching = not ctbr and k == k_switch and split > 1e-12
        for j in range(4):
            f0[j] = m[j]
            if switching:  # the newer command takes over inside this substep
                mid, mean_a = _lag(m[j], act[A_GAIN0 + j] * history[i, back, j], up_a, down_a)
                end, mean_b = _lag(mid, act[A_GAIN0 + j] * history[i, late, j], up_b, down_b)
                mean = (split * mean_a + (h - split) * mean_b) / h
            else:
                target = act[A_GAIN0 + j] * (command[j] if ctbr else history[i, back, j])
                end, mean = _lag(m[j], target, up_h, down_h)
            m[j] = end
            f1[j] = end
            # Middle stages chosen so that RK4's weights (1, 4, 1) / 6 give the exact mean thrust:
            # the impulse over the substep is exact however fast the motor is.
            fm[j] = (6.0 * mean - f0[j] - end) / 4.0
        _advance(x, f0, fm, f1, params[i], accel[i], drag, h, method, k1, k2, k3, k4, tmp)
        if not normalise_quaternion(x):
            status[i] = NON_FINITE
            return
        if x[10] * x[10] + x[11] * x[11] + x[12] * x[12] > max_rate * max_rate:
            status[i] = OVER_RATE


_integrate_actuated_kernel = BatchedKernel(_integrate_actuated)


def integrate_actuated(
    states: np.ndarray,
    motors: np.ndarray,
    history: np.ndarray,
    params: np.ndarray,
    actuation: np.ndarray,
    accel: np.ndarray,
    dt: float,
    substeps: int,
    method: int,
    max_rate: float,
    status: np.ndarray,
    control: np.ndarray | None = None,
    applied: np.ndarray | None = None,
    lags: np.ndarray | None = None,
    streams: np.ndarray | None = None,
    disturbance: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
    noise: tuple[np.ndarray, np.ndarray] | None = None,
    sent: np.ndarray | None = None,
) -> None:
    """Advance (N, 13) ``states`` by one control step of ``dt`` s, in place.

    ``motors`` (N, 4) N: each motor's actual thrust (updated); ``history`` (N, H, 4) N: the
    commands of this step (``[:, 0]``) and the H - 1 before it; ``params`` (N, P) packed
    vehicles; ``actuation`` (N, N_ACTUATION); ``accel`` (N, 3) m/s^2 external acceleration in
    the world frame. ``status`` (N,) as for :func:`~agilequad.dynamics.rigid_body.integrate_inplace`.

    With ``control`` (N, N_CONTROL) the commands are ctbr commands (collective N, p, q, r rad/s)
    that the on-board rate loop of :mod:`~agilequad.dynamics.rate_control` turns into motor
    commands at every substep; their mean over the step is written to ``applied`` (N, 4).

    ``lags`` (N, N_LAG): the drones' :func:`lag_table` for this ``dt`` and ``substeps``, kept
    from reset to reset by the env; worked out here when not given. In the same pass over the
    drones (one pass instead of three), each drawing from its own random stream in ``streams``
    (N,): ``disturbance = (wind, gusts, gust_sigma, gust_tau)`` first advances the gusts (an
    Ornstein-Uhlenbeck process, exact over ``dt``) and sets ``accel`` to wind + gusts; ``noise =
    (sigma, sensed)`` afterwards writes what :data:`sense` makes of the new states into
    ``sensed``. ``sent``
    (N, 4): this step's commands, pushed into ``history`` first (otherwise ``history[:, 0]`` must
    hold them already).
    """
    ctbr = control is not None
    if not ctbr:
        control = applied = _NO_CONTROL
    if lags is None:
        lags = lag_table(actuation, dt, substeps)
    if (disturbance is not None or noise is not None) and streams is None:
        raise ValueError("gusts and sensor noise need the drones' random streams")
    wind, gusts, gust_sigma, gust_tau = disturbance or (_NO_3, _NO_3, _NO_1, _NO_1)
    sigma, sensed = noise or (_NO_SIGMA, _NO_STATES)
    _integrate_actuated_kernel(
        states.shape[0], states, motors, history, params, actuation, lags, accel, dt, substeps, method, max_rate,
        status, ctbr, control, applied, disturbance is not None, wind, gusts, gust_sigma, gust_tau,
        _NO_STREAM if streams is None else streams, noise is not None, sigma, sensed,
        _NO_SENT if sent is None else np.ascontiguousarray(sent, dtype=np.float64),
    )  # fmt: skip


_NO_CONTROL = np.zeros((1, N_CONTROL))
_NO_3, _NO_1, _NO_SIGMA, _NO_STATES = np.zeros((1, 3)), np.zeros(1), np.zeros((1, 4)), np.zeros((1, STATE_DIM))
_NO_STREAM = np.zeros(1, dtype=np.uint64)
_NO_SENT = np.zeros((0, 4))


# ------------------------------------------------------------------ per-drone random streams


@nb.njit(cache=True, inline="always")
def _bits(state, i):
    """splitmix64 step of drone i's stream: 64 random bits."""
    state[i] += np.uint64(0x9E3779B97F4A7C15)
    z = state[i]
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True, inline="always")
def _next(state, i):
    """A uniform in [0, 1) from drone i's stream."""
    return float(_bits(state, i) >> np.uint64(11)) * (1.0 / 9007199254740992.0)


def _ziggurat_tables(layers: int = 128, r: float = 3.442619855899, area: float = 9.91256303526217e-3):
    """Marsaglia and Tsang's ziggurat for the standard normal's right half, f(x) = exp(-x^2 / 2):
    ``layers`` regions of equal ``area``. Region 0 is the strip under f(r) out to r plus the tail
    beyond r, sampled as a rectangle of width area / f(r); region k >= 1 is the rectangle
    [0, x_k] x [f(x_k), f(x_(k+1))], with x_1 = r and x_layers = 0. Returns (width, inner, f_edge):
    a point u * width[k] below inner[k] lies under the curve; f_edge[k] = f(x_k)."""
    x = np.empty(layers + 1)
    x[1] = r
    for k in range(1, layers):
        x[k + 1] = math.sqrt(max(0.0, -2.0 * math.log(min(1.0, math.exp(-0.5 * x[k] ** 2) + area / x[k]))))
    x[layers] = 0.0
    x[0] = area / math.exp(-0.5 * r * r)
    inner = np.empty(layers)
    inner[0] = r
    inner[1:] = x[2:]
    return x[:layers].copy(), inner, np.exp(-0.5 * x * x)


_ZIG_WIDTH, _ZIG_INNER, _ZIG_F = _ziggurat_tables()
_ZIG_R = 3.442619855899


@nb.njit(cache=True, inline="always")
def _normal(state, i):
    """A standard normal from drone i's stream by the ziggurat (Marsaglia and Tsang 2000): one
    64-bit draw, a multiply and a compare for 99 % of draws (the 7 low bits pick the layer, the
    next the sign, the top 53 the position); a log only in the tail beyond r and an exp in the wedges."""
    while True:
        z = _bits(state, i)
        k = int(z & np.uint64(127))
        sign = 1.0 if (z >> np.uint64(7)) & np.uint64(1) else -1.0
        x = float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0) * _ZIG_WIDTH[k]
        if x < _ZIG_INNER[k]:
            return sign * x
        if k == 0:  # the tail beyond r (Marsaglia 1964)
            while True:
                a = -math.log(1.0 - _next(state, i)) / _ZIG_R
                b = -math.log(1.0 - _next(state, i))
                if 2.0 * b > a * a:
                    return sign * (_ZIG_R + a)
        # the wedge between the rectangle's inner edge and the curve
        if _ZIG_F[k] + _next(state, i) * (_ZIG_F[k + 1] - _ZIG_F[k]) < math.exp(-0.5 * x * x):
            return sign * x


@nb.njit(cache=True, inline="always")
def _normal_pair(state, i):
    """Two independent standard normals from drone i's stream."""
    return _normal(state, i), _normal(state, i)


@nb.njit(cache=True, inline="always")
def _gust_one(i, gusts, sigma, tau, dt, rng_state):
    """Drone i's Ornstein-Uhlenbeck gust acceleration (3,), exact over dt, stationary std ``sigma[i]``."""
    if sigma[i] <= 0.0:
        return
    a = math.exp(-dt / tau[i])
    b = sigma[i] * math.sqrt(1.0 - a * a)
    n0, n1 = _normal_pair(rng_state, i)
    n2 = _normal(rng_state, i)
    gusts[i, 0] = a * gusts[i, 0] + b * n0
    gusts[i, 1] = a * gusts[i, 1] + b * n1
    gusts[i, 2] = a * gusts[i, 2] + b * n2


@nb.njit(cache=True, inline="always")
def _sense_one(i, states, sigma, rng_state, out):
    """Drone i's noisy state: position, velocity and body rates plus Gaussian noise of std
    ``sigma[i, 0]``, ``[1]``, ``[3]``; attitude rotated by a small random rotation of std ``[2]`` rad
    per body axis."""
    x = states[i]
    o = out[i]
    s = sigma[i]
    for j in range(3):
        a, b = _normal_pair(rng_state, i)
        o[j] = x[j] + s[0] * a
        o[3 + j] = x[3 + j] + s[1] * b
    a, b = _normal_pair(rng_state, i)
    c, d = _normal_pair(rng_state, i)
    o[10] = x[10] + s[3] * a
    o[11] = x[11] + s[3] * b
    o[12] = x[12] + s[3] * c
    rx = s[2] * d
    ry, rz = _normal_pair(rng_state, i)
    ry *= s[2]
    rz *= s[2]
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle > 0.0:
        c = math.cos(0.5 * angle)
        k = math.sin(0.5 * angle) / angle
        dw, dx, dy, dz = c, rx * k, ry * k, rz * k
    else:
        dw, dx, dy, dz = 1.0, 0.0, 0.0, 0.0
    w, qx, qy, qz = x[6], x[7], x[8], x[9]  # q (x) dq: the error is a body-frame rotation
    o[6] = w * dw - qx * dx - qy * dy - qz * dz
    o[7] = w * dx + qx * dw + qy * dz - qz * dy
    o[8] = w * dy - qx * dz + qy * dw + qz * dx
    o[9] = w * dz + qx * dy - qy * dx + qz * dw


def _sense(states, sigma, rng_state, out):
    """Noisy copies (N, 13) of the states (:func:`_sense_one`)."""
    for i in nb.prange(states.shape[0]):
        _sense_one(i, states, sigma, rng_state, out)


sense = BatchedKernel(_sense)

__all__ = ["A_DRAG", "A_GAIN0", "A_LATENCY", "A_TAU_DOWN", "A_TAU_UP", "N_ACTUATION", "N_LAG",
           "integrate_actuated", "lag_row", "lag_table", "sense"]  # fmt: skip
