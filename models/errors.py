"""Typed exceptions of :mod:`models`: one root, :class:`RobotError`.

Every message names the robot file or model element, the offending value, what was expected (the
naming contract of ``models/README.md``) and a hint.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def describe(what: str, value: Any, expected: str, hint: str = "") -> str:
    """The standard message: ``<what>: got <value>, expected <expected> (<hint>)``."""
    text = f"{what}: got {value}, expected {expected}"
    return f"{text} ({hint})" if hint else text


class RobotError(Exception):
    """Root of every error raised by :mod:`models`."""


class RobotFileError(RobotError):
    """A robot path is missing, is not a robot folder or scene file, or does not compile."""


class ContractError(RobotError):
    """A compiled model breaks the naming contract (``models/README.md``): a missing or misplaced
    element, an unactuated joint, a sole that is not a rectangle of corner spheres on its site.
    """


class NameNotFound(ContractError, KeyError):
    """A named model element does not exist; the message lists the valid names of its kind."""

    def __init__(self, kind: str, name: str, valid: Iterable[str], hint: str = ""):
        names = sorted(valid)
        super().__init__(describe(f"{kind} name", repr(name), f"one of {names}", hint))
        self.kind = kind
        self.name = name
        self.valid = tuple(names)

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class StanceError(RobotError):
    """The standing pose solve was given a bad target or could not reach it."""


class InvalidTarget(StanceError):
    """A stance target is non-finite or malformed."""


class StanceUnreachable(StanceError):
    """The IK did not reach the stance targets within tolerance.

    Attributes:
        qpos: the best configuration found.
        com_error: its CoM error, in [m].
        foot_errors: per foot, its sole's position [m] and orientation [rad] errors.
        joints: the joints at a range end in the best pose (names).
    """

    def __init__(
        self, message: str, *, qpos: Any, com_error: float, foot_errors: Any, joints: tuple[str, ...] = ()
    ) -> None:
        super().__init__(message)
        self.qpos = qpos
        self.com_error = com_error
        self.foot_errors = foot_errors
        self.joints = joints
