"""The package version, in a module of its own so any layer can read it without import cycles."""

__version__ = "0.2.0"
