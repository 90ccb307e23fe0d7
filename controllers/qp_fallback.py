r"""The one module that touches DAQP: what a tick does when OSQP's solve fails.

Two stages, tried in order on the *same* assembled problem

.. math::

    \min_x \tfrac12 x^T P x + q^T x \quad \text{s.t.} \quad l \le A x \le u

1. **Exact.** DAQP (a dual active-set method, exact to its tolerances: no iteration cap reached in
   practice on a 32-variable, 102-row problem) solves it as it stands. It is used where ADMM stalls:
   measured on ``slope`` at mu 0.5, the first failed tick was ``maximum iterations reached`` after
   OSQP's 2000 iterations (5,875 from a cold start) on a problem DAQP solved in 55 iterations,
   74 us, with every constraint met to 2e-11.
2. **Relaxed.** When DAQP finds the problem infeasible, the lowest-priority hard rows give way:
   the stance soles' "does not accelerate" rows (3. in :class:`controllers.wbc.WholeBodyController`),
   which are a demand of the controller, not physics (a foot whose contact cannot hold starts to
   tip or lift). Each such row gets a slack e_r, J_s a - e = b, costed ½ ``slack_weight`` e_r²
   (per (m/s²)² or (rad/s²)²). Everything that is physics stays hard: the floating-base dynamics,
   the torque limits, unilateral corner forces and their friction pyramids. With the sole rows
   relaxed the problem is always feasible (a is then free to meet the dynamics and the torque
   rows with any admissible forces), so the relaxed stage fails only when the solver does.

The relaxed solution reports the slack used (its largest |e_r|, in m/s² or rad/s²): how far the
commanded stance acceleration is from "the foot stays put". A solution's constraint residual is
checked (``residual_tolerance``) before it is handed back; a failed stage's iterate never is.
"""

from __future__ import annotations

import math
import time
from ctypes import c_int
from dataclasses import dataclass

import daqp
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

STAGE_NONE = ""
STAGE_EXACT = "exact"
STAGE_RELAXED = "relaxed"
STAGES = (STAGE_NONE, STAGE_EXACT, STAGE_RELAXED)

_DAQP_INF = 1e30  # DAQP reads bounds at or beyond this as infinite
_SENSE_INEQUALITY = 0
_SENSE_EQUALITY = 5  # DAQP: active (1) + immutable (4)
_EXIT_OPTIMAL = 1
_EXIT_INFEASIBLE = -1
_EXIT_TEXT = {
    2: "soft optimal",
    -1: "primal infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial active set",
}


