"""Argument types and helpers the CLI's commands share."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from agilequad.errors import UserError
from agilequad.tasks.registry import TASKS


class CLIError(UserError):
    """A mistake the user can fix; printed as one line."""


def task_names() -> str:
    return ", ".join(TASKS)


def task_type(value: str) -> str:
    if value not in TASKS:
        raise argparse.ArgumentTypeError(f"unknown task {value!r}; choose one of {', '.join(TASKS)}")
    return value


def positive_int(value: str) -> int:
    try:
        n = int(value.replace("_", ""))
    except ValueError:
        try:
            n = int(float(value))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a positive integer, got {value!r}") from None
    if n <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value!r}")
    return n


def key_value(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    return key.strip(), value


def add_model_args(p: argparse.ArgumentParser, controllers: bool = False) -> None:
    """``--model PATH`` or ``--pilot NAME`` (default: the bundled pilot of the task), and with
    ``controllers`` also ``--controller NAME [--gains FILE]``."""
    group = p.add_mutually_exclusive_group()
    group.add_argument("--model", help="a model zip (default: the bundled pilot of TASK)")
    group.add_argument("--pilot", help="a bundled pilot by name (`agilequad pilots` lists them)")
    if controllers:
        add_controller_args(p, group)


CONTROLLER_HELP = "fly a classical controller instead of a trained pilot: cascade or geometric (docs/baselines.md)"
GAINS_HELP = "with --controller: a YAML/JSON file of gains over the controller's defaults for TASK"


def add_controller_args(p: argparse.ArgumentParser, group=None) -> None:
    (group or p).add_argument("--controller", metavar="NAME", help=CONTROLLER_HELP)
    p.add_argument("--gains", metavar="FILE", help=GAINS_HELP)


def load_flier(task: str, model: str | None, pilot: str | None, controller: str | None = None, gains=None):
    """What flies: (a label for output, the pilot or controller). A controller's label is
    ``controller NAME``; a model's, its path."""
    if gains is not None and controller is None:
        raise CLIError("--gains goes with --controller NAME")
    if controller is not None:
        from agilequad.control import controller_pilot

        return f"controller {controller}", controller_pilot(controller, task, gains)
    from agilequad.evaluation import Pilot

    path = resolve_model(task, model, pilot)
    return str(path), Pilot.load(path, expect_task=task)


def resolve_model(task: str, model: str | None, pilot: str | None = None) -> Path:
    from agilequad.pilots import bundled_names, pilot_path

    if model is not None:
        return Path(model)
    if pilot is not None:
        if pilot not in bundled_names():
            raise CLIError(f"no bundled pilot {pilot!r}; bundled: {', '.join(bundled_names())}")
        return pilot_path(pilot)
    path = pilot_path(task)
    if not path.exists():
        raise CLIError(
            f"no bundled {task} pilot ({path} is missing); pass --model PATH or train one with `agilequad train {task}`"
        )
    return path


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


