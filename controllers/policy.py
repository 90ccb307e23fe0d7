r"""What the controller applies when the QP fails: hold, then a safe mode, then the run ends.

Modes (``TickResult.mode``):

* ``"ok"``: the solve succeeded; its torques are applied and remembered.
* ``"hold"``: the solve failed (or the controller flagged another failure); the last valid
  torques are applied again, for at most ``hold_ticks`` consecutive ticks. A success in
  between returns to ``"ok"``.
* ``"safe"``: entered after more than ``hold_ticks`` consecutive failed ticks, or immediately for
  a failure that is not a QP failure (e.g. a touchdown timeout). The joints are servoed to the
  pose they had on entering safe mode, with damping:

  .. math:: \tau = \mathrm{clip}(K_p (q_{hold} - q) - K_d \dot q,\ \tau_{min},\ \tau_{max})

  Safe mode is final: the run has ended as a controller failure (``failed`` is True and
  ``failure`` says why and when). The x of a failed solve is never used in any mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

MODE_OK = "ok"
MODE_HOLD = "hold"
MODE_SAFE = "safe"


@dataclass(frozen=True)
class TickFailure:
    """Why one tick could not apply a solve.

    Attributes:
        message: what happened, where and when.
        time: plan time of the tick, in [s].
        quantity: what failed (``"qp"``, ``"torque"``, ``"schedule"``).
        joint: the joint whose limit a solution broke, if any.
        value: the offending value (a torque, in [N m]), if any.
        limit: the limit it broke, if any.
    """

    message: str
    time: float
    quantity: str
    joint: str | None = None
    value: float | None = None
    limit: float | None = None

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True)
class FailurePolicyConfig:
    """Failure handling.

    Attributes:
        hold_ticks: consecutive failed ticks during which the last valid torques are held.
        safe_kp: safe-mode joint stiffness, in [N m/rad].
        safe_kd: safe-mode joint damping, in [N m s/rad].
    """

    hold_ticks: int = 5
    safe_kp: float = 300.0
    safe_kd: float = 20.0

    def __post_init__(self) -> None:
        if self.hold_ticks < 0:
            raise ValueError(f"FailurePolicyConfig.hold_ticks must be >= 0, got {self.hold_ticks}")
        if not (
            math.isfinite(self.safe_kp) and math.isfinite(self.safe_kd) and self.safe_kp >= 0 and self.safe_kd >= 0
        ):
            raise ValueError("FailurePolicyConfig.safe_kp and safe_kd must be finite and >= 0")


class FailurePolicy:
    """The state machine of the module docstring, over joint torques in dof order.

    Args:
        config: settings.
        tau_min, tau_max: joint torque limits (dof order), in [N m].
    """

    def __init__(self, config: FailurePolicyConfig, tau_min: FloatArray, tau_max: FloatArray):
        self.config = config
        self._tau_min = tau_min
        self._tau_max = tau_max
        self._last: FloatArray | None = None
        self._consecutive = 0
        self._q_hold: FloatArray | None = None
        self.mode = MODE_OK
        self.detail: TickFailure | None = None
        self.failed_ticks = 0

    @property
    def failed(self) -> bool:
        """Whether the run has ended as a controller failure (safe mode)."""
        return self.mode == MODE_SAFE

    @property
    def failure(self) -> str | None:
        """Why the run failed (``None`` while it has not)."""
        return None if self.detail is None else self.detail.message

    def _safe(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        if self._q_hold is None:
            self._q_hold = q.copy()
        tau = self.config.safe_kp * (self._q_hold - q) - self.config.safe_kd * qd
        return np.clip(tau, self._tau_min, self._tau_max)

    def apply(
        self, tau: FloatArray | None, q: FloatArray, qd: FloatArray, reason: TickFailure | None, fatal: bool = False
    ) -> tuple[FloatArray, str]:
        """Torques to apply this tick and the mode.

        Args:
            tau: the successful solve's joint torques, or ``None`` when this tick failed.
            q: current joint positions (dof order), in [rad].
            qd: current joint velocities (dof order), in [rad/s].
            reason: why this tick failed (``None`` on success).
            fatal: the failure skips the hold phase (not a QP failure).
        """
        if self.mode == MODE_SAFE:
            return self._safe(q, qd), MODE_SAFE
        if tau is not None and reason is None:
            self._consecutive = 0
            self._last = tau
            self.mode = MODE_OK
            return tau, MODE_OK
        self.failed_ticks += 1
        self._consecutive += 1
        if fatal or self._last is None or self._consecutive > self.config.hold_ticks:
            self.mode = MODE_SAFE
            if reason is not None and not (fatal or self._last is None):
                hold = self.config.hold_ticks
                text = f"{self._consecutive} consecutive failed ticks (hold_ticks {hold}); last: {reason.message}"
                reason = TickFailure(text, reason.time, reason.quantity, reason.joint, reason.value, reason.limit)
            self.detail = reason
            return self._safe(q, qd), MODE_SAFE
        self.mode = MODE_HOLD
        return self._last, MODE_HOLD