@dataclass(frozen=True)
class FallbackConfig:
    """Settings of :class:`QPFallback`.

    Attributes:
        slack_weight: cost of a relaxed stance row's slack, per (m/s²)² or (rad/s²)². 1e6, against
            the CoM task's 10-100: measured on the ``slope`` mu 0.5 ticks where OSQP stalled
            on a feasible problem, the relaxed solution's slack was then at most 0.04 m/s² (at
            1e4: 1.4 m/s², at 1e2: 16 m/s²), so it degrades the motion tasks first.
        iter_limit: DAQP's active-set iteration cap (the walking problems take 35-65).
        residual_tolerance: largest constraint violation max(Ax - u, l - Ax) accepted, scaled by
            1 + |b| of the row.
    """

    slack_weight: float = 1e6
    iter_limit: int = 1000
    residual_tolerance: float = 1e-6

    def __post_init__(self) -> None:
        for name in ("slack_weight", "residual_tolerance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"FallbackConfig.{name} must be a finite number > 0, got {value!r}")
        if self.iter_limit < 1:
            raise ValueError(f"FallbackConfig.iter_limit must be >= 1, got {self.iter_limit!r}")


@dataclass(frozen=True)
class FallbackResult:
    """The outcome of :meth:`QPFallback.solve`.

    Attributes:
        stage: ``"exact"`` or ``"relaxed"`` when a solution was found, ``""`` when none.
        success: whether ``x`` may be used.
        x: the (n,) solution of the original variables, ``None`` unless ``success``.
        slack: the largest |e_r| of the relaxed rows (0 for the exact stage; nan on failure).
        status: what DAQP reported at the last stage tried.
        iterations: DAQP's iterations, both stages together.
        solve_time: wall time of both stages, in [s].
    """

    stage: str
    success: bool
    x: FloatArray | None
    slack: float
    status: str
    iterations: int
    solve_time: float


def _symmetric(p: FloatArray) -> FloatArray:
    """The full symmetric matrix whose upper triangle is ``p``'s (the lower one is not read)."""
    upper = np.triu(p)
    return np.asarray(upper + np.triu(p, 1).T, dtype=np.float64)


class QPFallback:
    """The two stages of the module docstring for problems of one shape (dense data).

    Args:
        config: settings.
    """

    def __init__(self, config: FallbackConfig | None = None):
        self.config = config or FallbackConfig()

    def _daqp(
        self, h: FloatArray, q: FloatArray, a: FloatArray, lower: FloatArray, upper: FloatArray
    ) -> tuple[FloatArray | None, int, int]:
        sense = np.where(lower == upper, _SENSE_EQUALITY, _SENSE_INEQUALITY).astype(c_int)
        bu = np.minimum(upper, _DAQP_INF)
        bl = np.maximum(lower, -_DAQP_INF)
        x, _, exitflag, info = daqp.solve(h, q, a, bu, bl, sense, iter_limit=self.config.iter_limit)
        iterations = int(info.get("iterations", 0)) if isinstance(info, dict) else 0
        if exitflag != _EXIT_OPTIMAL:
            return None, int(exitflag), iterations
        x = np.asarray(x, dtype=np.float64)
        ax = a @ x
        scale = 1.0 + np.abs(np.where(np.isfinite(upper), upper, np.where(np.isfinite(lower), lower, 0.0)))
        viol = np.maximum(ax - upper, lower - ax) / scale
        if not (np.isfinite(x).all() and float(np.max(viol, initial=0.0)) <= self.config.residual_tolerance):
            return None, 0, iterations
        return x, _EXIT_OPTIMAL, iterations

    def solve(
        self,
        p: FloatArray,
        q: FloatArray,
        a: FloatArray,
        lower: FloatArray,
        upper: FloatArray,
        relaxable: BoolArray,
    ) -> FallbackResult:
        """Try the exact stage, then (if it is infeasible) the one with ``relaxable`` rows relaxed.

        Args:
            p: (n, n) cost matrix; its upper triangle is read.
            q: (n,) linear cost.
            a: (m, n) constraint matrix.
            lower: (m,) lower bounds (-inf where free; equal to ``upper`` for an equality).
            upper: (m,) upper bounds (+inf where free).
            relaxable: (m,) the rows that may take a slack (rows free on both sides are skipped).
        """
        started = time.perf_counter()
        h = _symmetric(p)
        x, flag, iterations = self._daqp(h, q, a, lower, upper)
        if x is not None:
            return FallbackResult(STAGE_EXACT, True, x, 0.0, "solved", iterations, time.perf_counter() - started)
        if flag != _EXIT_INFEASIBLE:
            status = _EXIT_TEXT.get(flag, "solution failed its residual check")
            return FallbackResult(STAGE_NONE, False, None, math.nan, status, iterations, time.perf_counter() - started)
        rows = np.flatnonzero(relaxable & (np.isfinite(lower) | np.isfinite(upper)))
        n, k = len(q), len(rows)
        a2 = np.zeros((a.shape[0], n + k))
        a2[:, :n] = a
        a2[rows, n + np.arange(k)] = -1.0
        h2 = np.zeros((n + k, n + k))
        h2[:n, :n] = h
        h2[n:, n:] = np.eye(k) * self.config.slack_weight
        q2 = np.concatenate([q, np.zeros(k)])
        x2, flag2, it2 = self._daqp(h2, q2, a2, lower, upper)
        elapsed = time.perf_counter() - started
        if x2 is None:
            status = "relaxed: " + _EXIT_TEXT.get(flag2, "solution failed its residual check")
            return FallbackResult(STAGE_NONE, False, None, math.nan, status, iterations + it2, elapsed)
        slack = float(np.max(np.abs(x2[n:]), initial=0.0))
        return FallbackResult(STAGE_RELAXED, True, x2[:n].copy(), slack, "solved relaxed", iterations + it2, elapsed)
