"""Shared helpers for the benchmark scripts: machine description and docs table writing."""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path

from agilequad import files

DOCS = Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numba
    import numpy
    import torch

    return (
        f"{os.cpu_count()} CPU cores ({cpu}), Python {platform.python_version()}, numpy {numpy.__version__}, "
        f"numba {numba.__version__}, torch {torch.__version__}"
    )


def git_rev() -> str:
    try:
        return subprocess.check_output(["git", "rev-parse", "--short", "HEAD"], text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_section(name: str, body: str, page: Path = DOCS) -> None:
    """Replace (or append) the section between ``<!-- name:start -->`` and ``<!-- name:end -->`` of
    ``page`` (docs/benchmarks.md unless told)."""
    if not page.exists():
        page.parent.mkdir(parents=True, exist_ok=True)
        page.write_text("# Benchmarks\n")
    files.write_section(page, name, body)


def write_table(name: str, lines: list[str], script: str, conditions: str, pages: tuple[Path, ...] = (DOCS,)) -> None:
    """A table's lines and the line that reproduces it (the script, commit and run conditions),
    written as section ``name`` of each page."""
    body = "\n".join(
        [*lines, "", f"Reproduce: `.venv/bin/python benchmarks/{script}` (commit {git_rev()}; {conditions})."]
    )
    for page in pages:
        write_section(name, body, page)
