"""Classical controllers as pilots: the interface every tool takes where it takes a trained pilot.

A controller is written for the batch it flies: ``Controller(sim, task, gains)`` is made right
after ``sim.reset()``, reads the nominal vehicle, the task's options and each drone's episode data
(its target, setpoint or course: what a flight plan would hold) and then maps each step's raw
observation (N, obs_dim), as the sensors saw it, to the env's actions (N, 4). It knows the
nominal vehicle only, as a trained pilot does, not the episode's randomised draw.

:class:`ControllerPilot` is what ``agilequad eval | robustness | plot | video | replay
--controller NAME`` hands the evaluation: the env options the controller flies with and a
``bind(sim)`` that makes the controller for a batch.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from agilequad.errors import UserError


class ControllerError(UserError):
    """A controller that cannot fly what it was asked to (unknown name, bad gains file)."""


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1), np.stack([zero, s, c], -1)], -2)


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)], -2)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, zero], -1), np.stack([s, c, zero], -1), np.stack([zero, zero, one], -1)], -2)


def read_state(task: str, obs: np.ndarray, pitch_axis: bool = False):
    """Position, velocity (N, 3), rotation body to world (N, 3, 3) and body rates (N, 3) from a
    task's observation (docs/conventions.md): the state in [0:13] for the hover, dive and slalom;
    for the flip position, velocity, the Z-Y-X angles (Z-X-Y for the pitch flip) and body rates."""
    obs = np.asarray(obs, np.float64)
    p, v = obs[:, 0:3], obs[:, 3:6]
    if task == "flip":
        roll, pitch, yaw = obs[:, 6], obs[:, 7], obs[:, 8]
        if pitch_axis:
            R = _rot_z(yaw) @ _rot_x(roll) @ _rot_y(pitch)
        else:
            R = _rot_z(yaw) @ _rot_y(pitch) @ _rot_x(roll)
        return p, v, R, obs[:, 9:12]
    return p, v, rotations(obs[:, 6:10]), obs[:, 10:13]


def rotations(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3), body to world, of quaternions (N, 4) [w, x, y, z] (normalised here)."""
    w, x, y, z = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)  # fmt: skip


def vee(M: np.ndarray) -> np.ndarray:
    """The vector of a skew-symmetric matrix (N, 3, 3) -> (N, 3)."""
    return np.stack([M[:, 2, 1], M[:, 0, 2], M[:, 1, 0]], axis=1)


