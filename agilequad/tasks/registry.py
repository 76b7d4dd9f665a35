"""The task registry: the envs, CLI, evaluation and pictures look tasks up here and switch on no
task name.

Tasks are found through the ``agilequad.tasks`` entry-point group, the package's own four as
any other package's (pyproject.toml)::

    [project.entry-points."agilequad.tasks"]
    climb = "my_package.climb:ClimbTask"

An entry point names a :class:`~agilequad.tasks.base.Task` subclass. :func:`load_tasks` loads
them once, the package's own first (in :data:`OWN_TASKS` order), then the others by name; a
plugin that fails to load, or takes a name already taken, is skipped with a warning.
"""

from __future__ import annotations

import importlib
import warnings

from agilequad.errors import OptionError
from agilequad.tasks.base import Task

ENTRY_POINT_GROUP = "agilequad.tasks"
OWN_TASKS = {
    "dive": "agilequad.tasks.dive:DiveTask",
    "flip": "agilequad.tasks.flip:FlipTask",
    "hover": "agilequad.tasks.hover:HoverTask",
    "slalom": "agilequad.tasks.slalom:SlalomTask",
    "track": "agilequad.tasks.track:TrackTask",
}
"""The package's own tasks, as pyproject.toml registers them (and as a source tree that was never
installed, so has no entry points, still finds them)."""

TASKS: dict[str, type[Task]] = {}
"""Task name -> class, in registration order."""


def register_task(cls: type[Task]) -> type[Task]:
    """Make ``cls`` known by its ``name`` (entry points call this; so may a script or a test)."""
    if not (isinstance(cls, type) and issubclass(cls, Task)):
        raise ValueError(f"{cls!r} is not a Task subclass")
    if cls.name in TASKS and TASKS[cls.name] is not cls:
        raise ValueError(f"task name {cls.name!r} is taken by {TASKS[cls.name].__qualname__}")
    if "default" not in cls.variants:
        raise ValueError(f"task {cls.name!r} needs a 'default' reward variant")
    if cls.failure_term not in cls.term_names:
        raise ValueError(f"task {cls.name!r}: failure_term {cls.failure_term!r} is not one of its terms")
    if cls.failure_column is not None and cls.failure_column not in cls.state_columns:
        raise ValueError(f"task {cls.name!r}: failure_column {cls.failure_column!r} is not one of its state columns")
    TASKS[cls.name] = cls
    return cls


def _load(value: str) -> type[Task]:
    module, _, attr = value.partition(":")
    return getattr(importlib.import_module(module), attr)


def load_tasks() -> None:
    """Register every task of the entry-point group (once; later calls find what was installed since)."""
    from importlib.metadata import entry_points

    found = {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}
    own = {**OWN_TASKS, **{k: v for k, v in found.items() if k in OWN_TASKS}}
    others = sorted((k, v) for k, v in found.items() if k not in OWN_TASKS)
    for name, value in [*own.items(), *others]:
        if name in TASKS:
            continue
        try:
            cls = _load(value)
            if getattr(cls, "name", None) != name:
                raise ValueError(f"the entry point is named {name!r} but the task calls itself {getattr(cls, 'name', None)!r}")  # fmt: skip
            register_task(cls)
        except Exception as exc:  # a broken plugin must not take the package down with it
            if name in OWN_TASKS:
                raise
            warnings.warn(f"agilequad: task plugin {name!r} ({value}) not loaded: {exc}", stacklevel=2)


def own_task(name: str) -> bool:
    """True for the package's own tasks (documented in docs/conventions.md, shipped with pilots)."""
    return name in OWN_TASKS


def own_tasks() -> dict[str, type[Task]]:
    """The registered tasks that are the package's own, in registration order."""
    return {name: cls for name, cls in TASKS.items() if own_task(name)}


def task_class(name: str) -> type[Task]:
    try:
        return TASKS[name]
    except KeyError:
        raise OptionError(f"unknown task {name!r}; choose one of {', '.join(TASKS)}") from None


def env_id(name: str) -> str:
    """Gymnasium id of task ``name``, e.g. ``agilequad/Flip-v0``."""
    return f"agilequad/{task_class(name).env_name}-v0"
