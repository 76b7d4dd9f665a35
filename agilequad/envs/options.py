"""The simulation's options: one frozen, validated dataclass that every env view passes.

:class:`SimOptions` holds what configures the simulation and the reward around a task (the
control rate, integrator, realism, action mode, histories, the speed-safety dial); the task's own
options are the task's (:mod:`agilequad.tasks.options`). Fields are declared with the tasks'
:func:`~agilequad.tasks.options.option` helper, so each carries its unit and description, and a
bad value fails with one line naming it when the object is built. ``make_batch``, ``QuadBatch``,
``QuadRotor``, the model files and the CLI all take their simulation keywords from here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from agilequad.dynamics.params import VehicleParams
from agilequad.dynamics.rigid_body import INTEGRATORS
from agilequad.dynamics.vehicles import ANY_VEHICLE, Airframe, airframe
from agilequad.envs.realism import Realism
from agilequad.errors import OptionError
from agilequad.tasks.options import option

DT_S = 0.05
"""Control step of every task by default (report): 20 Hz."""
ACTION_MODES = ("thrust", "ctbr", "command")
"""``thrust``: four motor thrusts, N (the report's); ``ctbr``: collective thrust, N, and body rates
p, q, r, rad/s, which an on-board rate loop turns into motor thrusts at ``rate_loop_hz``;
``command``: four normalised motor commands in [0, 1], which each drone's airframe turns into
thrust by its thrust curve (docs/vehicles.md), as a firmware does: the same action on any airframe."""
DEFAULT_ACTION_MODE = ACTION_MODES[0]
CTBR_MAX_RATES_RADPS = (15.0, 15.0, 5.0)
"""Default body-rate setpoint bounds of the ctbr mode, rad/s (roll, pitch, yaw): about 860 and
290 deg/s (option ``ctbr_max_rates_radps``; racing and freestyle rates reach 1800 deg/s)."""
RATE_LOOP_HZ = 500.0
"""Default rate of the ctbr mode's on-board rate loop (the physics substep then runs at least this fast)."""
DEFAULT_INTEGRATOR = "rk4"
DEFAULT_SUBSTEPS = 1
"""RK4 with one substep (20 Hz) keeps aggressive 2 s manoeuvres within 0.2 mm of a DOP853
reference (tests/test_physics.py)."""
MAX_BODY_RATE_RADPS = 35.0
"""Gyro-like limit (about 2000 °/s, what a MEMS gyro measures): beyond it an episode ends as a failure."""
DIAL_RANDOM = "random"
"""``aggressiveness="random"``: each drone draws its dial from U(0, 1) at every reset (training)."""


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _whole(value) -> bool:
    return _number(value) and int(value) == value


def dial_range(value) -> tuple[float, float] | None:
    """The speed-safety dial's (low, high) from the ``aggressiveness`` option, or None (no dial).

    A number in [0, 1] fixes it; ``"random"`` is U(0, 1); a pair ``[low, high]`` is U(low, high).
    """
    if value is None:
        return None
    if value == DIAL_RANDOM:
        return 0.0, 1.0
    pair = list(value) if isinstance(value, (list, tuple)) else [value, value]
    if len(pair) != 2 or not all(_number(v) and 0.0 <= v <= 1.0 for v in pair) or pair[0] > pair[1]:
        raise OptionError(
            f"aggressiveness must be a number in [0, 1], 'random' or a range [low, high] within it, got {value!r}"
        )
    return float(pair[0]), float(pair[1])


@dataclass(frozen=True)
class SimOptions:
    """Every simulation option, validated when built (``SimOptions(dt=0.02)``,
    ``SimOptions.split(env_kwargs)``). ``dt`` is the control step actually flown: given
    ``control_rate_hz``, it is ``1 / control_rate_hz``."""

    reward_variant: str = option("default", "the task's reward table (`report`: the report's, for flip, dive, slalom)")
    reward_weights: dict[str, float] | None = option(None, 'single weights over the variant, e.g. `{"crash": -2000}`')
    params: Any = option(
        None, "the vehicle (None: `VehicleParams()`, or a dict of its fields); one per drone for a batch"
    )
    dt: float = option(DT_S, "control step (or give `control_rate_hz`)", "s")
    integrator: str = option(DEFAULT_INTEGRATOR, "`rk4` or `euler`")
    substeps: int = option(DEFAULT_SUBSTEPS, "physics steps per control step")
    max_episode_steps: int | None = option(None, "time limit (truncation); None: the task's episode time × the control rate", "steps")  # fmt: skip
    max_body_rate_radps: float = option(MAX_BODY_RATE_RADPS, "gyro limit: a faster spin (or a state no longer finite) ends the episode as the task's failure", "rad/s")  # fmt: skip
    realism: Any = option(None, "the vehicle as it really flies, drawn per drone at every reset: a preset (`none`, `mild`, `realistic`, `hard`), a dict or a `Realism` ([robustness.md](robustness.md)); motor lag and latency are solved exactly in time")  # fmt: skip
    action_history: int = option(0, "append the last K commanded actions (4 K values, newest first: thrusts in N in action order, ctbr commands, or motor commands in [0, 1]) to the task's observation; at reset they are the hover command", "steps")  # fmt: skip
    action_mode: str = option(DEFAULT_ACTION_MODE, "`thrust` (four motor thrusts, N), `ctbr` (collective thrust and body rates through the on-board rate loop) or `command` (four normalised motor commands in [0, 1] through the airframe's thrust curve)")  # fmt: skip
    control_rate_hz: float | None = option(None, "control steps per second (None: 20); times stay in seconds ([Control rate](#control-rate))", "Hz")  # fmt: skip
    rate_loop_hz: float = option(RATE_LOOP_HZ, "rate of the ctbr mode's rate loop (its physics substep)", "Hz")
    ctbr_max_rates_radps: tuple[float, float, float] = option(CTBR_MAX_RATES_RADPS, "the ctbr mode's body-rate setpoint bounds (p, q, r)", "rad/s")  # fmt: skip
    observation_history: int = option(0, "then append the task's observations of the K steps before this one (K × the task's length, newest first), as the sensors saw them; at reset they are the first observation", "steps")  # fmt: skip
    observation_filters: tuple[float, ...] = option((), "then, for each time constant τ, an exponential moving average of the task's observation as the sensors saw it and of the commanded action (the task's length + 4 values per τ; each step it moves 1 − exp(−dt / τ) of the way to the newest); at reset the first observation and the hover command: a memory longer than a history, for the same few inputs", "s")  # fmt: skip
    aggressiveness: Any = option(None, "the speed-safety dial ([The speed-safety dial](#the-speed-safety-dial)): a number in [0, 1], `random` (U(0, 1) per drone at every reset) or a range `[low, high]`; appended as the last observation entry; flip, dive and slalom")  # fmt: skip
    fast_weights: dict[str, float] | None = option(None, "single weights of the dial's fast end over the task's, e.g. `{\"time\": -5}`")  # fmt: skip
    dial_narrows_realism: bool = option(False, "a training aid: at aggressiveness a, each deviation of `realism` from the ideal vehicle that a drone draws (vehicle, motors, latency, wind, gusts, noise) is scaled by 1 − a, so the dial's fast end learns the nominal vehicle and its safe end the whole spread; a pilot is always evaluated under the realism it is given, whole")  # fmt: skip
    vehicle: str | None = option(None, "the airframe ([vehicles.md](vehicles.md)): `report` (the report's 0.5 kg vehicle, ideal motors), `crazyflie` or `racer5`; its mass, inertia, rotors, thrust limit and motor lag (added to the realism's); `any`: each drone draws an airframe from the generalist's distribution at every reset (with `action_mode` `command`); None: `report`. `params` given as a dict changes single fields of it")  # fmt: skip
    airframe_observation: bool = option(False, "append the airframe as it flies this episode, realism's draw included (10 features: [Airframe features](#airframe-features)), before the dial's entry: privileged information, for a teacher that a pilot reading only its history then imitates")  # fmt: skip

    def __post_init__(self) -> None:
        if self.action_mode not in ACTION_MODES:
            raise OptionError(f"unknown action_mode {self.action_mode!r}; choose one of {', '.join(ACTION_MODES)}")
        rate = self.control_rate_hz
        if rate is not None:
            if not _number(rate) or not (1.0 <= rate <= 1000.0):
                raise OptionError(f"control_rate_hz must be a number of Hz in [1, 1000], got {rate!r}")
            if self.dt != DT_S and abs(self.dt * rate - 1.0) > 1e-9:
                raise OptionError(f"dt={self.dt!r} and control_rate_hz={rate!r} disagree; give one of them")
            object.__setattr__(self, "dt", 1.0 / float(rate))
        if not (_number(self.rate_loop_hz) and 0 < self.rate_loop_hz <= 10_000):
            raise OptionError(f"rate_loop_hz must be a number of Hz in (0, 10000], got {self.rate_loop_hz!r}")
        rates = tuple(self.ctbr_max_rates_radps) if isinstance(self.ctbr_max_rates_radps, (list, tuple)) else ()
        if len(rates) != 3 or not all(_number(r) and 0 < r <= 1000 for r in rates):
            raise OptionError(
                "ctbr_max_rates_radps must be three positive rates (p, q, r) in rad/s, "
                f"got {self.ctbr_max_rates_radps!r}"
            )
        object.__setattr__(self, "ctbr_max_rates_radps", tuple(float(r) for r in rates))
        for name in ("action_history", "observation_history"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise OptionError(f"{name} must be a whole number of steps >= 0, got {value!r}")
        filters = self.observation_filters
        positive = isinstance(filters, (list, tuple)) and all(
            _number(t) and math.isfinite(t) and t > 0 for t in filters
        )
        if not positive:
            raise OptionError(f"observation_filters must be a list of time constants in s (each > 0), got {filters!r}")
        object.__setattr__(self, "observation_filters", tuple(float(t) for t in filters))
        if self.integrator not in INTEGRATORS:
            raise OptionError(f"unknown integrator {self.integrator!r}; choose one of {', '.join(INTEGRATORS)}")
        if not _whole(self.substeps) or self.substeps < 1:
            raise OptionError(f"substeps must be a positive integer, got {self.substeps!r}")
        if not (_number(self.dt) and math.isfinite(self.dt) and self.dt > 0):
            raise OptionError(f"dt must be positive, got {self.dt!r}")
        if not (_number(self.max_body_rate_radps) and self.max_body_rate_radps > 0):
            raise OptionError(f"max_body_rate_radps must be positive, got {self.max_body_rate_radps!r}")
        steps = self.max_episode_steps
        if steps and not (_whole(steps) and steps >= 1):  # None or 0: the task's own length
            raise OptionError(f"max_episode_steps must be positive, got {steps!r}")
        object.__setattr__(self, "realism", Realism.coerce(self.realism))
        if self.vehicle == ANY_VEHICLE:
            if self.action_mode != "command":
                raise OptionError("vehicle='any' flies airframes of every size: give it action_mode='command'")
            if self.params is not None:
                raise OptionError("vehicle='any' draws each drone's airframe; it takes no params")
        else:
            airframe(self.vehicle)  # a bad name fails here, in one line
        if dial_range(self.aggressiveness) is None and self.dial_narrows_realism:
            raise OptionError("dial_narrows_realism needs the speed-safety dial (give aggressiveness)")
        for name in ("dial_narrows_realism", "airframe_observation"):
            if not isinstance(getattr(self, name), bool):
                raise OptionError(f"{name} must be true or false, got {getattr(self, name)!r}")

    # ------------------------------------------------------------------------------- building

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def split(cls, kwargs: Mapping[str, Any], base: SimOptions | None = None) -> tuple[SimOptions, dict[str, Any]]:
        """Env keyword arguments as (the simulation's options, over ``base``; the task's own)."""
        names = set(cls.names())
        sim = {k: v for k, v in kwargs.items() if k in names}
        rest = {k: v for k, v in kwargs.items() if k not in names}
        if base is None:
            return cls(**sim), rest
        return (base.replace(**sim) if sim else base), rest

    def replace(self, **changes: Any) -> SimOptions:
        """A copy with ``changes``; a new ``dt`` or ``control_rate_hz`` drops the other's value."""
        if "dt" in changes and "control_rate_hz" not in changes:
            changes["control_rate_hz"] = None
        if "control_rate_hz" in changes and "dt" not in changes:
            changes["dt"] = DT_S
        return replace(self, **changes)

    @property
    def ctbr(self) -> bool:
        return self.action_mode == "ctbr"

    @property
    def airframe(self) -> Airframe:
        """The airframe flown (``vehicle``; the report's by default; with ``any``, the nominal one
        a batch starts from before each drone draws its own)."""
        return airframe(None if self.vehicle == ANY_VEHICLE else self.vehicle)

    @property
    def vehicle_params(self) -> VehicleParams | list | None:
        """``params`` over the airframe's: with a ``vehicle``, None gives the airframe's rigid body
        and a dict changes single fields of it; without one, ``params`` as given."""
        if self.vehicle in (None, ANY_VEHICLE):
            return self.params
        base = self.airframe.params()
        if self.params is None:
            return base
        if isinstance(self.params, dict):
            return VehicleParams.coerce({**base.to_dict(), **self.params})
        return self.params

    @property
    def flown_realism(self) -> Realism:
        """``realism`` on the airframe: its motor time constants added to the realism's."""
        return self.realism.with_motor_lag(*self.airframe.motor_lag())

    @property
    def dial(self) -> tuple[float, float] | None:
        """(low, high) of the speed-safety dial, or None (no dial)."""
        return dial_range(self.aggressiveness)


SIM_KEYS = frozenset(SimOptions.names())
"""Env kwargs that configure the simulation (and the reward), not the task's own options."""
