"""What a task is, in one file per task: options, episode data, observation, reward features,
termination, success and presentation.

Everything else (dynamics, actions, time limits, autoreset, batching) lives in the envs.
Each reward term is a *feature* computed by the task's kernel; a reward variant is a set of
weights over those features, so the report's tables and our fixes are data, side by side.

Per-drone data flows through three named places, all with the drone index first:
- ``task_state`` (N, K): bookkeeping the kernel updates every step (columns ``state_columns``);
- ``episode`` (name -> (N, ...)): data drawn at reset and fixed for the episode (a course, a
  target, a setpoint), declared by ``episode_fields``;
- ``config`` (C,): the task's options packed into one float array the kernels read, so no
  threshold is frozen into the compiled code.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar

import numpy as np

from agilequad.errors import OptionError
from agilequad.tasks.options import TaskOptions, build_options
from agilequad.tasks.presentation import Presentation, Shape


@dataclass
class Reset:
    """What :meth:`Task.sample` draws for M drones."""

    states: np.ndarray
    """(M, 13) initial rigid-body states."""
    task_state: np.ndarray
    """(M, K) initial task bookkeeping."""
    episode: dict[str, np.ndarray]
    """Episode data, name -> (M, *shape) as declared by ``episode_fields``."""


@dataclass
class StepInputs:
    """One control step of a batch, as the task sees it (all arrays drone-first)."""

    prev_states: np.ndarray
    """(N, 13) before the step."""
    states: np.ndarray
    """(N, 13) after the step."""
    thrusts: np.ndarray
    """(N, 4) N, applied during the step."""
    task_state: np.ndarray
    """(N, K), updated in place by the task."""
    episode: dict[str, np.ndarray]
    dt: float
    """Control step, s."""


@dataclass
class StepOutputs:
    """What the task writes after a step (in place)."""

    obs: np.ndarray
    """(N, obs_dim) observations."""
    reward: np.ndarray
    """(N,) sum of the weighted terms."""
    terms: np.ndarray
    """(N, T) weighted reward terms, columns ``term_names``."""
    terminated: np.ndarray
    """(N,) bool: the episode ended (success or failure), not a time-out."""
    success: np.ndarray
    """(N,) bool: the task's success test holds."""


