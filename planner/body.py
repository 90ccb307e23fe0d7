"""The few numbers of a robot the planner uses, as plain data (the planner imports no MuJoCo).

The experiments read them from the robot's description (``models.RobotDescription``) and hand them
to the presets (:func:`planner.presets.build_preset`) and the friction check
(:func:`planner.feasibility.check_plan`); without a robot, :data:`REFERENCE_BODY` is
``models/biped``'s, and a test holds the two equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.errors import SpecError, SpecProblem

SOLE_MARGIN = 0.02  # m added to a sole's length and width for the swing's clearance rectangle
MAX_LENGTH = 10.0  # m, the largest body dimension accepted


@dataclass(frozen=True)
class Body:
    """A robot as a preset and the friction check see it (SI units).

    Attributes:
        leg_length: hip joint centre to the sole with a straight knee, m.
        sole_length: the rigid sole's contact length, m.
        sole_width: its width, m.
    """

    leg_length: float
    sole_length: float
    sole_width: float

    def __post_init__(self) -> None:
        for name in ("leg_length", "sole_length", "sole_width"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 < value < MAX_LENGTH):
                raise SpecError([SpecProblem(f"body.{name}", value, f"a number in (0, {MAX_LENGTH:g}) m")])


REFERENCE_BODY = Body(leg_length=0.97, sole_length=0.24, sole_width=0.10)
"""``models/biped``: the presets' defaults are chosen for it."""
