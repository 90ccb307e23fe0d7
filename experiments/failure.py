"""Why a run ended early, as a record: built from the typed exceptions (and the fall check) where
they happen, carried unchanged into ``metrics.json``, ``status.json`` and the report.

A report never re-reads English: the headline table's one-line reason is :meth:`Failure.short`,
made from the fields.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from controllers.errors import ControllerError, UnreachablePlan
from models.errors import RobotError, StanceUnreachable
from planner.errors import PlanError
from sim.errors import RiserTooClose, SimError, SimulationDiverged, TerrainError

MESSAGE_CHARS = 90  # a short reason falls back to this much of the message
LABELS = {"com": "CoM"}  # quantities as a table writes them


class FailureKind(enum.StrEnum):
    """What ended a run."""

    FELL = "fell"  # the robot fell (pelvis too low or torso tilted)
    CONTROLLER = "controller"  # the whole-body controller entered its safe mode (QP or schedule failure)
    UNREACHABLE = "unreachable"  # the IK cannot reach the plan (a joint limit, the legs' length)
    STANCE = "stance"  # the robot cannot take the plan's start stance
    PLANNER = "planner"  # the planner could not plan the spec
    TERRAIN = "terrain"  # a foothold too close to a riser, a heightfield that cannot be built
    SIMULATION = "simulation"  # MuJoCo diverged, or another simulation-layer error
    CONTROLLER_INPUT = "controller_input"  # the controllers refused their inputs
    ROBOT = "robot"  # the robot model breaks the naming contract
    INTERNAL = "internal"  # a bug (the traceback is kept)


@dataclass(frozen=True)
class Failure:
    """A run's failure (SI units; ``None`` where a field does not apply).

    Attributes:
        kind: what ended the run.
        message: the full message (the exception's text).
        time: simulation (plan) time, in [s].
        step: the spec step active then.
        quantity: the measured quantity that failed (``"pelvis height"``, ``"com"``, ...).
        value: its value, in SI units.
        limit: the limit it broke, same unit.
        joints: joints at a range end, by name.
    """

    kind: FailureKind
    message: str
    time: float | None = None
    step: int | None = None
    quantity: str | None = None
    value: float | None = None
    limit: float | None = None
    joints: tuple[str, ...] = ()

    def short(self) -> str:
        """One line for a table, from the fields (never parsed from the message)."""
        at = f" at step {self.step}" if self.step is not None else (f" at t = {self.time:.2f} s" if self.time else "")
        if self.kind is FailureKind.UNREACHABLE:
            joints = f": {', '.join(self.joints)} at its limit" if self.joints else ""
            quantity = LABELS.get(self.quantity or "", self.quantity)
            return f"IK out of reach{at}{joints} ({quantity} missed)"
        if self.kind is FailureKind.FELL:
            return f"fell{at} ({self.quantity} {self.value:.3g}, limit {self.limit:.3g})"
        if self.kind is FailureKind.STANCE:
            joints = f": {', '.join(self.joints)} at its limit" if self.joints else ""
            off = f" (CoM {self.value * 1e3:.0f} mm off)" if self.value is not None else ""
            return f"start stance out of reach{joints}{off}"
        if self.kind is FailureKind.TERRAIN and self.quantity:
            return f"foothold{at} {self.value:.3f} m from a riser (needs {self.limit:.3f} m)"
        return f"{self.kind.value}{at}: {self.message.split(';', 1)[0][:MESSAGE_CHARS]}"

    def to_json(self) -> dict[str, Any]:
        """Plain data (``kind`` as its string)."""
        out = asdict(self)
        out["kind"] = self.kind.value
        out["joints"] = list(self.joints)
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Failure:
        """The inverse of :meth:`to_json`."""
        return cls(
            kind=FailureKind(data["kind"]),
            message=str(data["message"]),
            time=data.get("time"),
            step=data.get("step"),
            quantity=data.get("quantity"),
            value=data.get("value"),
            limit=data.get("limit"),
            joints=tuple(data.get("joints") or ()),
        )


def _finite(x: Any) -> float | None:
    return float(x) if isinstance(x, int | float) and math.isfinite(x) else None


def from_exception(exc: BaseException, *, step: int | None = None) -> Failure:
    """The failure an exception of footplace's typed hierarchies stands for (``INTERNAL`` for any
    other exception: a bug).
    """
    message = str(exc)
    if isinstance(exc, UnreachablePlan):
        return Failure(
            FailureKind.UNREACHABLE,
            message,
            time=exc.time,
            step=exc.step,
            quantity=exc.quantity,
            value=exc.value,
            limit=exc.limit,
            joints=exc.joints,
        )
    if isinstance(exc, StanceUnreachable):
        return Failure(
            FailureKind.STANCE, message, time=0.0, quantity="com", value=_finite(exc.com_error), joints=exc.joints
        )
    if isinstance(exc, RobotError):
        return Failure(FailureKind.ROBOT, message)
    if isinstance(exc, PlanError):
        return Failure(FailureKind.PLANNER, message, step=exc.step)
    if isinstance(exc, RiserTooClose):
        return Failure(
            FailureKind.TERRAIN,
            message,
            step=exc.step,
            quantity="distance to a riser",
            value=exc.distance,
            limit=exc.required,
        )
    if isinstance(exc, TerrainError):
        return Failure(FailureKind.TERRAIN, message, step=step)
    if isinstance(exc, SimulationDiverged):
        return Failure(FailureKind.SIMULATION, message, time=exc.time, step=step, quantity=exc.kind)
    if isinstance(exc, SimError):
        return Failure(FailureKind.SIMULATION, message, step=step)
    if isinstance(exc, ControllerError):
        return Failure(FailureKind.CONTROLLER_INPUT, message, step=step)
    return Failure(FailureKind.INTERNAL, f"{type(exc).__name__}: {message}", step=step)