class Task(ABC):
    """A manoeuvre flown by a batch of drones. Subclasses fill the class variables."""

    name: ClassVar[str]
    """Short name used by the CLI (``flip``, ``dive``, ...)."""
    env_name: ClassVar[str]
    """Gymnasium name: the env id is ``agilequad/<env_name>-v0``."""
    summary: ClassVar[str]
    """One line saying what the task is."""
    Options: ClassVar[type[TaskOptions]]
    episode_s: ClassVar[float]
    """Time limit of an episode, s (truncation; at 20 Hz, 20 steps per second)."""
    term_names: ClassVar[tuple[str, ...]]
    """Reward features, in kernel column order."""
    feature_docs: ClassVar[dict[str, str]] = {}
    """What each reward feature is (Markdown), for the task's table in the docs
    (:func:`~agilequad.tasks.options.features_table`)."""
    variants: ClassVar[dict[str, dict[str, float]]]
    """Reward variant name -> weight per term (absent terms weigh 0). Every task has ``default``."""
    fast_end: ClassVar[dict[str, float] | None] = None
    """Weights that change at the speed-safety dial's fast end (``aggressiveness`` 1): the
    minimum-time objective, over the variant's weights (the safe end). None: the task has no dial."""
    state_columns: ClassVar[tuple[str, ...]]
    """Per-drone task bookkeeping (columns of the task-state array)."""
    metric_names: ClassVar[tuple[str, ...]]
    """Task-state columns reported as episode metrics."""
    failure_term: ClassVar[str]
    """The reward feature charged when an episode ends by divergence (gyro limit, blow-up)."""
    failure_column: ClassVar[str | None] = None
    """The task-state column set to 1 when an episode ends by divergence (e.g. ``"crashed"``),
    so its metrics count it as the task's failure; None: none."""
    presentation: Presentation
    """How the task is shown (a property of each task: it may depend on the options)."""
    profiles: ClassVar[str | None] = None
    """A YAML file of training profiles (profile name -> PPO settings, the format of the package's
    hyperparams/ppo.yml), named relative to the task's module: a task from another package keeps
    its training beside it. None: the package's own ppo.yml holds them."""

    def __init__(
        self,
        reward_variant: str = "default",
        reward_weights: dict[str, float] | None = None,
        options: TaskOptions | None = None,
        fast_weights: dict[str, float] | None = None,
        **option_values: Any,
    ) -> None:
        """Options come as ``options`` or as keywords (``recover=True``), not both.

        ``reward_weights`` overrides single weights of the variant, e.g. ``{"crash": -2000}``;
        ``fast_weights`` single weights of the dial's fast end over the task's ``fast_end``.
        """
        if options is not None and option_values:
            raise OptionError(f"pass {self.name} options either as options= or as keywords, not both")
        if options is None:
            options = build_options(self.Options, self.name, self.coerce_options(option_values))
        elif not isinstance(options, self.Options):
            raise OptionError(f"options must be {self.Options.__name__}, got {type(options).__name__}")
        self.options = options
        if reward_variant not in self.variants:
            raise OptionError(
                f"unknown reward variant {reward_variant!r} for {self.name}; choose one of {', '.join(self.variants)}"
            )
        self.reward_variant = reward_variant
        weights = {**self.variants[reward_variant], **(reward_weights or {})}
        if fast_weights and self.fast_end is None:
            raise OptionError(f"{self.name} has no speed-safety dial, so fast_weights does not apply")
        fast = {**weights, **(self.fast_end or {}), **(fast_weights or {})}
        unknown = (set(weights) | set(fast)) - set(self.term_names)
        if unknown:
            raise OptionError(
                f"unknown reward terms {sorted(unknown)} for {self.name}; its terms are {', '.join(self.term_names)}"
            )
        self.reward_weights = dict(reward_weights or {})
        self.fast_weights = dict(fast_weights or {})
        self.weights = np.array([weights.get(t, 0.0) for t in self.term_names], dtype=np.float64)
        """Weight per feature (the variant's, with ``reward_weights``): the safe end of the dial."""
        self.weights_fast = np.array([fast.get(t, 0.0) for t in self.term_names], dtype=np.float64)
        """Weight per feature at the dial's fast end (aggressiveness 1)."""
        self.kernel_weights = self.weights
        """What the kernels multiply the features by: ``weights``, or 1 on every feature either end
        of the dial uses once :meth:`enable_dial` has been called (the batch then weighs them per drone)."""
        self._set_active(self.weights != 0.0)
        self.metric_idx = [self.state_columns.index(m) for m in self.metric_names]
        self.config_array = np.ascontiguousarray(self.packed_config(), dtype=np.float64)

    def _set_active(self, active: np.ndarray) -> None:
        self.active_terms = tuple(t for t, on in zip(self.term_names, active) if on)
        self.active_columns = [self.term_names.index(t) for t in self.active_terms]
        """Columns of ``active_terms`` in the kernels' term arrays."""

    def enable_dial(self) -> None:
        """Let the kernels write every feature either end of the dial weighs, unweighted (times 1),
        for the batch to weigh per drone: ``(1 - a) weights + a weights_fast`` at aggressiveness a."""
        if self.fast_end is None:
            raise OptionError(
                f"{self.name} has no speed-safety dial (aggressiveness); the dial tasks are flip, dive, slalom"
            )
        active = (self.weights != 0.0) | (self.weights_fast != 0.0)
        self.kernel_weights = active.astype(np.float64)
        self._set_active(active)

    # ------------------------------------------------------------------ what a task declares

    @classmethod
    def coerce_options(cls, values: dict[str, Any]) -> dict[str, Any]:
        """Turn option values from config files (lists, dicts) into the dataclass's types."""
        return values

    @property
    def obs_dim(self) -> int:
        """Length of one drone's observation."""
        raise NotImplementedError

    @property
    def episode_fields(self) -> dict[str, tuple[int, ...]]:
        """Episode data drawn at reset: name -> per-drone shape."""
        return {}

    @abstractmethod
    def packed_config(self) -> np.ndarray:
        """The options as the float array (C,) the kernels read."""

    @abstractmethod
    def sample(self, rngs: list[np.random.Generator]) -> Reset:
        """Initial states, task state and episode data, one drone per generator in ``rngs``.

        Drone j draws only from ``rngs[j]``, so a batch samples exactly what single envs do.
        """

    @abstractmethod
    def score_step(self, step: StepInputs, out: StepOutputs) -> None:
        """Score one physics step: update ``step.task_state`` and fill ``out`` (reward, its terms,
        terminated, success, observations). Whole episodes are judged by
        :func:`agilequad.evaluation.evaluate`."""

    @abstractmethod
    def observe(
        self,
        states: np.ndarray,
        thrusts: np.ndarray,
        task_state: np.ndarray,
        episode: dict[str, np.ndarray],
        obs: np.ndarray,
        idx: np.ndarray,
    ) -> None:
        """Write the observations of drones ``idx`` into ``obs`` (N, obs_dim)."""

    def scenery(self, data: dict[str, np.ndarray]) -> list[Shape]:
        """What to draw around one drone, from its episode data (gates, a target zone, ...)."""
        return []

    # ------------------------------------------------------------------------------- shared

    @property
    def n_state_columns(self) -> int:
        return len(self.state_columns)

    def empty_episode(self, n: int) -> dict[str, np.ndarray]:
        return {name: np.zeros((n, *shape)) for name, shape in self.episode_fields.items()}

    def named_terms(self, terms_row: np.ndarray) -> dict[str, float]:
        """The active weighted reward terms of one drone, by name."""
        return {name: float(terms_row[j]) for name, j in zip(self.active_terms, self.active_columns)}

    def named_metrics(self, task_state_row: np.ndarray) -> dict[str, float]:
        return {name: float(task_state_row[j]) for name, j in zip(self.metric_names, self.metric_idx)}

    def fit_vehicle(self, flown) -> None:
        """Fit the task's geometry to the airframe ``flown`` (an ``Airframe``); the env calls it
        once, before the first reset. Courses scale with the airframe's size; the hover box, the
        flip's tolerances and the dive's 20 m do not, so by default nothing changes."""
        return None

    def options_config(self) -> dict[str, Any]:
        """The options as plain data (JSON/YAML), accepted back as keywords."""
        return {f.name: _plain(getattr(self.options, f.name)) for f in fields(self.options)}

    def config(self) -> dict:
        """Task options worth saving with a run."""
        out: dict[str, Any] = {"task": self.name, "reward_variant": self.reward_variant}
        if self.reward_weights:
            out["reward_weights"] = self.reward_weights
        if self.fast_weights:
            out["fast_weights"] = self.fast_weights
        return {**out, **self.options_config()}


def _plain(value: Any) -> Any:
    if hasattr(value, "__dataclass_fields__"):
        return _plain(asdict(value))
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value
