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


def curve_command(curves: np.ndarray, thrust_n: np.ndarray) -> np.ndarray:
    """The command u at which thrust curves ``curves`` (..., 3) of c0, c1, c2 give ``thrust_n``
    (...): the root of c0 + c1 u + c2 u^2 = thrust (no clipping)."""
    c0, c1, c2 = np.moveaxis(np.asarray(curves, dtype=np.float64), -1, 0)
    target = np.asarray(thrust_n, dtype=np.float64) - c0
    quadratic = c2 > 0.0
    root = np.sqrt(np.maximum(c1 * c1 + 4.0 * c2 * target, 0.0))
    return np.where(quadratic, (root - c1) / np.where(quadratic, 2.0 * c2, 1.0), target / np.where(c1 > 0.0, c1, 1.0))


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
        t = np.clip(np.asarray(thrust_n, dtype=np.float64), self.thrust(0.0), self.max_thrust_n)
        return curve_command(np.asarray(self.thrust_curve), t)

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
            "mass_kg": round(float(self.mass_kg), 5),
            "arm_m": round(float(self.arm_m), 5),
            "thrust_to_weight": round(self.thrust_to_weight, 3),
            "max_thrust_per_motor_n": round(self.max_thrust_n, 5),
            "motor_tau_up_s": float(self.motor_tau_up_s),
            "motor_tau_down_s": float(self.motor_tau_down_s),
            "max_body_rate_radps": self.max_body_rate_radps,
            "size_m": round(float(self.size_m), 4),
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
ANY_VEHICLE = "any"
"""``vehicle="any"``: every drone draws its airframe from :data:`GENERALIST` at every reset."""


AIRFRAME_FEATURES = (
    "log(mass / 0.2 kg)",
    "thrust-to-weight",
    "log(inertia / (mass arm^2))",
    "Izz / Ixx",
    "log(arm / 0.1 m)",
    "yaw torque ratio / 0.015 m",
    "rising motor time constant / 0.1 s",
    "falling motor time constant / 0.1 s",
    "latency / 0.025 s",
    "quadratic share of the thrust curve",
)
"""The entries of the ``airframe_observation`` (docs/conventions.md), in order."""
N_AIRFRAME_FEATURES = len(AIRFRAME_FEATURES)


def airframe_features(mass, thrust_to_weight, inertia_k, izz_over_ixx, arm, torque_ratio, lag, latency, quadratic):
    """The airframe features (n, 10) of :data:`AIRFRAME_FEATURES` from per-drone arrays (n,)
    (``lag`` (n, 2): rising and falling motor time constants, s), each of order one."""
    return np.stack([
        np.log(mass / 0.2), thrust_to_weight, np.log(inertia_k), izz_over_ixx, np.log(arm / 0.1),
        torque_ratio / 0.015, lag[:, 0] / 0.1, lag[:, 1] / 0.1, latency / 0.025, quadratic,
    ], axis=1)  # fmt: skip


