r"""Reference accelerations of the whole-body QP's tasks: feed-forward plus PD feedback.

For a position task with reference (p*, v*, a*) and measured (p, v):

.. math:: a_{des} = a^* + K_p (p^* - p) + K_d (v^* - v).

For an orientation task with reference (R*, omega*, alpha*) and measured (R, omega), all in the
world frame:

.. math:: \alpha_{des} = \alpha^* + K_p \log(R^* R^T)^\vee + K_d (\omega^* - \omega),

where log(R* Rᵀ)^v is the rotation vector taking the current orientation to the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

_SMALL_ANGLE = 1e-9  # rad, below which log(R) uses its first-order form
_NEAR_PI = 1e-6  # rad from pi where log(R) switches to the symmetric-part formula


@dataclass(frozen=True)
class PDGains:
    """Proportional and derivative gains of one task.

    Attributes:
        kp: stiffness, in [1/s^2].
        kd: damping, in [1/s].
    """

    kp: float
    kd: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kp) and math.isfinite(self.kd) and self.kp >= 0 and self.kd >= 0):
            raise ValueError(f"PD gains must be finite and >= 0, got kp={self.kp!r}, kd={self.kd!r}")

    @classmethod
    def critical(cls, frequency: float) -> PDGains:
        """Critically damped gains of natural frequency ``frequency`` in [rad/s]: kp = w^2, kd = 2 w."""
        return cls(frequency * frequency, 2.0 * frequency)


def rotation_log(r: FloatArray) -> FloatArray:
    """The rotation vector (axis * angle, angle in [0, pi]) of a rotation matrix."""
    cos = min(max((r[0, 0] + r[1, 1] + r[2, 2] - 1.0) * 0.5, -1.0), 1.0)
    angle = math.acos(cos)
    vee = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < _SMALL_ANGLE:
        return 0.5 * vee
    if math.pi - angle < _NEAR_PI:
        # R ~ 2 a a^T - I: a a^T = (R + I) / 2; its column with the largest diagonal is a * a_k
        outer = 0.5 * (r + r.T) * 0.5 + 0.5 * np.eye(3)
        k = int(np.argmax(np.diag(outer)))
        axis = outer[:, k] / math.sqrt(max(outer[k, k], _SMALL_ANGLE))
        return angle * axis / np.linalg.norm(axis)
    return (angle / (2.0 * math.sin(angle))) * vee


def orientation_error(r_ref: FloatArray, r: FloatArray) -> FloatArray:
    """log(R* Rᵀ)^v: world-frame rotation vector from ``r`` to ``r_ref``, in [rad]."""
    return rotation_log(r_ref @ r.T)


def jacobian_rate_product(j_now: FloatArray, j_prev: FloatArray, qd: FloatArray, dt: float) -> FloatArray:
    r"""J̇ q̇ by a backward difference of the Jacobian between ticks.

    MuJoCo has no ``jacDot`` for the subtree CoM or the centroidal momentum matrix, so:

    .. math:: \dot J \dot q \approx \frac{J(t) - J(t - \Delta t)}{\Delta t} \dot q(t),

    first-order accurate in Δt (the tick period).
    """
    return (j_now - j_prev) @ qd / dt
