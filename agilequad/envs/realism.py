"""How far the simulated vehicle is from the ideal one: parameter spread, motor lag, latency,
sensor noise, wind and drag, drawn per drone at every reset.

A :class:`Realism` holds a (low, high) range per quantity; a drone draws each uniformly from its
own generator at reset (so a batch equals N singles). ``low == high`` fixes a value (the
robustness conditions do that). Everything is off by default: ``Realism()`` is the ideal vehicle
and the env then runs the plain integrator. Presets: ``"none"``, ``"realistic"``, ``"hard"``; the
ranges and their sources are in docs/robustness.md.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from functools import cached_property
from typing import Any

import numba as nb
import numpy as np

from agilequad.dynamics.actuation import (
    A_DRAG,
    A_GAIN0,
    A_LATENCY,
    A_TAU_DOWN,
    A_TAU_UP,
    N_ACTUATION,
    lag_row,
    lag_table,
)
from agilequad.dynamics.params import P_ARM, P_GRAVITY, P_IXX, P_IYY, P_IZZ, P_MASS, P_TORQUE_RATIO
from agilequad.errors import OptionError

Range = tuple[float, float]


@dataclass(frozen=True)
class Realism:
    """Ranges (low, high) drawn uniformly per drone at reset; scales multiply the nominal vehicle."""

    mass_scale: Range = (1.0, 1.0)
    """Mass (payload, battery) relative to nominal; the motors stay the same, so thrust-to-weight falls with it."""
    inertia_scale: Range = (1.0, 1.0)
    """Each principal inertia, drawn per axis."""
    arm_scale: Range = (1.0, 1.0)
    """Rotor spacing L."""
    torque_scale: Range = (1.0, 1.0)
    """Yaw torque coefficient k."""
    motor_gain: Range = (1.0, 1.0)
    """Thrust delivered per newton commanded, drawn per motor (battery sag, worn propellers)."""
    motor_tau_up_s: Range = (0.0, 0.0)
    """First-order motor time constant while thrust rises, s (0: instant)."""
    motor_tau_down_s: Range = (0.0, 0.0)
    """... while it falls, s."""
    latency_s: Range = (0.0, 0.0)
    """Delay from command to motor, s, at physics-substep resolution."""
    wind_mps2: Range = (0.0, 0.0)
    """Constant wind force per unit mass, m/s^2, from a random horizontal direction per episode."""
    gust_mps2: float = 0.0
    """Standard deviation of gusts (Ornstein-Uhlenbeck, 3 axes), m/s^2."""
    gust_tau_s: float = 1.0
    """Correlation time of the gusts, s."""
    drag_per_s: Range = (0.0, 0.0)
    """Linear drag: acceleration -drag * v, 1/s."""
    noise_position_m: Range = (0.0, 0.0)
    """Std of white position noise in the observation, per axis."""
    noise_velocity_mps: Range = (0.0, 0.0)
    noise_attitude_deg: Range = (0.0, 0.0)
    """Std of a random rotation applied to the observed attitude, per body axis, degrees."""
    noise_rate_radps: Range = (0.0, 0.0)
    nominal_share: float = 0.0
    """Share of the drones that fly the nominal vehicle at a reset, none of the ranges drawn (a
    training mixture, so that a pilot trained under the ranges also meets the vehicle as built);
    each drone decides with one more draw of its generator, after the rest, only when this is
    above 0, so that a seed's flight is the same without it."""
    physics_hz: float = 20.0
    """Least physics substep rate when any actuation effect (lag, latency) is on. Motor lag and
    latency are solved exactly in time within a substep, so one RK4 step per 20 Hz control step
    is as accurate as the ideal vehicle's (docs/robustness.md)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, tuple):
                if len(value) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in value):
                    raise OptionError(f"realism {f.name} must be a (low, high) pair of numbers, got {value!r}")
                lo, hi = value
                if lo > hi or lo < 0 or (f.name.endswith("scale") or f.name == "motor_gain") and lo <= 0:
                    raise OptionError(f"realism {f.name} must be 0 <= low <= high (scales > 0), got {value!r}")
            elif not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise OptionError(f"realism {f.name} must be a finite number >= 0, got {value!r}")
        if self.nominal_share > 1:
            raise OptionError(f"realism nominal_share must be a share in [0, 1], got {self.nominal_share!r}")
        if self.physics_hz <= 0 or self.gust_tau_s <= 0:
            raise OptionError("realism physics_hz and gust_tau_s must be positive")

    @cached_property  # frozen: worked out once (reset asks at every call)
    def enabled(self) -> bool:
        return self != Realism()

    @cached_property
    def actuated(self) -> bool:
        """Needs the actuated integrator (anything but sensor noise)."""
        sensing = {f.name: getattr(Realism(), f.name) for f in fields(self) if f.name.startswith("noise_")}
        return replace(self, **sensing) != Realism()

    @cached_property
    def noisy(self) -> bool:
        return any(getattr(self, f.name) != (0.0, 0.0) for f in fields(self) if f.name.startswith("noise_"))

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    def with_motor_lag(self, tau_up_s: float, tau_down_s: float) -> Realism:
        """This realism on an airframe whose own motors lag by ``tau_up_s`` / ``tau_down_s``: the
        drawn time constants are the airframe's plus this realism's (docs/vehicles.md)."""
        if tau_up_s == 0.0 and tau_down_s == 0.0:
            return self
        up, down = self.motor_tau_up_s, self.motor_tau_down_s
        return replace(
            self,
            motor_tau_up_s=(up[0] + tau_up_s, up[1] + tau_up_s),
            motor_tau_down_s=(down[0] + tau_down_s, down[1] + tau_down_s),
        )

    @classmethod
    def coerce(cls, value: Realism | str | dict | None) -> Realism:
        """A Realism from itself, a preset name, or a dict (a ``"preset"`` key plus changes)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if isinstance(value, str):
            if value not in PRESETS:
                raise OptionError(f"unknown realism preset {value!r}; choose one of {', '.join(PRESETS)}")
            return PRESETS[value]
        if isinstance(value, dict):
            value = dict(value)
            base = cls.coerce(value.pop("preset", "none"))
            known = {f.name for f in fields(cls)}
            unknown = set(value) - known
            if unknown:
                raise OptionError(
                    f"unknown realism field(s) {', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}"
                )
            return replace(base, **{k: tuple(v) if isinstance(v, list) else v for k, v in value.items()})
        raise OptionError(f"realism must be a preset name, a dict or a Realism, got {value!r}")


