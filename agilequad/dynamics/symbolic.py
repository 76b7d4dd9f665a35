"""The vehicle's equations of motion as a CasADi expression, for the optimisers that need them
symbolically: the time-optimal references (agilequad.evaluation.optimal) and the model-predictive
controller (agilequad.control.mpc). The same equations as the simulator's kernels
(agilequad.dynamics.rigid_body), tested equal to them (tests/test_optimal.py)."""

from __future__ import annotations

from agilequad.dynamics.params import VehicleParams


def rk4_step(ca, params: VehicleParams, motor_tau_s: float = 0.0, substeps: int = 2):
    """The CasADi function (x, u, h) -> x after ``substeps`` RK4 steps of h / substeps, of the
    equations in docs/conventions.md ("Dynamics"); ``ca`` is the casadi module.

    With ``motor_tau_s`` > 0 the four thrusts are states too (x[13:17]), following the commands u
    as a first-order lag of that time constant, rising and falling alike (the realism model's
    lag with tau_up = tau_down)."""
    m, g = params.mass_kg, params.gravity_mps2
    ixx, iyy, izz = params.ixx, params.iyy, params.izz
    half_l, k = params.rotor_spacing_m / 2.0, params.torque_ratio_m
    lagged = motor_tau_s > 0.0
    x = ca.SX.sym("x", 17 if lagged else 13)
    u = ca.SX.sym("u", 4)
    h = ca.SX.sym("h")

    def f(s):
        qw, qx, qy, qz = s[6], s[7], s[8], s[9]
        p, q, r = s[10], s[11], s[12]
        motors = s[13:17] if lagged else u
        f_fr, f_rl, f_fl, f_rr = motors[0], motors[1], motors[2], motors[3]
        thrust = (f_fr + f_rl + f_fl + f_rr) / m
        # Third column of R(q): where body z points in the world frame.
        ax = thrust * 2.0 * (qx * qz + qw * qy)
        ay = thrust * 2.0 * (qy * qz - qw * qx)
        az = thrust * (1.0 - 2.0 * (qx * qx + qy * qy)) - g
        tx = half_l * (f_rl + f_fl - f_fr - f_rr)
        ty = half_l * (f_rl + f_rr - f_fr - f_fl)
        tz = k * (f_fl + f_rr - f_fr - f_rl)
        dp = (tx - (q * izz * r - r * iyy * q)) / ixx
        dq = (ty - (r * ixx * p - p * izz * r)) / iyy
        dr = (tz - (p * iyy * q - q * ixx * p)) / izz
        dqw = 0.5 * (-qx * p - qy * q - qz * r)
        dqx = 0.5 * (qw * p + qy * r - qz * q)
        dqy = 0.5 * (qw * q + qz * p - qx * r)
        dqz = 0.5 * (qw * r + qx * q - qy * p)
        rigid = [s[3], s[4], s[5], ax, ay, az, dqw, dqx, dqy, dqz, dp, dq, dr]
        return ca.vertcat(*rigid, (u - motors) / motor_tau_s) if lagged else ca.vertcat(*rigid)

    s = x
    step = h / substeps
    for _ in range(substeps):
        k1 = f(s)
        k2 = f(s + step / 2 * k1)
        k3 = f(s + step / 2 * k2)
        k4 = f(s + step * k3)
        s = s + step / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4", [x, u, h], [s])
