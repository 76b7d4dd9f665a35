"""Quadrotor rigid-body dynamics: parameters, batched integrators, rotation helpers."""

from agilequad.dynamics.params import FL, FR, MOTOR_NAMES, RL, RR, VehicleParams
from agilequad.dynamics.rigid_body import (
    INTEGRATORS,
    STATE_DIM,
    hover_state,
    integrate_inplace,
    state_derivative,
    step,
    torques,
)
from agilequad.dynamics.rotations import (
    _body_rates_to_euler_rates,
    _euler_rates_to_body_rates,
    _get_rotation_matrix,
    euler_to_quaternion,
    quaternion_multiply,
    quaternion_to_euler,
    quaternion_to_rotation_matrix,
)

__all__ = [
    "FL",
    "FR",
    "INTEGRATORS",
    "MOTOR_NAMES",
    "RL",
    "RR",
    "STATE_DIM",
    "VehicleParams",
    "_body_rates_to_euler_rates",
    "_euler_rates_to_body_rates",
    "_get_rotation_matrix",
    "euler_to_quaternion",
    "hover_state",
    "integrate_inplace",
    "quaternion_multiply",
    "quaternion_to_euler",
    "quaternion_to_rotation_matrix",
    "state_derivative",
    "step",
    "torques",
]