def fixed(**values: float) -> Realism:
    """A Realism with fixed values (low == high), e.g. ``fixed(mass_scale=1.15)``."""
    out = {}
    for name, value in values.items():
        out[name] = value if name in ("gust_mps2", "gust_tau_s", "physics_hz") else (float(value), float(value))
    return Realism(**out)


PRESETS: dict[str, Realism] = {
    "none": Realism(),
    # A 0.5 kg quadrotor as it flies (docs/robustness.md has the sources): payload and battery
    # spread, motors of 20-40 ms, 0-25 ms from command to motor, a sagging battery, an IMU and
    # estimator of a few cm / cm/s / degree, and a breeze.
    "realistic": Realism(
        mass_scale=(0.8, 1.2),
        inertia_scale=(0.8, 1.4),
        arm_scale=(0.95, 1.05),
        torque_scale=(0.8, 1.2),
        motor_gain=(0.85, 1.05),
        motor_tau_up_s=(0.01, 0.04),
        motor_tau_down_s=(0.01, 0.06),
        latency_s=(0.0, 0.025),
        wind_mps2=(0.0, 1.2),
        gust_mps2=0.2,
        drag_per_s=(0.0, 0.1),
        noise_position_m=(0.0, 0.03),
        noise_velocity_mps=(0.0, 0.07),
        noise_attitude_deg=(0.0, 1.5),
        noise_rate_radps=(0.0, 0.07),
    ),
    # Half of "realistic" everywhere: a step between the ideal vehicle and the real one for
    # training curricula.
    "mild": Realism(
        mass_scale=(0.9, 1.1),
        inertia_scale=(0.9, 1.2),
        arm_scale=(0.975, 1.025),
        torque_scale=(0.9, 1.1),
        motor_gain=(0.925, 1.025),
        motor_tau_up_s=(0.005, 0.02),
        motor_tau_down_s=(0.005, 0.03),
        latency_s=(0.0, 0.0125),
        wind_mps2=(0.0, 0.6),
        gust_mps2=0.1,
        drag_per_s=(0.0, 0.05),
        noise_position_m=(0.0, 0.015),
        noise_velocity_mps=(0.0, 0.035),
        noise_attitude_deg=(0.0, 0.75),
        noise_rate_radps=(0.0, 0.035),
    ),
    "hard": Realism(
        mass_scale=(0.7, 1.3),
        inertia_scale=(0.7, 1.6),
        arm_scale=(0.9, 1.1),
        torque_scale=(0.7, 1.3),
        motor_gain=(0.75, 1.05),
        motor_tau_up_s=(0.02, 0.06),
        motor_tau_down_s=(0.02, 0.1),
        latency_s=(0.0, 0.04),
        wind_mps2=(0.0, 2.0),
        gust_mps2=0.5,
        drag_per_s=(0.0, 0.2),
        noise_position_m=(0.0, 0.05),
        noise_velocity_mps=(0.0, 0.1),
        noise_attitude_deg=(0.0, 2.0),
        noise_rate_radps=(0.0, 0.1),
    ),
}

