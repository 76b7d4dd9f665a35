"""Rewrite the option tables in docs/conventions.md from the declared options: the simulation's
(SimOptions) and each task's.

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

PAGE = Path(__file__).resolve().parents[1] / "docs" / "conventions.md"


def updated(text: str) -> str:
    for name, cls in {"sim": SimOptions, **{task: cls.Options for task, cls in own_tasks().items()}}.items():
        try:
            text = with_section(text, f"options:{name}", options_table(cls), append=False)
        except ValueError:
            raise SystemExit(f"{PAGE}: no options section for {name!r}") from None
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
