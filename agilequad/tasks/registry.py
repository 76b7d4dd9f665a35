"""The task registry: every task registers itself; the envs, CLI, evaluation and pictures look
tasks up here and switch on no task name."""

from __future__ import annotations

from agilequad.errors import OptionError
from agilequad.tasks.base import Task

TASKS: dict[str, type[Task]] = {}
"""Task name -> class, in registration order."""


def register_task(cls: type[Task]) -> type[Task]:
    """Class decorator: make ``cls`` known by its ``name``."""
    if cls.name in TASKS and TASKS[cls.name] is not cls:
        raise ValueError(f"task name {cls.name!r} is taken by {TASKS[cls.name].__qualname__}")
    if "default" not in cls.variants:
        raise ValueError(f"task {cls.name!r} needs a 'default' reward variant")
    if cls.failure_term not in cls.term_names:
        raise ValueError(f"task {cls.name!r}: failure_term {cls.failure_term!r} is not one of its terms")
    TASKS[cls.name] = cls
    return cls


def task_class(name: str) -> type[Task]:
    try:
        return TASKS[name]
    except KeyError:
        raise OptionError(f"unknown task {name!r}; choose one of {', '.join(TASKS)}") from None


def env_id(name: str) -> str:
    """Gymnasium id of task ``name``, e.g. ``agilequad/Flip-v0``."""
    return f"agilequad/{task_class(name).env_name}-v0"
