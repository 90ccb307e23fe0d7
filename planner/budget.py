"""Bounded work: how much memory a plan (and a walk of it) will take, estimated before anything is
allocated, and the one documented limit above which footplace refuses to start.

A plan holds its time trajectory sampled every ``spec.dt`` (CoM, both feet: about 340 bytes a
sample), and ``Plan.to_json`` writes every sample as text; measured with ``tracemalloc`` on the
20-step ``flat`` preset (13,138 samples): planning peaks at 436 bytes a sample, ``to_json`` at
another 3,090. :data:`PLAN_BYTES_PER_SAMPLE` rounds their sum up, and a test holds the estimate
above what a real plan measures.

A spec that asks for more than :data:`MEMORY_LIMIT` (``dt = 1e-7`` s, a million steps) is refused
with :class:`PlanTooLarge`, a :class:`~planner.errors.SpecError` naming ``dt``, its value and the
limit, after the sagittal sweep (milliseconds) and before the first sample is allocated.
"""

from __future__ import annotations

import math

from planner.errors import SpecError, SpecProblem

MEMORY_LIMIT = 2 * 1024**3  # bytes: the most a plan (planner) or a walk (experiments) may allocate
PLAN_BYTES_PER_SAMPLE = 4096  # bytes per trajectory sample: plan() plus to_json(), measured 3,526


class PlanTooLarge(SpecError):
    """A plan would take more memory than the limit.

    Attributes:
        samples: trajectory samples it would hold.
        estimate: bytes it would take.
        limit: the limit, in bytes.
    """

    def __init__(self, problems: list[SpecProblem], *, samples: int, estimate: float, limit: float):
        super().__init__(problems)
        self.samples = samples
        self.estimate = estimate
        self.limit = limit


def samples(duration: float, dt: float) -> int:
    """Trajectory samples of a plan lasting ``duration`` [s] sampled every ``dt`` [s]."""
    return math.floor(duration / dt + 1e-9) + 1


def gib(n: float) -> str:
    """``n`` bytes in GiB, for messages."""
    return f"{n / 1024**3:.3g} GiB"


def check_plan_size(duration: float, dt: float, limit: float = MEMORY_LIMIT) -> int:
    """The number of samples of a plan of ``duration`` [s] at ``dt`` [s], or :class:`PlanTooLarge`.

    Raises:
        PlanTooLarge: the estimate exceeds ``limit`` bytes.
    """
    n = samples(duration, dt)
    estimate = float(n) * PLAN_BYTES_PER_SAMPLE
    if estimate > limit:
        floor = duration * PLAN_BYTES_PER_SAMPLE / limit
        problem = SpecProblem(
            "dt",
            dt,
            f"a sampling period >= {floor:.3g} s for this {duration:.3g} s plan",
            f"{n:,} samples x {PLAN_BYTES_PER_SAMPLE} B = {gib(estimate)} exceeds the {gib(limit)} limit "
            "(planner.budget.MEMORY_LIMIT); raise dt or plan fewer steps",
        )
        raise PlanTooLarge([problem], samples=n, estimate=estimate, limit=limit)
    return n
