"""Build a task and its batched simulation from the keyword arguments every env view shares."""

from __future__ import annotations

from typing import Any

from agilequad.envs.core import QuadBatch
from agilequad.envs.options import SIM_KEYS, SimOptions
from agilequad.envs.warmup import ensure_compiled
from agilequad.tasks.registry import task_class


def make_batch(task: str, num_drones: int = 1, options: SimOptions | None = None, **kwargs: Any) -> QuadBatch:
    """A :class:`QuadBatch` of ``num_drones`` flying ``task`` (a name from the task registry).

    ``kwargs`` are the simulation's options (the fields of :class:`SimOptions`, over ``options``
    when given) and the task's declared options (e.g. ``recover=True`` for the flip, ``course=[...]``
    for the slalom); docs/conventions.md lists both. ``aggressiveness`` turns on the speed-safety
    dial (docs/agility.md): a number in [0, 1], or ``"random"`` (drawn per drone at every reset);
    ``fast_weights`` changes single weights of its fast end.
    """
    sim, own = SimOptions.split(kwargs, options)
    t = task_class(task)(
        reward_variant=sim.reward_variant, reward_weights=sim.reward_weights, fast_weights=sim.fast_weights, **own
    )
    t.fit_vehicle(sim.airframe)
    ensure_compiled(make_batch)  # after the task's options are checked: a mistake is named at once
    return QuadBatch(t, num_drones, sim)


def task_options(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The task's own options among env kwargs (the rest go to the simulation)."""
    return {k: v for k, v in env_kwargs.items() if k not in SIM_KEYS}


__all__ = ["SIM_KEYS", "make_batch", "task_options"]
