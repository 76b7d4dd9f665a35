"""What a task is: initial-state sampling, observation, reward terms, termination, success.

Everything else (dynamics, actions, time limits, autoreset, batching) lives in the envs.
Each reward term is a *feature* computed by the task's kernel; a reward variant is a set of
weights over those features, so the report's tables and our fixes are data, side by side.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from agilequad.dynamics.params import VehicleParams


class Task(ABC):
    """A manoeuvre flown by a batch of drones. Subclasses fill the class variables."""

    name: ClassVar[str]
    """Short name used by the CLI (``flip``, ``dive``, ``slalom``)."""
    obs_dim: ClassVar[int]
    max_episode_steps: ClassVar[int]
    term_names: ClassVar[tuple[str, ...]]
    """Reward features, in kernel column order."""
    variants: ClassVar[dict[str, dict[str, float]]]
    """Reward variant name -> weight per term (absent terms weigh 0)."""
    state_columns: ClassVar[tuple[str, ...]]
    """Per-drone task bookkeeping (columns of the task-state array)."""
    metric_names: ClassVar[tuple[str, ...]]
    """Task-state columns reported as episode metrics."""

    def __init__(
        self,
        reward_variant: str = "default",
        params: VehicleParams | None = None,
        reward_weights: dict[str, float] | None = None,
    ) -> None:
        """``reward_weights`` overrides single weights of the variant, e.g. ``{"crash": -2000}``."""
        if reward_variant not in self.variants:
            raise ValueError(
                f"unknown reward variant {reward_variant!r} for {self.name}; choose one of {sorted(self.variants)}"
            )
        self.reward_variant = reward_variant
        self.params = params or VehicleParams()
        weights = {**self.variants[reward_variant], **(reward_weights or {})}
        unknown = set(weights) - set(self.term_names)
        if unknown:
            raise ValueError(
                f"unknown reward terms {sorted(unknown)} for {self.name}; its terms are {', '.join(self.term_names)}"
            )
        self.reward_weights = dict(reward_weights or {})
        self.weights = np.array([weights.get(t, 0.0) for t in self.term_names], dtype=np.float64)
        self.active_terms = tuple(t for t in self.term_names if weights.get(t, 0.0) != 0.0)
        self.active_columns = [self.term_names.index(t) for t in self.active_terms]
        """Columns of ``active_terms`` in the kernels' term arrays."""
        self.metric_idx = [self.state_columns.index(m) for m in self.metric_names]

    @property
    def n_state_columns(self) -> int:
        return len(self.state_columns)

    @abstractmethod
    def sample_initial(self, rngs: list[np.random.Generator]) -> tuple[np.ndarray, np.ndarray]:
        """Initial states (M, 13) and task-state rows (M, K), one per generator in ``rngs``.

        Drone j draws only from ``rngs[j]``, so a batch samples exactly what single envs do.
        """

    @abstractmethod
    def evaluate(
        self,
        prev_states: np.ndarray,
        states: np.ndarray,
        thrusts: np.ndarray,
        task_state: np.ndarray,
        dt: float,
        obs: np.ndarray,
        reward: np.ndarray,
        terms: np.ndarray,
        terminated: np.ndarray,
        success: np.ndarray,
    ) -> None:
        """After a step from ``prev_states`` to ``states`` (N, 13), fill the outputs in place.

        ``terms`` (N, T) gets the *weighted* reward terms; ``reward`` (N,) their sum.
        """

    @abstractmethod
    def observe(
        self, states: np.ndarray, thrusts: np.ndarray, task_state: np.ndarray, obs: np.ndarray, idx: np.ndarray
    ) -> None:
        """Write the observations of drones ``idx`` into ``obs`` (N, obs_dim)."""

    def named_terms(self, terms_row: np.ndarray) -> dict[str, float]:
        """The active weighted reward terms of one drone, by name."""
        return {name: float(terms_row[j]) for name, j in zip(self.active_terms, self.active_columns)}

    def named_metrics(self, task_state_row: np.ndarray) -> dict[str, float]:
        return {name: float(task_state_row[j]) for name, j in zip(self.metric_names, self.metric_idx)}

    def config(self) -> dict:
        """Task options worth saving with a run."""
        out = {"task": self.name, "reward_variant": self.reward_variant}
        if self.reward_weights:
            out["reward_weights"] = self.reward_weights
        return out