_RANGED = (
    "mass_scale", "arm_scale", "torque_scale", "motor_tau_up_s", "motor_tau_down_s", "latency_s", "wind_mps2",
    "drag_per_s", "noise_position_m", "noise_velocity_mps", "noise_attitude_deg", "noise_rate_radps",
)  # fmt: skip
N_DRAWS = len(_RANGED) + 3 + 4 + 1 + 1  # + inertia per axis, gain per motor, wind direction, stream seed


class RealismState:
    """Per-drone arrays of a batch flying ``realism`` (all drone-first)."""

    def __init__(
        self,
        realism: Realism,
        n: int,
        dt: float,
        nominal_packed: np.ndarray,
        min_substeps: int = 1,
        motor_lag: tuple[float, float] = (0.0, 0.0),
    ):
        self.realism = realism
        # The nominal vehicle's value of each draw column (the dial's narrowing moves towards it):
        # the ideal vehicle's, with the airframe's own motor lag.
        self._ideal = _IDEAL.copy()
        self._ideal[[_TAU_UP, _TAU_DOWN]] = motor_lag
        self.substeps = max(min_substeps, round(realism.physics_hz * dt) if realism.actuated else 1)
        self.history = np.zeros((n, int(realism.latency_s[1] / dt + 1e-9) + 2, 4))  # (N, H, 4) commands, newest first
        self.motors = np.zeros((n, 4))  # (N, 4) N, actual motor thrusts
        self.actuation = np.zeros((n, N_ACTUATION))  # (N, A) gains, time constants, latency, drag
        self.actuation[:, A_GAIN0 : A_GAIN0 + 4] = 1.0
        self.dt = dt
        self.lags = lag_table(self.actuation, dt, self.substeps)  # (N, N_LAG) fixed per episode
        self.wind = np.zeros((n, 3))  # (N, 3) m/s^2 constant wind
        self.gusts = np.zeros((n, 3))  # (N, 3) m/s^2 gust state
        self.accel = np.zeros((n, 3))  # (N, 3) m/s^2 wind + gusts this step
        self.sigma = np.zeros((n, 4))  # (N, 4) noise std: position, velocity, attitude (rad), rates
        self.gust_sigma = np.full(n, realism.gust_mps2)
        self.gust_tau = np.full(n, realism.gust_tau_s)
        self.rng_state = np.zeros(n, dtype=np.uint64)  # (N,) per-drone noise stream
        self.sensed = np.zeros((n, 13))  # (N, 13) the states as the sensors see them
        self._nominal = np.tile(np.asarray(nominal_packed, dtype=np.float64), (n, 1))  # (N, P) each drone's nominal
        self._base_lag = np.zeros((n, 2))  # (N, 2) s, each drone's own motor lag (rising, falling), added to the draws
        # Columns of the reset draws: the ranged values, inertia per axis, gain per motor (then the
        # wind's heading and the noise stream's seed).
        bounds = [getattr(realism, name) for name in _RANGED] + [realism.inertia_scale] * 3 + [realism.motor_gain] * 4
        self._low = np.array([lo for lo, _ in bounds])
        self._span = np.array([hi - lo for lo, hi in bounds])

    def set_nominal(self, idx: np.ndarray, packed: np.ndarray, motor_lag: np.ndarray) -> None:
        """Drones ``idx`` fly airframes of their own: their nominal vehicles (n, P) and motor lags
        (n, 2), which this episode's draws are taken around."""
        self._nominal[idx] = packed
        self._base_lag[idx] = motor_lag

    def draw(self, rngs) -> np.ndarray:
        """Each drone's uniform draws (n, N_DRAWS), one generator call per drone."""
        return np.array([rng.random(N_DRAWS) for rng in rngs]).reshape(len(rngs), N_DRAWS)

    def apply(
        self, u: np.ndarray, idx: np.ndarray, packed: np.ndarray, hover: np.ndarray, narrow: np.ndarray | None = None
    ) -> None:
        """Drones ``idx``'s vehicle and disturbances from their draws ``u``; writes their rows of
        ``packed`` (N, P). ``narrow`` (n,) in [0, 1] scales each drawn deviation from the nominal
        vehicle (and the gusts) by 1 - narrow: 1 flies the nominal vehicle (the ideal one, with
        the airframe's own motor lag)."""
        # The last draw seeds the drone's noise stream (53 random bits).
        seeds = (u[:, -1] * 2.0**53).astype(np.uint64) + np.uint64(1)
        d = self._low + self._span * u[:, : len(self._low)]  # (n, 19) every ranged value at once
        if narrow is not None:
            keep = (1.0 - np.asarray(narrow, dtype=np.float64))[:, None]
            d = self._ideal + keep * (d - self._ideal)
            self.gust_sigma[idx] = self.realism.gust_mps2 * keep[:, 0]
        heading = 2.0 * np.pi * u[:, N_DRAWS - 2]
        _apply_draws(
            d, seeds, np.cos(heading), np.sin(heading), np.asarray(idx, dtype=np.int64), self._nominal, self._base_lag,
            packed, hover, self.actuation, self.lags, self.wind, self.gusts, self.sigma, self.rng_state, self.motors,
            self.history, self.dt, self.substeps,
        )  # fmt: skip

    def sample(self, rngs, idx: np.ndarray, packed: np.ndarray, hover: np.ndarray) -> None:
        """Draw drones ``idx``'s vehicle and disturbances; writes their rows of ``packed`` (N, P)."""
        self.apply(self.draw(rngs), idx, packed, hover)


