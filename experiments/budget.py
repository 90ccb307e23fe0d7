"""A walk's memory, estimated after planning and before the IK, the controller or the log
allocate anything, against the same documented limit as plans (``planner.budget.MEMORY_LIMIT``).

Measured with ``tracemalloc`` on a 4-step ``flat`` walk (3,869 plan samples): the plan keeps 344
bytes a sample and writing ``plan.json`` peaks at 3,090 more; the IK peaks at 880 bytes a sample
(565 kept), the controller's references keep 675 (700 at their peak); the per-tick log keeps 718
bytes a tick. :data:`WALK_BYTES_PER_SAMPLE` and :data:`LOG_BYTES_PER_TICK` round these up, and a
test holds the estimate above what a real walk measures.
"""

from __future__ import annotations

import math

from experiments.errors import TooLarge
from planner.budget import MEMORY_LIMIT, gib

WALK_BYTES_PER_SAMPLE = 6144  # bytes per plan sample: plan, plan.json, IK, controller references
LOG_BYTES_PER_TICK = 1024  # bytes per control tick of the log


def walk_bytes(plan_samples: int, ticks: int) -> float:
    """Estimated peak memory of a walk, in bytes."""
    return float(plan_samples) * WALK_BYTES_PER_SAMPLE + float(ticks) * LOG_BYTES_PER_TICK


def check_walk_size(
    plan_samples: int, duration: float, tail: float, timestep: float, limit: float = MEMORY_LIMIT
) -> int:
    """The number of control ticks of a walk, or :class:`~experiments.errors.TooLarge`.

    Args:
        plan_samples: samples of the plan's trajectory.
        duration: the plan's duration, in [s].
        tail: simulated time after it, in [s].
        timestep: the physics (and control) period, in [s].
        limit: bytes the walk may take.
    """
    ticks = math.ceil((duration + tail) / timestep)
    estimate = walk_bytes(plan_samples, ticks)
    if estimate > limit:
        raise TooLarge(
            f"walk: expected at most {gib(limit)} of memory (planner.budget.MEMORY_LIMIT), got an estimated "
            f"{gib(estimate)}: {plan_samples:,} plan samples x {WALK_BYTES_PER_SAMPLE} B + {ticks:,} ticks "
            f"({duration:.3g} s of plan + tail {tail:g} s at {timestep:g} s) x {LOG_BYTES_PER_TICK} B; "
            "plan fewer steps, a coarser dt, or a shorter --tail"
        )
    return ticks
