"""Errors a user can cause and fix. The CLI prints these as one line; anything else is a bug
and keeps its traceback."""

from __future__ import annotations


class UserError(Exception):
    """A mistake in what the user asked for, with what to do about it in the message."""


class OptionError(UserError, ValueError):
    """An env, task or vehicle option that is unknown or out of range."""


class ConfigError(UserError, ValueError):
    """A training configuration mistake (profile, hyperparameter, curriculum)."""


class ModelFileError(UserError, ValueError):
    """A model file that is missing, unreadable or not an agilequad model."""
