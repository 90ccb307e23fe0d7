"""Typed exceptions of :mod:`controllers`: one root, :class:`ControllerError`.

Every message names what failed and where (a step index, a time in [s], a model element or a
QP row block), the offending value, what was expected and a hint on how to fix it.
"""

from __future__ import annotations


class ControllerError(Exception):
    """Root of every error raised by :mod:`controllers`."""


class ModelMismatch(ControllerError):
    """An input does not belong to the controller's model (a ``q_start`` of another size, an
    injected solver of another shape). A model that breaks the naming contract raises
    :class:`models.ContractError` instead.
    """


class InvalidPlan(ControllerError):
    """The plan cannot be tracked at all: partial, without trajectory, non-finite samples, or a
    joint trajectory that does not belong to this model/plan.
    """


class NonFiniteValue(ControllerError):
    """A target, a velocity or QP data is NaN or infinite (mink and OSQP accept NaN silently)."""


class UnreachablePlan(ControllerError):
    """The legs cannot reach the plan's CoM and foot poses at some sample.

    Attributes:
        step: spec step index active at ``time`` (``None`` during the start/stop stance).
        time: plan time of the first offending sample, in [s].
        quantity: which residual failed (``"com"``, ``"left foot position"``, ...).
        value: the residual, in [m] or [rad].
        limit: the tolerance it exceeded, same unit.
        joints: the joints at a range end in the failing pose (names).
    """

    def __init__(
        self,
        message: str,
        *,
        step: int | None,
        time: float,
        quantity: str,
        value: float,
        limit: float,
        joints: tuple[str, ...] = (),
    ):
        super().__init__(message)
        self.step = step
        self.time = time
        self.quantity = quantity
        self.value = value
        self.limit = limit
        self.joints = joints


class QPDataError(ControllerError):
    """QP data handed to the backend is malformed: non-finite entries, wrong shapes, l > u."""


class QPSetupError(ControllerError):
    """OSQP refused the problem at setup (e.g. a non-convex P)."""
