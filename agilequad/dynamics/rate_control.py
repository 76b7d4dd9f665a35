"""The on-board body-rate loop of the ``ctbr`` action mode: collective thrust and body rates in,
four motor commands out, as a flight controller (Betaflight, PX4, the Crazyflie firmware) does it.

Run at every physics substep on the rates the body has at that instant:

1. torque demand ``tau = J (K (w_sp - w)) + w x (J w)``: a proportional rate loop with gains
   ``K`` (1/s; the closed loop's bandwidth) plus gyroscopic feed-forward, with the *nominal*
   inertia ``J`` (the controller knows the vehicle it was tuned for, not this episode's draw);
2. mixing: the four motor commands that give the collective thrust and that torque exactly,
   through the inverse of :func:`~agilequad.dynamics.rigid_body.body_torques`;
3. saturation with attitude first: roll and pitch torque are kept (scaled down only when their
   spread alone exceeds the motors' range), then as much yaw torque as still fits, and the
   collective thrust is moved last to bring every motor into [0, max].

The motor commands then go through the same actuation model (gain, lag) as per-motor commands.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from agilequad.dynamics.params import FL, FR, RL, RR, VehicleParams

# Columns of the per-drone controller array (N, C).
C_IXX, C_IYY, C_IZZ, C_HALF_ARM, C_TORQUE_RATIO, C_MAX_THRUST, C_GAIN_P, C_GAIN_Q, C_GAIN_R = range(9)
N_CONTROL = 9

# Order of a ctbr command.
CMD_COLLECTIVE, CMD_P, CMD_Q, CMD_R = range(4)


def pack_controller(vehicle: VehicleParams) -> np.ndarray:
    """The controller array row (N_CONTROL,) tuned for ``vehicle``."""
    out = np.empty(N_CONTROL)
    out[C_IXX], out[C_IYY], out[C_IZZ] = vehicle.ixx, vehicle.iyy, vehicle.izz
    out[C_HALF_ARM] = 0.5 * vehicle.rotor_spacing_m
    out[C_TORQUE_RATIO] = vehicle.torque_ratio_m
    out[C_MAX_THRUST] = vehicle.max_thrust_n
    out[C_GAIN_P] = out[C_GAIN_Q] = vehicle.rate_gain_rp_per_s
    out[C_GAIN_R] = vehicle.rate_gain_yaw_per_s
    return out


@nb.njit(cache=True, inline="always")
def _spread(u0, u1, u2, u3):
    return max(max(u0, u1), max(u2, u3)) - min(min(u0, u1), min(u2, u3))


@nb.njit(cache=True)
def mix_ctbr(cmd, x, c, out) -> None:
    """Motor commands ``out`` (4,) N, action order, for ctbr command ``cmd`` (4,) on state ``x``."""
    wp, wq, wr = x[10], x[11], x[12]
    jx, jy, jz = c[C_IXX] * wp, c[C_IYY] * wq, c[C_IZZ] * wr
    tx = c[C_IXX] * c[C_GAIN_P] * (cmd[CMD_P] - wp) + (wq * jz - wr * jy)
    ty = c[C_IYY] * c[C_GAIN_Q] * (cmd[CMD_Q] - wq) + (wr * jx - wp * jz)
    tz = c[C_IZZ] * c[C_GAIN_R] * (cmd[CMD_R] - wr) + (wp * jy - wq * jx)
    mix_wrench(cmd[CMD_COLLECTIVE], tx, ty, tz, c, out)


@nb.njit(cache=True, inline="always")
def mix_wrench(collective, tx, ty, tz, c, out) -> None:
    """Motor commands ``out`` (4,) N, action order, for a collective thrust (N) and a body torque
    (N m): the inverse of body_torques, saturated with attitude first (the module's step 3)."""
    fmax = c[C_MAX_THRUST]
    # Per-motor parts of each torque (inverse of body_torques); order FR, RL, FL, RR.
    bx = tx / (4.0 * c[C_HALF_ARM])
    by = ty / (4.0 * c[C_HALF_ARM])
    bz = tz / (4.0 * c[C_TORQUE_RATIO])
    d_fr, d_rl, d_fl, d_rr = -bx - by, bx + by, bx - by, -bx + by
    spread = _spread(d_fr, d_rl, d_fl, d_rr)
    if spread > fmax:  # roll and pitch alone exceed the range: scale them, no yaw
        s = fmax / spread
        d_fr, d_rl, d_fl, d_rr = d_fr * s, d_rl * s, d_fl * s, d_rr * s
        bz = 0.0
    else:
        full = _spread(d_fr - bz, d_rl - bz, d_fl + bz, d_rr + bz)
        if full > fmax:  # spread is convex in the yaw share: this share keeps it within fmax
            bz *= (fmax - spread) / (full - spread)
    u_fr, u_rl, u_fl, u_rr = d_fr - bz, d_rl - bz, d_fl + bz, d_rr + bz
    lo = -min(min(u_fr, u_rl), min(u_fl, u_rr))
    hi = fmax - max(max(u_fr, u_rl), max(u_fl, u_rr))
    a = min(max(0.25 * collective, lo), hi)
    out[FR] = min(max(a + u_fr, 0.0), fmax)
    out[RL] = min(max(a + u_rl, 0.0), fmax)
    out[FL] = min(max(a + u_fl, 0.0), fmax)
    out[RR] = min(max(a + u_rr, 0.0), fmax)


@nb.njit(cache=True)
def mix_wrenches(wrenches, controls, out) -> None:
    """:func:`mix_wrench` for a batch: ``wrenches`` (N, 4) collective thrust and body torque,
    ``controls`` (N, N_CONTROL), motor commands into ``out`` (N, 4)."""
    for i in range(wrenches.shape[0]):
        w = wrenches[i]
        mix_wrench(w[0], w[1], w[2], w[3], controls[i], out[i])


__all__ = [
    "CMD_COLLECTIVE",
    "CMD_P",
    "CMD_Q",
    "CMD_R",
    "N_CONTROL",
    "mix_ctbr",
    "mix_wrench",
    "mix_wrenches",
    "pack_controller",
]