def check_output_file(target, option: str, suffixes: tuple[str, ...] = ()) -> None:
    """Refuse, before any work, an output file that cannot be written (one line, exit 2)."""
    if target is None:
        return
    path = Path(target)
    if path.is_dir():
        raise CLIError(f"{option} {path} is a folder; give a file name")
    if suffixes and path.suffix.lower() not in suffixes:
        raise CLIError(f"{option} {path}: unsupported file type {path.suffix or '(none)'}; use {' or '.join(suffixes)}")
    base = _nearest_existing(path.parent)
    if not base.is_dir():
        raise CLIError(f"{option} {path}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK):
        raise CLIError(f"{option} {path}: folder {base} is not writable")


def check_output_folder(target, option: str) -> None:
    """Refuse, before any work, an output folder that is a file or cannot be written."""
    if target is None:
        return
    path = Path(target)
    if path.exists() and not path.is_dir():
        raise CLIError(f"{option} {path} is a file; give a folder")
    base = _nearest_existing(path)
    if not base.is_dir():
        raise CLIError(f"{option} {path}: {base} is a file, not a folder")
    if not os.access(base, os.W_OK):
        raise CLIError(f"{option} {path}: folder {base} is not writable")


COURSE_HELP = "slalom: fly this course (a YAML/JSON course file, 'random', or 'report' for the report's five gates)"


def with_course(task: str, env_kwargs: dict, course: str | None) -> dict:
    """The env options with ``--course`` applied (a course file, ``random`` or ``report``; slalom only)."""
    if course is None:
        return env_kwargs
    if "course" not in getattr(TASKS[task].Options, "__dataclass_fields__", {}):
        raise CLIError(f"--course is for tasks with courses (slalom), not {task}")
    if course == "report":  # the task's default course, whatever the model was trained on
        return {**env_kwargs, "course": None}
    if course != "random" and not Path(course).is_file():
        from agilequad.tasks.courses import COURSE_NAMES, nearest

        hint = nearest(course, COURSE_NAMES) if Path(course).suffix == "" and len(Path(course).parts) == 1 else ""
        raise CLIError(f"--course {course}: no such course file{hint} (or pass 'random' or 'report')")
    return {**env_kwargs, "course": course if course == "random" else str(Path(course).resolve())}


DIAL_HELP = (
    "a dial pilot's speed-safety setting in [0, 1]: 0 the safe end (the default), 1 the fastest (docs/agility.md)"
)


def dial_setting(text: str) -> float:
    """argparse type of ``--aggressiveness``: a number in [0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}")
    return value


def with_dial(env_kwargs: dict, aggressiveness: float | None) -> dict:
    """The env options with ``--aggressiveness`` applied (dial pilots only)."""
    if aggressiveness is None:
        return env_kwargs
    if "aggressiveness" not in env_kwargs:
        raise CLIError("--aggressiveness is for dial pilots (trained with the speed-safety dial); this pilot has none")
    return {**env_kwargs, "aggressiveness": aggressiveness}


def add_vehicle_arg(p: argparse.ArgumentParser, what: str) -> None:
    """``--vehicle NAME``: the airframe (docs/vehicles.md)."""
    from agilequad.dynamics.vehicles import HELD_OUT, VEHICLES

    p.add_argument("--vehicle", choices=(*VEHICLES, *HELD_OUT), metavar="NAME",
                   help=f"{what}: {', '.join(VEHICLES)} or a held-out airframe ({', '.join(HELD_OUT)})")  # fmt: skip


def add_flight_args(p: argparse.ArgumentParser) -> None:
    """``--course``, ``--aggressiveness`` and ``--vehicle``: what a pilot flies, beyond its own env options."""
    p.add_argument("--course", metavar="FILE", help=COURSE_HELP)
    p.add_argument("--aggressiveness", type=dial_setting, metavar="A", help=DIAL_HELP)
    add_vehicle_arg(p, "fly the pilot on this airframe instead of its own (docs/vehicles.md)")


def flight_options(task: str, env_kwargs: dict, args: argparse.Namespace, flier=None) -> dict:
    """A pilot's env options with ``--course``, ``--aggressiveness`` and ``--vehicle`` applied. A
    controller (``flier`` with ``bind``) reads the airframe it is given, so it flies any."""
    out = with_dial(with_course(task, env_kwargs, args.course), args.aggressiveness)
    vehicle = getattr(args, "vehicle", None)
    if vehicle is not None:
        own = env_kwargs.get("vehicle") or "report"
        if vehicle != own and env_kwargs.get("action_mode") != "command" and not hasattr(flier, "bind"):
            raise CLIError(f"--vehicle {vehicle}: this pilot's actions are for the {own} airframe (newtons or body "
                           "rates); only a pilot of motor commands (action mode command) flies another one")  # fmt: skip
        out = {**out, "vehicle": vehicle}
    return out
