"""What the scripts that write generated sections of a docs page share: fill the page's marked
sections, and a ``--check`` that only says whether the page is current (the tests run it)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from agilequad.files import with_section


def with_sections(text: str, page: Path, sections: dict[str, str]) -> str:
    """``text`` with each marked section ``name`` replaced by its body; a missing one stops the script."""
    for name, body in sections.items():
        try:
            text = with_section(text, name, body, append=False)
        except ValueError:
            raise SystemExit(f"{page}: no {name} section") from None
    return text


def check_or_write(page: Path, updated: Callable[[str], str], doc: str) -> None:
    """The scripts' command line: write ``updated(page's text)`` back, or with ``--check`` exit 1
    if that would change the page."""
    check_or_write_pages({page: updated}, doc)


def check_or_write_pages(updates: dict[Path, Callable[[str], str]], doc: str) -> None:
    """:func:`check_or_write` over several pages; ``--check`` names the stale ones."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="only check; exit 1 if out of date")
    args = parser.parse_args()
    stale = []
    for page, updated in updates.items():
        text = page.read_text()
        new = updated(text)
        if new == text:
            continue
        stale.append(page.name)
        if not args.check:
            page.write_text(new)
    if args.check and stale:
        sys.exit(f"out of date: {', '.join(stale)}")
