"""Dynamics against invariants and an independent reference integrator."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from agilequad.dynamics import (
    FL,
    FR,
    RL,
    RR,
    VehicleParams,
    hover_state,
    quaternion_to_rotation_matrix,
    state_derivative,
    step,
    torques,
)

P = VehicleParams()
DT = 0.05


def fly(state, thrusts, seconds, params=P, integrator="rk4", substeps=1):
    x = np.atleast_2d(state).copy()
    for _ in range(round(seconds / DT)):
        x = step(x, thrusts, params, DT, substeps, integrator)
    return x


def test_hover_equilibrium_holds_for_ten_seconds():
    x0 = hover_state(1, (0.0, 0.0, 2.0))
    x = fly(x0, np.full(4, P.hover_thrust_n), 10.0)
    assert np.linalg.norm(x[0, :3] - x0[0, :3]) < 1e-3
    assert np.allclose(x[0, 6:10], [1, 0, 0, 0], atol=1e-12)


def test_free_fall_matches_half_g_t_squared():
    x = fly(hover_state(1, (0.0, 0.0, 100.0)), np.zeros(4), 2.0)
    assert x[0, 2] == pytest.approx(100.0 - 0.5 * 9.81 * 2.0**2, abs=1e-9)
    assert x[0, 5] == pytest.approx(-9.81 * 2.0, abs=1e-9)


def test_torques_match_r_cross_f_and_the_spec_yaw_formula():
    rng = np.random.default_rng(0)
    r = P.rotor_positions_m
    for _ in range(20):
        f = rng.uniform(0, P.max_thrust_n, 4)
        expected = sum(np.cross(r[i], [0.0, 0.0, f[i]]) for i in range(4))
        tau = torques(f, P)
        assert tau[:2] == pytest.approx(expected[:2], abs=1e-12)
        assert tau[2] == pytest.approx(P.torque_ratio_m * (f[FL] + f[RR] - f[FR] - f[RL]), abs=1e-12)


def test_rotor_layout_is_the_spec_x_configuration():
    h = P.rotor_spacing_m / 2
    r = P.rotor_positions_m
    assert r[FL][:2].tolist() == [h, h] and r[FR][:2].tolist() == [h, -h]
    assert r[RR][:2].tolist() == [-h, -h] and r[RL][:2].tolist() == [-h, h]


def test_thrust_accelerates_along_body_z():
    x = hover_state(1)
    x[0, 6:10] = [np.cos(0.3), np.sin(0.3), 0, 0]  # rolled by 0.6 rad
    dx = state_derivative(x[0], np.full(4, P.hover_thrust_n), P)
    body_z = quaternion_to_rotation_matrix(x[0, 6:10])[:, 2]
    assert dx[3:6] == pytest.approx(9.81 * body_z - [0, 0, 9.81])


def test_torque_free_rotation_conserves_momentum_and_energy():
    params = VehicleParams(ixx=0.005, iyy=0.0075, izz=0.013)
    inertia = params.inertia
    x = hover_state(1, (0, 0, 50))
    x[0, 10:13] = [2.0, -1.0, 3.0]
    # Equal thrusts give zero torque; free fall keeps translation out of the way.
    f = np.full(4, 0.0)

    def invariants(state):
        rot = quaternion_to_rotation_matrix(state[6:10])
        w = state[10:13]
        return rot @ (inertia * w), 0.5 * w @ (inertia * w)

    h0, e0 = invariants(x[0])
    # RK4 error scales as h^4: at 4 substeps (80 Hz physics) the drift over 10 s is ~1e-7.
    for _ in range(200):
        x = step(x, f, params, DT, 4, "rk4")
    h1, e1 = invariants(x[0])
    assert np.linalg.norm(h1 - h0) / np.linalg.norm(h0) < 1e-6
    assert abs(e1 - e0) / e0 < 1e-6


def _reference(x0, thrusts, params=P):
    ref = x0.copy()
    for f in thrusts:
        sol = solve_ivp(
            lambda t, x, f=f: state_derivative(x, f, params), (0, DT), ref, method="DOP853", rtol=1e-10, atol=1e-12
        )
        ref = sol.y[:, -1]
        ref[6:10] /= np.linalg.norm(ref[6:10])
    return ref


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_default_rk4_within_1cm_of_dop853_over_aggressive_2s(seed):
    rng = np.random.default_rng(seed)
    thrusts = rng.uniform(0.3, 1.7, (40, 4)) * P.hover_thrust_n
    x0 = hover_state(1, (0, 0, 2))[0]
    ref = _reference(x0, thrusts)
    x = x0[None].copy()
    for f in thrusts:
        x = step(x, f, P, DT)  # package defaults: rk4, one substep
    assert np.linalg.norm(x[0, :3] - ref[:3]) < 0.01


def _convergence_orders(integrator: str, substeps: tuple[int, ...]) -> np.ndarray:
    """Observed orders of ``integrator`` over 2 s of random thrusts, halving the substep each time."""
    rng = np.random.default_rng(3)
    thrusts = rng.uniform(0.3, 1.7, (40, 4)) * P.hover_thrust_n
    x0 = hover_state(1, (0, 0, 2))[0]
    ref = _reference(x0, thrusts)
    errors = []
    for n in substeps:
        x = x0[None].copy()
        for f in thrusts:
            x = step(x, f, P, DT, n, integrator)
        errors.append(np.linalg.norm(x[0, :3] - ref[:3]))
    return np.log2(np.array(errors[:-1]) / np.array(errors[1:]))


def test_euler_converges_at_first_order():
    orders = _convergence_orders("euler", (4, 8, 16, 32))
    assert np.all(np.abs(orders - 1.0) < 0.15), orders


def test_rk4_converges_at_fourth_order():
    # A wrong stage still lands within the 1 cm bar above (0.7-1.4 mm); only the order catches it.
    orders = _convergence_orders("rk4", (1, 2, 4, 8))
    assert np.all(np.abs(orders - 4.0) < 0.2), orders


def test_quaternion_stays_unit():
    rng = np.random.default_rng(4)
    x = hover_state(8, (0, 0, 2))
    for _ in range(100):
        x = step(x, rng.uniform(0, P.max_thrust_n, (8, 4)), P, DT)
    assert np.allclose(np.linalg.norm(x[:, 6:10], axis=1), 1.0, atol=1e-12)


def test_batched_step_equals_per_drone_steps():
    rng = np.random.default_rng(5)
    x = hover_state(600, (0, 0, 2))  # above the threshold where the parallel kernel is used
    x[:, 10:13] = rng.normal(0, 1, (600, 3))
    f = rng.uniform(0, P.max_thrust_n, (600, 4))
    batched = step(x, f, P, DT)
    singles = np.concatenate([step(x[i : i + 1], f[i], P, DT) for i in range(0, 600, 37)])
    assert np.array_equal(batched[::37], singles)


@pytest.mark.parametrize(
    "field,value",
    [("mass_kg", 0.0), ("mass_kg", -1.0), ("ixx", 0.0), ("izz", -0.01), ("rotor_spacing_m", float("nan"))],
)
def test_invalid_vehicle_params_raise(field, value):
    with pytest.raises(ValueError, match=field):
        VehicleParams(**{field: value})


def test_unknown_integrator_and_bad_substeps_raise():
    with pytest.raises(ValueError, match="integrator"):
        step(hover_state(1), np.zeros(4), P, DT, 1, "midpoint")
    with pytest.raises(ValueError, match="substeps"):
        step(hover_state(1), np.zeros(4), P, DT, 0)
