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
    """A robot as a preset and the friction check see it (SI units; angles in rad).

    Attributes:
        leg_length: hip joint centre to the sole with a straight knee, m.
        sole_length: the rigid sole's contact length, m.
        sole_width: its width, m.
        thigh, shank: hip to knee and knee to ankle joint centres, m.
        ankle_height: ankle joint centre above the sole plane, m.
        ankle_x: ankle joint centre ahead of the sole centre, m (< 0: behind).
        toe, heel: toe edge ahead of and heel edge behind the sole centre, m.
        hip_width: each hip joint centre beside the pelvis centre, m.
        com_above_hip: CoM above the hip joint centres at the robot's standing keyframe, m.
        com_ahead_of_hip: CoM ahead of the hip joint centres there, m (< 0: behind).
        dorsiflexion, plantarflexion: the ankle pitch limits, rad (both > 0).

    The leg fields fill the spec's ``[reach]`` table (:func:`planner.presets.build_preset`).
    """

    leg_length: float
    sole_length: float
    sole_width: float
    thigh: float
    shank: float
    ankle_height: float
    ankle_x: float
    toe: float
    heel: float
    hip_width: float
    com_above_hip: float
    com_ahead_of_hip: float
    dorsiflexion: float
    plantarflexion: float

    def __post_init__(self) -> None:
        for name in (
            "leg_length",
            "sole_length",
            "sole_width",
            "thigh",
            "shank",
            "ankle_height",
            "toe",
            "heel",
            "hip_width",
            "com_above_hip",
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 < value < MAX_LENGTH):
                raise SpecError([SpecProblem(f"body.{name}", value, f"a number in (0, {MAX_LENGTH:g}) m")])
        for name in ("ankle_x", "com_ahead_of_hip"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and abs(value) < MAX_LENGTH):
                raise SpecError(
                    [SpecProblem(f"body.{name}", value, f"a number in (-{MAX_LENGTH:g}, {MAX_LENGTH:g}) m")]
                )
        for name in ("dorsiflexion", "plantarflexion"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 < value < math.pi / 2):
                raise SpecError([SpecProblem(f"body.{name}", value, "a number in (0, pi/2) rad")])


REFERENCE_BODY = Body(
    leg_length=0.97,
    sole_length=0.24,
    sole_width=0.10,
    thigh=0.4484,
    shank=0.4502,
    ankle_height=0.0714,
    ankle_x=-0.05,
    toe=0.12,
    heel=0.12,
    hip_width=0.09,
    com_above_hip=0.107059,
    com_ahead_of_hip=0.021914,
    dorsiflexion=0.9,
    plantarflexion=0.9,
)
"""``models/biped``: the presets' defaults are chosen for it."""
