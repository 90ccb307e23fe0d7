"""The exit code and the one-line message of every error a footplace command reports
(:mod:`planner.exitcodes` holds the table; no command prints a traceback for these).
"""

from __future__ import annotations

from experiments.errors import ExperimentError, RunDirError
from experiments.rundir import Interrupted
from models.errors import RobotError
from planner import exitcodes
from planner.errors import PlanError, SpecError

_TABLE: tuple[tuple[type[BaseException], str, int], ...] = (
    (SpecError, "invalid spec: ", exitcodes.USAGE),
    (PlanError, "planning failed: ", exitcodes.PLAN),
    (RobotError, "robot: ", exitcodes.USAGE),
    (RunDirError, "", exitcodes.IO),
    (ExperimentError, "", exitcodes.USAGE),
    (OSError, "", exitcodes.IO),
)


def exit_for(exc: BaseException) -> tuple[int, str] | None:
    """``(exit code, message)`` for an error a command reports, or ``None`` for a bug."""
    if isinstance(exc, Interrupted | KeyboardInterrupt):
        return exitcodes.INTERRUPTED, f"interrupted ({exc or 'SIGINT'}) before the run started; nothing was written"
    for kind, prefix, code in _TABLE:
        if isinstance(exc, kind):
            return code, f"error: {prefix}{exc}"
    return None
