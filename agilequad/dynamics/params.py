"""Vehicle parameters (report §2.5, Table 1) as one typed object."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from agilequad.errors import OptionError

# Action order of the report (§4): [F_FR, F_RL, F_FL, F_RR]. Index by name, never by number.
FR, RL, FL, RR = 0, 1, 2, 3
MOTOR_NAMES = ("FR", "RL", "FL", "RR")

# Column layout of the packed parameter vector the kernels read.
P_MASS, P_GRAVITY, P_IXX, P_IYY, P_IZZ, P_TORQUE_RATIO, P_ARM = range(7)
N_PARAMS = 7


@dataclass(frozen=True)
class VehicleParams:
    """Rigid-body quadrotor in X configuration; SI units throughout."""

    mass_kg: float = 0.5
    """Total mass m."""
    gravity_mps2: float = 9.81
    """Magnitude of gravity g (acts along world -z)."""
    ixx: float = 0.0075
    """Moment of inertia about body x, kg m^2."""
    iyy: float = 0.0075
    """Moment of inertia about body y, kg m^2."""
    izz: float = 0.013
    """Moment of inertia about body z, kg m^2."""
    torque_ratio_m: float = 0.02
    """k = k_Q / k_T: yaw torque per newton of thrust, in metres."""
    rotor_spacing_m: float = 0.15
    """L: distance between adjacent rotors (each rotor sits at (±L/2, ±L/2))."""
    max_thrust_factor: float = 3.0
    """Upper thrust limit per motor as a multiple of the hover thrust."""
    rate_gain_rp_per_s: float = 20.0
    """Roll and pitch gain of the on-board body-rate loop (``action_mode="ctbr"``): its bandwidth, 1/s."""
    rate_gain_yaw_per_s: float = 10.0
    """Yaw gain of the on-board body-rate loop, 1/s."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise OptionError(f"VehicleParams.{f.name} must be a positive finite number, got {value!r}")
        if self.max_thrust_factor <= 1.0:
            raise OptionError(
                f"VehicleParams.max_thrust_factor must exceed 1 (the motors must lift the vehicle), "
                f"got {self.max_thrust_factor!r}"
            )

    @property
    def hover_thrust_n(self) -> float:
        """Thrust per motor that balances gravity, m g / 4."""
        return self.mass_kg * self.gravity_mps2 / 4.0

    @property
    def max_thrust_n(self) -> float:
        """Upper limit of each motor's thrust."""
        return self.max_thrust_factor * self.hover_thrust_n

    @property
    def inertia(self) -> np.ndarray:
        """Principal inertia (3,), kg m^2."""
        return np.array([self.ixx, self.iyy, self.izz])

    @property
    def rotor_positions_m(self) -> np.ndarray:
        """Rotor positions (4, 3) in the body frame, rows in action order."""
        h = self.rotor_spacing_m / 2.0
        pos = np.zeros((4, 3))
        pos[FL] = (h, h, 0.0)
        pos[FR] = (h, -h, 0.0)
        pos[RR] = (-h, -h, 0.0)
        pos[RL] = (-h, h, 0.0)
        return pos

    def packed(self) -> np.ndarray:
        """The parameter vector (N_PARAMS,) the numba kernels read."""
        out = np.empty(N_PARAMS)
        out[P_MASS] = self.mass_kg
        out[P_GRAVITY] = self.gravity_mps2
        out[P_IXX] = self.ixx
        out[P_IYY] = self.iyy
        out[P_IZZ] = self.izz
        out[P_TORQUE_RATIO] = self.torque_ratio_m
        out[P_ARM] = self.rotor_spacing_m
        return out

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def coerce(cls, value: VehicleParams | dict | None) -> VehicleParams:
        """``value`` as VehicleParams: None gives the defaults, a dict its fields by name."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            unknown = set(value) - {f.name for f in fields(cls)}
            if unknown:
                raise OptionError(
                    f"unknown vehicle parameter(s) {', '.join(sorted(unknown))}; "
                    f"VehicleParams takes {', '.join(f.name for f in fields(cls))}"
                )
            return cls(**value)
        raise OptionError(f"params must be a VehicleParams or a dict of its fields, got {value!r}")
