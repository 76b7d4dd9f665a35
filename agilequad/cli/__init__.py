"""The ``agilequad`` command (top of the layering: it may use every part, nothing uses it)."""

from agilequad.cli.app import build_parser, main
from agilequad.cli.common import CLIError

__all__ = ["CLIError", "build_parser", "main"]
