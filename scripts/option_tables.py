"""Rewrite the tables of docs/conventions.md from the declarations: the simulation's options
(SimOptions), and each task's options and reward features (its Options and feature_docs).

    python scripts/option_tables.py [--check]

With ``--check``, exit 1 if the page is out of date (the test suite runs the same check).
"""

from __future__ import annotations

from pathlib import Path

from _generated import check_or_write, with_sections

from agilequad.envs import SimOptions
from agilequad.tasks import options_table, own_tasks
from agilequad.tasks.options import features_table

PAGE = Path(__file__).resolve().parents[1] / "docs" / "conventions.md"


def updated(text: str) -> str:
    tables = {"options:sim": options_table(SimOptions)}
    for task, cls in own_tasks().items():
        tables[f"options:{task}"] = options_table(cls.Options)
        tables[f"features:{task}"] = features_table(cls)
    return with_sections(text, PAGE, tables)


if __name__ == "__main__":
    check_or_write(PAGE, updated, __doc__)
