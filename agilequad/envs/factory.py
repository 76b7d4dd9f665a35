"""Build a task and its batched simulation from the keyword arguments every env view shares."""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from typing import Any

from agilequad.dynamics.params import VehicleParams
from agilequad.envs.core import (
    CTBR_MAX_RATES_RADPS,
    DEFAULT_INTEGRATOR,
    DEFAULT_SUBSTEPS,
    DT_S,
    MAX_BODY_RATE_RADPS,
    RATE_LOOP_HZ,
    QuadBatch,
)
from agilequad.envs.realism import Realism
from agilequad.envs.warmup import ensure_compiled
from agilequad.tasks.registry import task_class


def make_batch(
    task: str,
    num_drones: int = 1,
    reward_variant: str = "default",
    reward_weights: dict[str, float] | None = None,
    params: VehicleParams | dict | Sequence[VehicleParams] | None = None,
    dt: float = DT_S,
    integrator: str = DEFAULT_INTEGRATOR,
    substeps: int = DEFAULT_SUBSTEPS,
    max_episode_steps: int | None = None,
    max_body_rate_radps: float = MAX_BODY_RATE_RADPS,
    realism: Realism | str | dict | None = None,
    action_history: int = 0,
    action_mode: str = "thrust",
    control_rate_hz: float | None = None,
    rate_loop_hz: float = RATE_LOOP_HZ,
    ctbr_max_rates_radps: Sequence[float] = CTBR_MAX_RATES_RADPS,
    observation_history: int = 0,
    aggressiveness: float | str | Sequence[float] | None = None,
    fast_weights: dict[str, float] | None = None,
    **task_options: Any,
) -> QuadBatch:
    """A :class:`QuadBatch` of ``num_drones`` flying ``task`` (a name from the task registry).

    ``task_options`` are the task's declared options (e.g. ``recover=True`` for the flip,
    ``course=[...]`` for the slalom; docs/conventions.md lists them); ``params`` is one
    :class:`VehicleParams` (or a dict of its fields) for all drones, or one per drone.
    ``aggressiveness`` turns on the speed-safety dial (docs/agility.md): a number in [0, 1], or
    ``"random"`` (drawn per drone at every reset); ``fast_weights`` changes single weights of its
    fast end.
    """
    t = task_class(task)(
        reward_variant=reward_variant, reward_weights=reward_weights, fast_weights=fast_weights, **task_options
    )
    ensure_compiled(make_batch)  # after the task's options are checked: a mistake is named at once
    return QuadBatch(
        t, num_drones, params, dt, integrator, substeps, max_episode_steps, max_body_rate_radps, realism, action_history,
        action_mode, control_rate_hz, rate_loop_hz, ctbr_max_rates_radps, observation_history, aggressiveness,
    )  # fmt: skip


SIM_KEYS = frozenset(inspect.signature(make_batch).parameters) - {"task", "num_drones", "task_options"}
"""Env kwargs that configure the simulation (and the reward), not the task's own options."""


def task_options(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The task's own options among env kwargs (the rest go to the simulation)."""
    return {k: v for k, v in env_kwargs.items() if k not in SIM_KEYS}
