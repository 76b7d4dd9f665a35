"""Build a task and its batched simulation from keyword arguments shared by every env view."""

from __future__ import annotations

from agilequad.dynamics.params import VehicleParams
from agilequad.envs.core import DEFAULT_INTEGRATOR, DEFAULT_SUBSTEPS, DT_S, QuadBatch
from agilequad.tasks import TASKS


def task_class(task: str):
    try:
        return TASKS[task]
    except KeyError:
        raise ValueError(f"unknown task {task!r}; choose one of {', '.join(TASKS)}") from None


def make_batch(
    task: str,
    num_drones: int = 1,
    reward_variant: str = "default",
    params: VehicleParams | dict | None = None,
    dt: float = DT_S,
    integrator: str = DEFAULT_INTEGRATOR,
    substeps: int = DEFAULT_SUBSTEPS,
    max_episode_steps: int | None = None,
    **task_kwargs,
) -> QuadBatch:
    """A :class:`QuadBatch` of ``num_drones`` flying ``task`` (``flip``, ``dive`` or ``slalom``).

    ``task_kwargs`` go to the task (e.g. ``recover=True`` for the flip, ``course=[...]`` for the slalom).
    """
    if isinstance(params, dict):
        params = VehicleParams(**params)
    params = params or VehicleParams()
    t = task_class(task)(reward_variant=reward_variant, params=params, **task_kwargs)
    return QuadBatch(t, num_drones, params, dt, integrator, substeps, max_episode_steps)
