"""Argument types and helpers the CLI's commands share."""

from __future__ import annotations

import argparse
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


def resolve_model(task: str, model: str | None) -> Path:
    if model is not None:
        return Path(model)
    from agilequad.pilots import pilot_path

    path = pilot_path(task)
    if not path.exists():
        raise CLIError(
            f"no bundled {task} pilot ({path} is missing); pass --model PATH or train one with `agilequad train {task}`"
        )
    return path
