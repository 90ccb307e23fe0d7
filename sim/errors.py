"""Typed exceptions of the simulation layer: one root, ``SimError``, and specific subclasses.

Every message names what went wrong and where (a step, a foot, an element name, a time), the
offending value, the expected range and a hint on how to fix it. A robot that breaks the naming
contract, or a stance it cannot take, raises :class:`models.RobotError` (the robot's package).
"""

from __future__ import annotations

from typing import Any

from models.errors import describe

__all__ = [
    "ControlError",
    "RenderError",
    "RiserTooClose",
    "SceneError",
    "SimError",
    "SimulationDiverged",
    "TerrainError",
    "describe",
]


class SimError(Exception):
    """Root of every error raised by :mod:`sim`."""


class TerrainError(SimError):
    """A heightfield cannot be built: bad cell size, margin, bounds or noise parameters."""


class RiserTooClose(TerrainError):
    """A foothold lies closer to a height jump (a riser, rasterised as a one-cell ramp) than half a
    sole length plus a cell.

    Attributes:
        step: spec step index of the foothold, or ``None`` for a start/stop stance foothold.
        foothold: index of the foothold in ``plan.footholds``.
        distance: distance from the foothold to the jump, in [m].
        required: the smallest allowed distance, in [m].
    """

    def __init__(self, message: str, *, step: int | None, foothold: int, distance: float, required: float):
        super().__init__(message)
        self.step = step
        self.foothold = foothold
        self.distance = distance
        self.required = required


class SceneError(SimError):
    """A scene cannot be composed: missing plan data, a bad robot file, penetration, friction."""


class ControlError(SimError):
    """A control vector is malformed or non-finite; nothing was stepped."""


class SimulationDiverged(SimError):
    """MuJoCo flagged a bad state (NaN/Inf/huge qpos, qvel or qacc) or dropped contacts.

    Attributes:
        time: simulation time at the start of the failed step, in [s].
        kind: the MuJoCo warning, e.g. ``"mjWARN_BADQACC"``.
        info: MuJoCo's ``lastinfo`` for it (usually the offending dof index).
        last_good_state: ``mj_getState(mjSTATE_INTEGRATION)`` after the last good step, so the
            failure can be replayed from there.
        ctrl: the control applied on the failed step.
    """

    def __init__(self, message: str, *, time: float, kind: str, info: int, last_good_state: Any, ctrl: Any):
        super().__init__(message)
        self.time = time
        self.kind = kind
        self.info = info
        self.last_good_state = last_good_state
        self.ctrl = ctrl


class RenderError(SimError):
    """Offscreen rendering is unavailable or a video could not be written."""
