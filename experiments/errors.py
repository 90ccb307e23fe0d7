"""Typed exceptions of the experiments layer (one root, ``ExperimentError``)."""

from __future__ import annotations


class ExperimentError(Exception):
    """Root of every error raised by :mod:`experiments`."""


class ConfigError(ExperimentError):
    """A command-line or run configuration value is invalid."""


class RunDirError(ExperimentError):
    """The output directory cannot be used (not writable, holds another kind of run)."""


class RunDirExists(RunDirError):
    """The output directory already holds a run (use another ``--out``, or ``--force``)."""


class TooLarge(ConfigError):
    """A walk would take more memory than the limit (``planner.budget.MEMORY_LIMIT``)."""