@dataclass(frozen=True)
class AirframeDistribution:
    """Airframes of every size, scaled consistently (docs/vehicles.md): mass log-uniform; the
    arm grows with mass as through the Crazyflie and the 5-inch racer (arm ∝ m^0.442), times a
    spread; inertia k m arm^2 with k log-uniform; thrust-to-weight, yaw torque ratio, motor time
    constant and the thrust curve's shape (T(u) = T_max (α u^2 + (1 - α) u)) uniform."""

    mass_kg: tuple[float, float] = (0.025, 1.5)
    thrust_to_weight: tuple[float, float] = (1.7, 6.0)
    arm_spread: tuple[float, float] = (0.8, 1.25)
    inertia_k: tuple[float, float] = (0.2, 1.4)
    izz_over_ixx: tuple[float, float] = (1.5, 2.0)
    torque_ratio_m: tuple[float, float] = (0.005, 0.025)
    motor_tau_s: tuple[float, float] = (0.02, 0.1)
    quadratic_share: tuple[float, float] = (0.5, 1.0)

    N_DRAWS = 9

    def airframe(self, u: np.ndarray) -> Airframe:
        """The airframe of 9 uniform draws ``u`` in [0, 1)."""

        def uniform(r, x):
            return r[0] + (r[1] - r[0]) * x

        def log_uniform(r, x):
            return math.exp(uniform((math.log(r[0]), math.log(r[1])), x))

        mass = log_uniform(self.mass_kg, u[0])
        arm = 0.0396 * (mass / 0.027) ** 0.442 * uniform(self.arm_spread, u[1])
        ixx = log_uniform(self.inertia_k, u[2]) * mass * arm * arm
        iyy = ixx * uniform((0.9, 1.1), u[3])
        izz = ixx * uniform(self.izz_over_ixx, u[4])
        t_max = uniform(self.thrust_to_weight, u[5]) * mass * GRAVITY_MPS2 / 4.0
        share = uniform(self.quadratic_share, u[6])
        tau = uniform(self.motor_tau_s, u[7])
        return Airframe(
            name="any", description="drawn from the generalist's distribution", mass_kg=mass,
            inertia_kgm2=(ixx, iyy, izz), rotor_spacing_m=arm * math.sqrt(2.0),
            thrust_curve=(0.0, t_max * (1.0 - share), t_max * share),
            torque_ratio_m=uniform(self.torque_ratio_m, u[8]), motor_tau_up_s=tau, motor_tau_down_s=tau,
            max_body_rate_radps=35.0, propeller_radius_m=0.6 * arm,
        )  # fmt: skip

    def at(self, name: str, description: str, mass_kg: float, thrust_to_weight: float, inertia_k: float,
           motor_tau_s: float, arm_spread: float = 1.0, quadratic_share: float = 0.75,
           torque_ratio_m: float = 0.015) -> Airframe:  # fmt: skip
        """The airframe of the distribution's rules at these values (Iyy = Ixx, Izz = 1.75 Ixx)."""

        def inverse(r, x):
            return (x - r[0]) / (r[1] - r[0])

        def log_inverse(r, x):
            return math.log(x / r[0]) / math.log(r[1] / r[0])

        u = np.array([
            log_inverse(self.mass_kg, mass_kg), inverse(self.arm_spread, arm_spread),
            log_inverse(self.inertia_k, inertia_k), 0.5, 0.5, inverse(self.thrust_to_weight, thrust_to_weight),
            inverse(self.quadratic_share, quadratic_share), inverse(self.motor_tau_s, motor_tau_s),
            inverse(self.torque_ratio_m, torque_ratio_m),
        ])  # fmt: skip
        a = self.airframe(u)
        return Airframe(**{**{f: getattr(a, f) for f in a.__dataclass_fields__}, "name": name,
                           "description": description})  # fmt: skip


GENERALIST = AirframeDistribution()

HELD_OUT: dict[str, Airframe] = {
    a.name: a
    for a in (
        GENERALIST.at("held-out-micro", "35 g, thrust-to-weight 1.8, slow motors (90 ms)", 0.035, 1.8, 0.3, 0.09),
        GENERALIST.at("held-out-whoop", "80 g, thrust-to-weight 3, 30 ms motors", 0.08, 3.0, 0.6, 0.03, 0.85),
        GENERALIST.at("held-out-250", "300 g, thrust-to-weight 4.5, 40 ms motors", 0.3, 4.5, 0.5, 0.04),
        GENERALIST.at(
            "held-out-camera", "1 kg, thrust-to-weight 2.2, 80 ms motors, heavy inertia", 1.0, 2.2, 1.2, 0.08, 1.2
        ),
        GENERALIST.at("held-out-heavy-racer", "1.4 kg, thrust-to-weight 5.5, 25 ms motors", 1.4, 5.5, 0.3, 0.025),
    )
}
"""Five airframes of the distribution's rules the generalist never trained on (a drawn airframe
equals one of them with probability 0); with the three presets, what it is judged on."""


def airframe(name: str | Airframe | None) -> Airframe:
    """The airframe called ``name`` (None: the report's)."""
    if name is None:
        return VEHICLES[DEFAULT_VEHICLE]
    if isinstance(name, Airframe):
        return name
    if isinstance(name, str) and name in HELD_OUT:
        return HELD_OUT[name]
    if not isinstance(name, str) or name not in VEHICLES:
        raise OptionError(f"unknown vehicle {name!r}; choose one of {', '.join(VEHICLES)}, any or a held-out airframe")
    return VEHICLES[name]
