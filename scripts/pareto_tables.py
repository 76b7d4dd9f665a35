"""Write docs/agility.md's Pareto tables from the bundled dial pilots' cards.

    python scripts/pareto_tables.py [--check]

One table per pilot whose card carries a ``pareto`` section (`agilequad pareto`), and its plot,
docs/img/pareto_<pilot>.png. With ``--check``, only check the page (exit 1 if it is out of date;
tests/test_docs.py runs the same check).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from _generated import check_or_write, with_sections

from agilequad.evaluation.agility import ParetoRow, pareto_table, plot_pareto
from agilequad.pilots import bundled_names, card_path

PAGE = Path(__file__).resolve().parents[1] / "docs" / "agility.md"
WHAT = {"slalom": " (the report's course)", "racer": " (a random course per episode, each with its own optimum)"}


def dial_pilots() -> dict[str, tuple[dict, list[ParetoRow]]]:
    """Name -> (card, Pareto rows) of every bundled pilot whose card has a Pareto table."""
    out = {}
    for name in bundled_names():
        card = json.loads(card_path(name).read_text())
        if "pareto" in card:
            out[name] = (
                card,
                [ParetoRow(**{**r, "success_ci95": tuple(r["success_ci95"])}) for r in card["pareto"]["rows"]],
            )
    return out


def section() -> str:
    parts = []
    for name, (card, rows) in dial_pilots().items():
        parts.append(f"**{name}**{WHAT.get(name, '')}: `{card['pareto']['command']}`\n\n{pareto_table(rows)}\n\n"
                     f"![{name}: time against success at five settings](img/pareto_{name}.png)")  # fmt: skip
    return "\n\n".join(parts)


def updated(text: str) -> str:
    return with_sections(text, PAGE, {"pareto-tables": section()})


if __name__ == "__main__":
    check_or_write(PAGE, updated, __doc__)
    if "--check" not in sys.argv:
        for name, (_, rows) in dial_pilots().items():
            plot_pareto(rows, PAGE.parent / "img" / f"pareto_{name}.png", f"{name}: time against success, dial 0 to 1")
