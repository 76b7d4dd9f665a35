"""Rewrite the tables of docs/conventions.md from the declarations: the simulation's options
(SimOptions), and each task's options and reward features (its Options and feature_docs).

    python scripts/option_tables.py [--check]

With ``--check``, exit 1 if the page is out of date (the test suite runs the same check).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agilequad.envs import SimOptions
from agilequad.files import with_section
from agilequad.tasks import options_table, own_tasks
from agilequad.tasks.options import features_table

PAGE = Path(__file__).resolve().parents[1] / "docs" / "conventions.md"


def updated(text: str) -> str:
    tables = {"options:sim": options_table(SimOptions)}
    for task, cls in own_tasks().items():
        tables[f"options:{task}"] = options_table(cls.Options)
        tables[f"features:{task}"] = features_table(cls)
    for name, table in tables.items():
        try:
            text = with_section(text, name, table, append=False)
        except ValueError:
            raise SystemExit(f"{PAGE}: no {name} section") from None
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only check; exit 1 if out of date")
    args = parser.parse_args()
    text = PAGE.read_text()
    new = updated(text)
    if args.check:
        sys.exit(0 if new == text else 1)
    PAGE.write_text(new)


if __name__ == "__main__":
    main()