# Columns of the reset draws (RealismState.sample): the ranged values (by name), then the inertia
# per axis and the gain per motor.
(_MASS, _ARM, _TORQUE, _TAU_UP, _TAU_DOWN, _LATENCY, _WIND, _DRAG, _NOISE_P, _NOISE_V, _NOISE_A, _NOISE_R) = (
    _RANGED.index(name)
    for name in ("mass_scale", "arm_scale", "torque_scale", "motor_tau_up_s", "motor_tau_down_s", "latency_s",
                 "wind_mps2", "drag_per_s", "noise_position_m", "noise_velocity_mps", "noise_attitude_deg",
                 "noise_rate_radps")
)  # fmt: skip
_INERTIA0, _GAIN0 = len(_RANGED), len(_RANGED) + 3
# The ideal vehicle's value of each draw column: scales and gains 1, lags, latency, wind, drag and noise 0.
_IDEAL = np.array([1.0 if name.endswith("_scale") else 0.0 for name in _RANGED] + [1.0] * 7)


@nb.njit(cache=True)
def _apply_draws(d, seeds, cos_h, sin_h, idx, nominal, base_lag, packed, hover, actuation, lags, wind, gusts, sigma,
                 rng_state, motors, history, dt, substeps):  # fmt: skip
    """Drones ``idx``'s vehicle, actuation, wind, noise and stream from their draws ``d`` (n, 19)."""
    for r in range(idx.shape[0]):
        i = idx[r]
        v = d[r]
        p = packed[i]
        for j in range(nominal.shape[1]):
            p[j] = nominal[i, j]
        p[P_MASS] *= v[_MASS]
        p[P_IXX] *= v[_INERTIA0]
        p[P_IYY] *= v[_INERTIA0 + 1]
        p[P_IZZ] *= v[_INERTIA0 + 2]
        p[P_ARM] *= v[_ARM]
        p[P_TORQUE_RATIO] *= v[_TORQUE]
        hover[i] = p[P_MASS] * p[P_GRAVITY] / 4.0
        act = actuation[i]
        act[:] = 0.0
        for j in range(4):
            act[A_GAIN0 + j] = v[_GAIN0 + j]
        act[A_TAU_UP] = v[_TAU_UP] + base_lag[i, 0]
        act[A_TAU_DOWN] = v[_TAU_DOWN] + base_lag[i, 1]
        act[A_LATENCY] = v[_LATENCY]
        act[A_DRAG] = v[_DRAG]
        lag_row(act, dt, substeps, lags[i])
        wind[i, 0] = cos_h[r] * v[_WIND]
        wind[i, 1] = sin_h[r] * v[_WIND]
        wind[i, 2] = 0.0
        gusts[i, :] = 0.0
        sigma[i, 0] = v[_NOISE_P]
        sigma[i, 1] = v[_NOISE_V]
        sigma[i, 2] = v[_NOISE_A] * (math.pi / 180.0)
        sigma[i, 3] = v[_NOISE_R]
        rng_state[i] = seeds[r]
        # Motors spin at the drone's own hover thrust, and the command history says so too.
        for j in range(4):
            motors[i, j] = hover[i]
            for k in range(history.shape[1]):
                history[i, k, j] = hover[i] / act[A_GAIN0 + j]
