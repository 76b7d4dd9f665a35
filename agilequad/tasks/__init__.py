"""Task definitions: what each manoeuvre observes, rewards and counts as success.

Each task is one module; importing this package registers every task of the ``agilequad.tasks``
entry-point group, the package's own and any other installed package's (registry.py).
"""

from agilequad.tasks.base import Reset, StepInputs, StepOutputs, Task
from agilequad.tasks.dive import DiveOptions, DiveTask
from agilequad.tasks.flip import FlipOptions, FlipTask
from agilequad.tasks.hover import HoverOptions, HoverTask
from agilequad.tasks.options import TaskOptions, options_table
from agilequad.tasks.registry import TASKS, env_id, load_tasks, own_task, own_tasks, register_task, task_class
from agilequad.tasks.slalom import Bounds, Gate, SlalomOptions, SlalomTask, report_course

__all__ = [
    "TASKS",
    "Bounds",
    "DiveOptions",
    "DiveTask",
    "FlipOptions",
    "FlipTask",
    "Gate",
    "HoverOptions",
    "HoverTask",
    "Reset",
    "SlalomOptions",
    "SlalomTask",
    "StepInputs",
    "StepOutputs",
    "Task",
    "TaskOptions",
    "env_id",
    "load_tasks",
    "own_task",
    "own_tasks",
    "options_table",
    "register_task",
    "report_course",
    "task_class",
]

load_tasks()
