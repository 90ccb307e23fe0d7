r"""The plan's clock re-timed from the measured CoM: where along the plan the walk really is.

The plan is a function of time, but the paper's plan is a *phase-space* one: each step's
sagittal phase curve ẋ(x) (Eqs. 10-11) says how fast the CoM should go where it is, not when it
should be there. Played by the clock, a push that slows the CoM leaves it further and further
behind a time-indexed reference (measured on ``slope``, Δv_x = -0.3 m/s at 3/8 of step 2: apex 3
0.37 s late, the CoM 0.185 m behind the reference when it fell), and the swing lands where the
plan's clock says rather than where the CoM needs it.

Here plan time τ is a state of the controller. Each tick it advances by

.. math:: \dot\tau = \mathrm{clip}\Big(1 + \frac{\dot x - \dot x^*(\tau) + k\,(x - x^*(\tau))}
          {\max(\dot x^*(\tau), v_{min})},\ r_{min},\ r_{max}\Big)

with x, ẋ the measured sagittal CoM and its velocity and x*, ẋ* the plan's. Where the plan
moves (ẋ* >= v_min), d/dt x*(τ) = ẋ*(τ) τ̇ = ẋ + k (x - x*(τ)): the reference's sagittal
position follows the measured one with time constant 1/k and no steady lag. The CoM task then
tracks the plan's sagittal velocity at τ, which is the phase curve's velocity at the CoM's
position ẋ*(x) up to that lag (phase-space tracking; within the rate bounds), and the
contact schedule, the swing feet and the posture follow the CoM's progress (their reference
rates are scaled by τ̇). The rate bounds keep the schedule moving: a CoM that stalls slows the
plan to ``rate_min``, not to a stop, and a fast one cannot skip it. With ``WBCConfig.retime`` 0
(the default) the controller has no clock and τ is the simulation time.

Known gaps (measured behaviour is with them): the CoM's lateral and vertical references and the
lateral replanning's CoM offset are read at τ but their rates are not scaled by τ̇; a late swing's
descent and the schedule's ``early_window`` and ``late_timeout`` run in plan time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.plan import Plan


@dataclass(frozen=True)
class ClockConfig:
    """Settings of :class:`PlanClock` (the gain k is ``WBCConfig.retime``).

    Attributes:
        rate_min, rate_max: bounds of dτ/dt, 0 < rate_min <= 1 <= rate_max.
        min_speed: floor of ẋ*(τ) in the rate's denominator, in [m/s] (the plan starts and ends
            at rest).
    """

    rate_min: float = 0.25
    rate_max: float = 2.0
    min_speed: float = 0.1

    def __post_init__(self) -> None:
        if not (0 < self.rate_min <= 1 <= self.rate_max < math.inf):
            raise ValueError(
                f"ClockConfig needs 0 < rate_min <= 1 <= rate_max < inf, got {self.rate_min!r}, {self.rate_max!r}"
            )
        if not (math.isfinite(self.min_speed) and self.min_speed > 0):
            raise ValueError(f"ClockConfig.min_speed must be finite and > 0, got {self.min_speed!r}")


class PlanClock:
    """τ(t) of the module docstring. Call :meth:`update` once per tick, in time order.

    Args:
        plan: the plan walked (its trajectory's CoM x and ẋ).
        gain: k, in [1/s], > 0.
        config: settings.
    """

    def __init__(self, plan: Plan, gain: float, config: ClockConfig | None = None):
        tr = plan.trajectory
        if tr is None:
            raise ValueError("plan has no trajectory")
        if not (math.isfinite(gain) and gain > 0):
            raise ValueError(f"PlanClock: gain must be finite and > 0, got {gain!r}")
        self.gain = float(gain)
        self.config = config or ClockConfig()
        self._t = np.asarray(tr.t, dtype=float)
        self._x = np.asarray(tr.com[:, 0], dtype=float)
        self._xd = np.asarray(tr.com_velocity[:, 0], dtype=float)
        self.duration = float(self._t[-1])
        self.tau = 0.0
        """Plan time at the last update, in [s]."""
        self.rate = 1.0
        """dτ/dt over the last update."""
        self._last: float | None = None

    def lag(self) -> float:
        """τ - t at the last update: < 0 when the walk is behind the plan, in [s]."""
        return self.tau - (self._last if self._last is not None else 0.0)

    def update(self, t: float, x: float, xd: float) -> float:
        """Advance to simulation time ``t`` with the measured sagittal CoM ``x`` [m] and its
        velocity ``xd`` [m/s]; returns τ.
        """
        if self._last is None:
            self._last = t
            self.tau = min(max(t, 0.0), self.duration)
            return self.tau
        dt = t - self._last
        self._last = t
        if dt <= 0:
            return self.tau
        cfg = self.config
        x_ref = float(np.interp(self.tau, self._t, self._x))
        plan_speed = float(np.interp(self.tau, self._t, self._xd))
        speed = max(plan_speed, cfg.min_speed)
        # (xd + k e) / xd* where the plan moves, without dividing by its near-zero speed where it does not
        self.rate = min(max(1.0 + (xd - plan_speed + self.gain * (x - x_ref)) / speed, cfg.rate_min), cfg.rate_max)
        self.tau = min(self.tau + self.rate * dt, self.duration)
        return self.tau
