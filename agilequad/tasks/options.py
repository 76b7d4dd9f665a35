"""Declared task options: a frozen dataclass per task, each field with a unit and a docstring.

``option(default, doc, unit, check)`` makes one field; :func:`validate_options` checks every
field when the dataclass is built, so a bad value fails with one line naming the option.
The same declarations make the option tables in docs/conventions.md (:func:`options_table`), and
a task's ``feature_docs`` its table of reward features (:func:`features_table`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field, fields
from typing import Any

from agilequad.errors import OptionError

Check = Callable[[Any], str | None]
"""Returns what is wrong with a value (a phrase such as "must be positive"), or None."""


def option(default: Any, doc: str, unit: str = "", check: Check | None = None) -> Any:
    """A task option field with its default, one-line description, unit and value check."""
    return field(default=default, metadata={"doc": doc, "unit": unit, "check": check})


def positive(value) -> str | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    return None if ok else "must be a positive finite number"


def optional_positive(value) -> str | None:
    return None if value is None else positive(value)


def non_negative(value) -> str | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0
    return None if ok else "must be a finite number >= 0"


def finite(value) -> str | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    return None if ok else "must be a finite number"


def fraction(value) -> str | None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and 0.0 <= value <= 1.0
    return None if ok else "must be a number from 0 to 1"


def boolean(value) -> str | None:
    return None if isinstance(value, bool) else "must be true or false"


def optional_boolean(value) -> str | None:
    return None if value is None or isinstance(value, bool) else "must be true, false or null"


def count(value) -> str | None:
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= 0
    return None if ok else "must be a whole number >= 0"


def one_of(*allowed):
    """A check that the value is one of ``allowed`` (compared by value and type)."""

    def check(value) -> str | None:
        ok = any(value == a and type(value) is type(a) for a in allowed)
        return None if ok else f"must be one of {', '.join(map(repr, allowed))}"

    return check


def vector3(value) -> str | None:
    try:
        ok = len(value) == 3 and all(finite(v) is None for v in value)
    except TypeError:
        ok = False
    return None if ok else "must be three finite numbers (x, y, z)"


@dataclass(frozen=True)
class TaskOptions:
    """Base of every task's options. Subclasses add fields made with :func:`option`."""

    def __post_init__(self) -> None:
        validate_options(self)


def validate_options(opts: TaskOptions) -> None:
    for f in fields(opts):
        check = f.metadata.get("check")
        problem = check(getattr(opts, f.name)) if check else None
        if problem:
            raise OptionError(f"option {f.name} {problem}, got {getattr(opts, f.name)!r}")


def build_options(cls: type[TaskOptions], task_name: str, values: dict[str, Any]) -> TaskOptions:
    """``cls(**values)``, refusing unknown names with the list of known ones."""
    known = [f.name for f in fields(cls)]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise OptionError(
            f"unknown {task_name} option(s) {', '.join(unknown)}; {task_name} takes {', '.join(known) or 'none'}"
        )
    return cls(**values)


def options_table(cls: type[TaskOptions]) -> str:
    """Markdown table of ``cls``'s options: name, default, unit, description."""
    rows = ["| option | default | unit | description |", "| --- | --- | --- | --- |"]
    for f in fields(cls):
        default = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]
        rows.append(f"| `{f.name}` | `{default!r}` | {f.metadata.get('unit', '')} | {f.metadata.get('doc', '')} |")
    return "\n".join(rows)


def features_table(task_cls) -> str:
    """Markdown table of a task's reward features and what each is (``feature_docs``), in kernel
    order; features that share a description share a row."""
    rows = ["| feature | value |", "| --- | --- |"]
    docs = task_cls.feature_docs
    names = list(task_cls.term_names)
    k = 0
    while k < len(names):
        group = [names[k]]
        while k + len(group) < len(names) and docs.get(names[k + len(group)]) == docs.get(names[k]):
            group.append(names[k + len(group)])
        rows.append(f"| {', '.join(f'`{n}`' for n in group)} | {docs.get(names[k], '')} |")
        k += len(group)
    return "\n".join(rows)


def task_section(task_cls, env_id: str) -> str:
    """A task's reference section, from its declarations: summary and docstring, its reward
    features and its options (what ``agilequad tasks --markdown NAME`` prints)."""
    doc = (task_cls.__doc__ or "").strip()
    return "\n\n".join(
        [
            f"## {task_cls.name} — `{env_id}`",
            f"{task_cls.summary}. {doc}".strip(),
            f"Episode: {task_cls.episode_s:g} s. Reward variants: {', '.join(f'`{v}`' for v in task_cls.variants)}.",
            "**Reward features** (per step; × weight of the variant):",
            features_table(task_cls),
            "**Options:**",
            options_table(task_cls.Options),
        ]
    )
