"""Airframes: the report's vehicle, a Crazyflie 2.x and a 5-inch-class racer, one typed object each.

An :class:`Airframe` holds what a published model of a real quadrotor says: mass, inertia, rotor
positions, the thrust curve from the firmware's normalised motor command to thrust (thrust grows
with rotor speed squared, and the command sets rotor speed), the yaw torque per newton, the motor
time constants, the thrust limit, the gyro's body-rate limit and the size. Every number cites its
source in docs/vehicles.md.

The simulator flies an airframe through two things it already has: :meth:`Airframe.params` (the
rigid body and thrust limit, a :class:`~agilequad.dynamics.params.VehicleParams`) and the motors'
first-order lag of the realism model (:meth:`Airframe.motor_lag`), which the env adds to whatever
realism it is given. The env option is ``vehicle="report" | "crazyflie" | "racer5"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agilequad.dynamics.params import VehicleParams
from agilequad.errors import OptionError

GRAVITY_MPS2 = 9.81


@dataclass(frozen=True)
class Airframe:
    """A quadrotor in X configuration, SI units. Rotor i sits at (±L/2, ±L/2) in the body frame
    (L: ``rotor_spacing_m``, the distance between adjacent rotors; the arm, centre to rotor, is
    L / √2), in the action order of docs/conventions.md."""

    name: str
    description: str
    mass_kg: float
    inertia_kgm2: tuple[float, float, float]
    """Principal inertia (Ixx, Iyy, Izz) about the body axes."""
    rotor_spacing_m: float
    thrust_curve: tuple[float, float, float]
    """(c0, c1, c2): one motor's static thrust in N at normalised command u in [0, 1] is
    c0 + c1 u + c2 u^2 (u is the firmware's motor command over its range; thrust ∝ rotor speed^2)."""
    torque_ratio_m: float
    """Yaw reaction torque per newton of thrust (k_Q / k_T), m."""
    motor_tau_up_s: float
    """First-order time constant of a motor's thrust while it rises (0: instant)."""
    motor_tau_down_s: float
    """... while it falls."""
    max_body_rate_radps: float
    """The gyro's measuring range: a faster spin ends an episode as a failure."""
    propeller_radius_m: float
    """For rendering and the collision size."""
    command_max: int = 0
    """The firmware's full-scale motor command (the Crazyflie's 16-bit PWM: 65535; 0: none)."""
    sources: dict[str, str] = field(default_factory=dict, compare=False)
    """Where each number comes from (field name -> citation key of docs/vehicles.md)."""

    def __post_init__(self) -> None:
        numbers = [self.mass_kg, *self.inertia_kgm2, self.rotor_spacing_m, self.torque_ratio_m,
                   self.max_body_rate_radps, self.propeller_radius_m]  # fmt: skip
        if not all(math.isfinite(v) and v > 0 for v in numbers):
            raise OptionError(f"airframe {self.name!r}: mass, inertia, sizes and ratios must be positive")
        if self.motor_tau_up_s < 0 or self.motor_tau_down_s < 0:
            raise OptionError(f"airframe {self.name!r}: motor time constants must be >= 0")
        if self.max_thrust_n <= self.hover_thrust_n:
            raise OptionError(f"airframe {self.name!r}: its motors cannot lift it (thrust-to-weight <= 1)")

    # ------------------------------------------------------------------------- derived

    @property
    def hover_thrust_n(self) -> float:
        """Thrust per motor that balances gravity, m g / 4."""
        return self.mass_kg * GRAVITY_MPS2 / 4.0

    @property
    def max_thrust_n(self) -> float:
        """One motor's thrust at full command."""
        return float(self.thrust(1.0))

    @property
    def thrust_to_weight(self) -> float:
        return 4.0 * self.max_thrust_n / (self.mass_kg * GRAVITY_MPS2)

    @property
    def arm_m(self) -> float:
        """Centre to rotor."""
        return self.rotor_spacing_m / math.sqrt(2.0)

    @property
    def size_m(self) -> float:
        """Tip-to-tip width across two diagonal rotors: 2 (arm + propeller radius)."""
        return 2.0 * (self.arm_m + self.propeller_radius_m)

    def thrust(self, command: np.ndarray | float) -> np.ndarray:
        """Thrust, N, of one motor at normalised command(s) in [0, 1] (the thrust curve)."""
        u = np.clip(np.asarray(command, dtype=np.float64), 0.0, 1.0)
        c0, c1, c2 = self.thrust_curve
        return np.maximum(0.0, c0 + u * (c1 + c2 * u))  # a motor does not pull

    def command(self, thrust_n: np.ndarray | float) -> np.ndarray:
        """The normalised command in [0, 1] that gives ``thrust_n`` (the thrust curve inverted,
        clipped to what the motor can do)."""
        c0, c1, c2 = self.thrust_curve
        t = np.clip(np.asarray(thrust_n, dtype=np.float64), self.thrust(0.0), self.max_thrust_n)
        if c2 == 0.0:
            return (t - c0) / c1
        return (-c1 + np.sqrt(c1 * c1 + 4.0 * c2 * (t - c0))) / (2.0 * c2)

    def params(self) -> VehicleParams:
        """The rigid body and thrust limit the simulator flies."""
        ixx, iyy, izz = self.inertia_kgm2
        return VehicleParams(
            mass_kg=self.mass_kg, gravity_mps2=GRAVITY_MPS2, ixx=ixx, iyy=iyy, izz=izz,
            torque_ratio_m=self.torque_ratio_m, rotor_spacing_m=self.rotor_spacing_m,
            max_thrust_factor=self.max_thrust_n / self.hover_thrust_n,
        )  # fmt: skip

    def motor_lag(self) -> tuple[float, float]:
        """(rising, falling) motor time constants, s, that the env adds to the realism's."""
        return self.motor_tau_up_s, self.motor_tau_down_s

    def summary(self) -> dict[str, float | str]:
        """The numbers a reader compares airframes by (docs/vehicles.md's table)."""
        return {
            "vehicle": self.name,
            "mass_kg": self.mass_kg,
            "arm_m": round(self.arm_m, 5),
            "thrust_to_weight": round(self.thrust_to_weight, 3),
            "max_thrust_per_motor_n": round(self.max_thrust_n, 5),
            "motor_tau_up_s": self.motor_tau_up_s,
            "motor_tau_down_s": self.motor_tau_down_s,
            "max_body_rate_radps": self.max_body_rate_radps,
            "size_m": round(self.size_m, 4),
        }


def _report() -> Airframe:
    v = VehicleParams()
    hover = v.hover_thrust_n
    return Airframe(
        name="report",
        description="the report's 0.5 kg quadrotor (its Table 1); no real airframe; ideal motors",
        mass_kg=v.mass_kg,
        inertia_kgm2=(v.ixx, v.iyy, v.izz),
        rotor_spacing_m=v.rotor_spacing_m,
        # Thrust proportional to command up to the report's limit of 3 x hover: u = F / F_max.
        thrust_curve=(0.0, v.max_thrust_factor * hover, 0.0),
        torque_ratio_m=v.torque_ratio_m,
        motor_tau_up_s=0.0,
        motor_tau_down_s=0.0,
        max_body_rate_radps=35.0,
        propeller_radius_m=0.0635,
        sources={"*": "report"},
    )


VEHICLES: dict[str, Airframe] = {
    "report": _report(),
    # Crazyflie 2.1 as identified for learning-to-fly / RAPTOR (rl-tools' l2f model, which flies the
    # real one); docs/vehicles.md compares it with gym-pybullet-drones' cf2x and Förster's thesis.
    "crazyflie": Airframe(
        name="crazyflie",
        description="Bitcraze Crazyflie 2.1, 27 g, brushed 7 mm motors, 45 mm propellers",
        mass_kg=0.027,
        inertia_kgm2=(1.029e-5, 1.105e-5, 2.005e-5),
        rotor_spacing_m=0.056,
        thrust_curve=(0.0, 0.0, 0.1302),
        torque_ratio_m=0.005964552,
        motor_tau_up_s=0.072,
        motor_tau_down_s=0.072,
        max_body_rate_radps=35.0,
        propeller_radius_m=0.0231,
        command_max=65535,
        sources={
            "mass_kg": "l2f",
            "inertia_kgm2": "l2f",
            "rotor_spacing_m": "l2f",
            "thrust_curve": "l2f",
            "torque_ratio_m": "forster",
            "motor_tau_up_s": "l2f",
            "motor_tau_down_s": "l2f",
            "max_body_rate_radps": "bmi088",
            "propeller_radius_m": "cf2x",
            "command_max": "cf-firmware",
        },
    ),
    # The quadrotor model of Flightmare (Song et al. 2020), the simulator of the RL racing papers,
    # with its rotor-speed limit of 2000 rad/s: 0.73 kg, arm 0.17 m, thrust-to-weight 6.3.
    "racer5": Airframe(
        name="racer5",
        description="5-inch-class racing quadrotor: Flightmare's model, 0.73 kg, arm 0.17 m",
        mass_kg=0.73,
        inertia_kgm2=(0.73 / 12.0 * 0.17**2 * 4.5, 0.73 / 12.0 * 0.17**2 * 4.5, 0.73 / 12.0 * 0.17**2 * 7.0),
        rotor_spacing_m=0.17 * math.sqrt(2.0),
        # Flightmare's thrust map T(w) = 1.3298e-6 w^2 + 3.8361e-3 w - 1.7690 (w rad/s), written in
        # u = w / 2000 and cut at 0 below the speed where it crosses zero (the motors' idle).
        thrust_curve=(-1.7689986848125325, 0.0038360810526746033 * 2000.0, 1.3298253500372892e-06 * 2000.0**2),
        torque_ratio_m=0.016,
        motor_tau_up_s=0.05,
        motor_tau_down_s=0.05,
        max_body_rate_radps=35.0,
        propeller_radius_m=0.0635,
        sources={
            "mass_kg": "flightmare",
            "inertia_kgm2": "flightmare",
            "rotor_spacing_m": "flightmare",
            "thrust_curve": "flightmare",
            "torque_ratio_m": "flightmare",
            "motor_tau_up_s": "flightmare",
            "motor_tau_down_s": "flightmare",
            "max_body_rate_radps": "gyro-2000",
            "propeller_radius_m": "5-inch",
        },
    ),
}
DEFAULT_VEHICLE = "report"


def airframe(name: str | Airframe | None) -> Airframe:
    """The airframe called ``name`` (None: the report's)."""
    if name is None:
        return VEHICLES[DEFAULT_VEHICLE]
    if isinstance(name, Airframe):
        return name
    if not isinstance(name, str) or name not in VEHICLES:
        raise OptionError(f"unknown vehicle {name!r}; choose one of {', '.join(VEHICLES)}")
    return VEHICLES[name]
