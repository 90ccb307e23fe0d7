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
MAX_SHARE = 0.5  # the largest share of the total mass one leg segment may have (two legs)
SEGMENT_SHARES = ("thigh_mass", "shank_mass", "foot_mass")  # shares of the total mass
SEGMENT_LENGTHS = (  # m, signed
    "thigh_com",
    "shank_com",
    "foot_com_x",
    "foot_com_z",
    "upper_com_above_hip",
    "upper_com_ahead_of_hip",
)
SEGMENT_FIELDS = (*SEGMENT_SHARES, *SEGMENT_LENGTHS)  # the segment hip model's (planner.hip_model)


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
        knee_flexion: the knee's flexion limit, rad (> 0).
        thigh_mass, shank_mass, foot_mass: each leg's segments' shares of the total mass (the
            ``"segments"`` hip model, :mod:`planner.hip_model`).
        thigh_com, shank_com: the thigh's CoM from the hip and the shank's from the knee along
            the segment, m.
        foot_com_x, foot_com_z: the foot's CoM from the ankle joint centre along the sole's x
            and z axes, m.
        upper_com_above_hip, upper_com_ahead_of_hip: the CoM of everything but the legs above and
            ahead of the hip joint centres' midpoint (upright pelvis), m.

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
    knee_flexion: float
    thigh_mass: float
    shank_mass: float
    foot_mass: float
    thigh_com: float
    shank_com: float
    foot_com_x: float
    foot_com_z: float
    upper_com_above_hip: float
    upper_com_ahead_of_hip: float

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
        for name in SEGMENT_SHARES:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 <= value < MAX_SHARE):
                raise SpecError(
                    [SpecProblem(f"body.{name}", value, f"a share of the total mass in [0, {MAX_SHARE:g})")]
                )
        legs = 2.0 * (self.thigh_mass + self.shank_mass + self.foot_mass)
        if legs >= 1.0:
            raise SpecError(
                [
                    SpecProblem(
                        "body.thigh_mass", self.thigh_mass, "two legs' shares summing below 1", f"they sum to {legs:g}"
                    )
                ]
            )
        for name in ("ankle_x", "com_ahead_of_hip", *SEGMENT_LENGTHS):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and abs(value) < MAX_LENGTH):
                raise SpecError(
                    [SpecProblem(f"body.{name}", value, f"a number in (-{MAX_LENGTH:g}, {MAX_LENGTH:g}) m")]
                )
        for name in ("dorsiflexion", "plantarflexion"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and 0 < value < math.pi / 2):
                raise SpecError([SpecProblem(f"body.{name}", value, "a number in (0, pi/2) rad")])
        if not (isinstance(self.knee_flexion, int | float) and 0 < self.knee_flexion < math.pi):
            raise SpecError([SpecProblem("body.knee_flexion", self.knee_flexion, "a number in (0, pi) rad")])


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
    knee_flexion=2.4,
    thigh_mass=0.1,
    shank_mass=0.0465,
    foot_mass=0.0145,
    thigh_com=0.1941,
    shank_com=0.1949,
    foot_com_x=0.05,
    foot_com_z=-0.0357,
    upper_com_above_hip=0.329936,
    upper_com_ahead_of_hip=0.0,
)
"""``models/biped``: the presets' defaults are chosen for it."""
