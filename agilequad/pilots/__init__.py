"""Trained pilots shipped with the package: a zip and its model card (JSON) per pilot, named by
the pilot (``flip``, ``double-flip``, ``racer``, ...); a card's ``task`` says which task it flies."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def pilot_path(task: str) -> Path:
    """Path of the bundled pilot zip of ``task`` (may not exist in a source checkout)."""
    return Path(str(resources.files("agilequad.pilots").joinpath(f"{task}.zip")))


def card_path(task: str) -> Path:
    return pilot_path(task).with_suffix(".json")


def bundled_names() -> list[str]:
    """Names of the pilots shipped with the package (those with a zip)."""
    folder = Path(str(resources.files("agilequad.pilots")))
    return sorted(p.stem for p in folder.glob("*.zip"))
