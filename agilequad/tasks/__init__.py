"""Task definitions: what each manoeuvre observes, rewards and counts as success."""

from agilequad.tasks.base import Task
from agilequad.tasks.dive import DiveTask
from agilequad.tasks.flip import FlipTask
from agilequad.tasks.slalom import Bounds, Gate, SlalomTask, report_course

TASKS: dict[str, type[Task]] = {"flip": FlipTask, "dive": DiveTask, "slalom": SlalomTask}
"""Task name -> class."""

__all__ = ["TASKS", "Bounds", "DiveTask", "FlipTask", "Gate", "SlalomTask", "Task", "report_course"]
