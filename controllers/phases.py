"""Which part of a plan a time belongs to, for messages and logs.

A plan's footholds (``plan.footholds``) each hold one foot from ``land_time`` to ``lift_time``;
between two footholds of the same foot that foot swings. At a time t the *step* is the spec step
the swinging foot is travelling to, or, in double support, the step most recently landed on
(``None`` during the start and stop stances, whose footholds carry no step index).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planner.plan import Foothold, Plan
from planner.side import Side


def footholds_of(plan: Plan, side: Side) -> tuple[Foothold, ...]:
    """The footholds of one foot, in time order."""
    return tuple(sorted((f for f in plan.footholds if f.foot is side), key=lambda f: f.land_time))


def pivot_heights(plan: Plan) -> NDArray[np.float64]:
    """Per trajectory sample (N,), the height of the single-contact step's foothold (its CoP
    height, where its pendulum pivots: a rolling sole's edge stays on it), step k from the
    transition before it to the one after it, m.
    """
    tr = plan.trajectory
    assert tr is not None
    n = len(tr.t)
    bounds = [0, *(min(round(x.time / tr.dt), n) for x in plan.transitions), n]
    z = np.empty(n)
    for i, step in enumerate(plan.steps):
        z[bounds[i] : bounds[i + 1]] = step.cop[2]
    return z


def _lift(f: Foothold) -> float:
    return math.inf if f.lift_time is None else f.lift_time


def step_at(plan: Plan, t: float) -> tuple[int | None, str]:
    """The step active at plan time ``t`` (see the module docstring) and a short description.

    Args:
        plan: a complete plan.
        t: plan time, in [s].

    Returns:
        ``(step, text)``, e.g. ``(3, "step 3: left foot swinging, right foot on step 2")``.
    """
    swinging: list[tuple[Side, Foothold]] = []
    standing: list[Foothold] = []
    for side in Side:
        holds = footholds_of(plan, side)
        on = [f for f in holds if f.land_time <= t < _lift(f)]
        if on:
            standing.append(on[0])
            continue
        ahead = [f for f in holds if f.land_time > t]
        if ahead:
            swinging.append((side, ahead[0]))

    def name(f: Foothold) -> str:
        return "the start/stop stance" if f.step is None else f"step {f.step}"

    support = ", ".join(f"{f.foot.value} foot on {name(f)}" for f in standing) or "no foot on the ground"
    if swinging:
        side, target = swinging[0]
        return target.step, f"{side.value} foot swinging to {name(target)}, {support}"
    landed = [f for f in standing if f.step is not None]
    step = max(landed, key=lambda f: f.land_time).step if landed else None
    return step, f"double support, {support}"