def desired_rotation(force: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """R_d (N, 3, 3) whose body z points along ``force`` (N, 3) with heading ``yaw`` (N,): b3 the
    force's direction, b2 = b3 x b1_c normalised, b1 = b2 x b3 (Lee et al. 2010, eq. 12 ff.)."""
    b3 = force / np.maximum(np.linalg.norm(force, axis=1, keepdims=True), 1e-9)
    b1c = np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
    b2 = np.cross(b3, b1c)
    b2 /= np.maximum(np.linalg.norm(b2, axis=1, keepdims=True), 1e-9)
    b1 = np.cross(b2, b3)
    return np.stack([b1, b2, b3], axis=2)


def limit_tilt(force: np.ndarray, max_tilt_deg: float, min_up: float) -> np.ndarray:
    """The thrust vectors ``force`` (N, 3), in place: at least ``min_up`` upward, and their tilt at
    most ``max_tilt_deg``, by shortening the horizontal part (altitude first, as PX4 does)."""
    force[:, 2] = np.maximum(force[:, 2], min_up)
    horizontal = np.linalg.norm(force[:, 0:2], axis=1)
    limit = force[:, 2] * np.tan(np.radians(max_tilt_deg))
    force[:, 0:2] *= np.minimum(1.0, limit / np.maximum(horizontal, 1e-9))[:, None]
    return force


def attitude_error(R: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    """e_R = ½ vee(R_dᵀ R − Rᵀ R_d) (N, 3), Lee et al.'s attitude error on SO(3)."""
    return 0.5 * vee(np.transpose(R_d, (0, 2, 1)) @ R - np.transpose(R, (0, 2, 1)) @ R_d)


def heading(R: np.ndarray) -> np.ndarray:
    """Yaw (N,) of body x projected on the horizontal plane."""
    return np.arctan2(R[:, 1, 0], R[:, 0, 0])


def gain(default: float, doc: str = ""):
    """A field of a controller's gains dataclass, with what it means (docs/baselines.md shows it)."""
    return dataclasses.field(default=default, metadata={"doc": doc})


def load_gains(cls, task: str, path: str | Path | None):
    """The controller's gains for ``task``: its defaults, then a YAML or JSON file's values."""
    gains = cls.default_gains(task)
    if path is None:
        return gains
    path = Path(path)
    if not path.is_file():
        raise ControllerError(f"--gains {path}: no such file")
    import yaml

    try:
        values = yaml.safe_load(path.read_text()) if path.suffix in (".yaml", ".yml") else json.loads(path.read_text())
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise ControllerError(f"--gains {path}: not valid YAML/JSON ({exc.__class__.__name__})") from None
    if not isinstance(values, dict):
        raise ControllerError(f"--gains {path}: expected a mapping of gain names to numbers")
    names = {f.name for f in dataclasses.fields(gains)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ControllerError(
            f"--gains {path}: unknown gain {unknown[0]!r}; {cls.name} takes {', '.join(sorted(names))}"
        )
    try:
        return dataclasses.replace(gains, **{k: float(v) for k, v in values.items()})
    except (TypeError, ValueError):
        raise ControllerError(f"--gains {path}: every gain must be a number") from None


class Controller:
    """Base of the controllers: ``__call__(obs)`` -> actions (N, 4) for the batch it was made for."""

    name: str = ""
    summary: str = ""
    tasks: tuple[str, ...] = ("hover", "dive", "slalom", "flip", "track")

    @classmethod
    def default_gains(cls, task: str):
        raise NotImplementedError

    @classmethod
    def env_kwargs(cls, task: str) -> dict[str, Any]:
        """The env options the controller flies with (action mode, control rate)."""
        raise NotImplementedError

    def __init__(self, sim, task: str, gains) -> None:
        from agilequad.control.references import reference_for  # references build on this module

        self.task = task
        self.gains = gains
        self.params = sim.params
        self.dt = sim.dt
        self.steps = 0
        self.reference = reference_for(task, sim, gains)
        self.pitch = self.pitch_axis(sim)
        _, _, R, _ = read_state(task, sim.obs, self.pitch)
        self.yaw = heading(R)  # the heading held throughout: the start's
        self.integral = np.zeros((sim.n, 3))
        self.flip = None
        if task == "flip":
            from agilequad.control.flip import FlipSequence

            self.flip = FlipSequence(sim)
            self.level = desired_rotation(
                np.tile([0.0, 0.0, 1.0], (sim.n, 1)), self.yaw
            )  # upright, the start's heading

    def sum_integral(self, error: np.ndarray, distance: np.ndarray, phase) -> None:
        """Add ``error`` (N, 3) dt to the integral where the drone is within the gains'
        ``integral_radius_m`` of its reference (no wind-up on the way there) and, in a flip, not in
        the sequence's climb or spin (``phase``); each axis clamped to ``integral_limit``."""
        g = self.gains
        free = distance < g.integral_radius_m
        if phase is not None:
            free &= ~(phase.climbing | phase.spinning)
        self.integral[free] = np.clip(self.integral[free] + error[free] * self.dt, -g.integral_limit, g.integral_limit)

    @staticmethod
    def pitch_axis(sim) -> bool:
        return getattr(sim.task.options, "axis", "roll") == "pitch"


class ControllerPilot:
    """A controller where the tools take a pilot: its env options, and ``bind(sim)``."""

    dial = False
    clips = False

    def __init__(self, cls: type[Controller], task: str, gains_file: str | Path | None = None) -> None:
        if task not in cls.tasks:
            raise ControllerError(f"controller {cls.name!r} does not fly {task}; it flies {', '.join(cls.tasks)}")
        self.cls = cls
        self.task = task
        self.name = cls.name
        self.gains = load_gains(cls, task, gains_file)
        self.env_kwargs = {**cls.env_kwargs(task)}
        self.action_mode = self.env_kwargs.get("action_mode", "thrust")

    def bind(self, sim) -> Controller:
        return self.cls(sim, self.task, self.gains)

    def __repr__(self) -> str:
        return f"ControllerPilot({self.name!r}, {self.task!r})"
