"""The step spec: what a gait designer gives the planner (TOML, or JSON with the same structure).

The spec is loaded into frozen dataclasses. Every problem of a spec (unknown keys, wrong types,
non-finite numbers, out-of-range values, inconsistent steps) is collected and reported at once in
one :class:`~planner.errors.SpecError`, each naming its field path, the value and what was
expected. Angles are degrees in the file (``*_deg``) and radians in the dataclasses.

A spec file looks like this (every table but ``[[steps]]`` is optional)::

    name = "example"
    gravity = 9.81                 # m/s^2
    com_height = 0.9               # m; default CoM surface passes through (x_k, z_k + com_height)
    surface_blend = 0.1            # m of x over which each CoM-surface corner is rounded
    double_support_fraction = 0.25 # share of a step's apex-to-apex time spent in multi-contact
    dt = 0.001                     # s, sampling period of the time trajectories
    friction = 1.0                 # Coulomb friction coefficient of the terrain
    terrain_width = 2.0            # m, full width (y) of the default step boards
    ground_height = 0.0            # m, height outside every board
    com_surface = "fixed"          # "fixed" (through z_k + com_height) or "reach" (needs [reach])

    [reach]                        # the leg's reach: toe-off, heel/toe strike, reach margins
    thigh = 0.4484                 # m, hip to knee joint centre
    shank = 0.4502                 # m, knee to ankle joint centre
    ankle_height = 0.0714          # m, ankle joint centre above the sole plane
    ankle_x = -0.05                # m, ankle joint centre ahead of the sole centre (behind: < 0)
    toe = 0.12                     # m, toe edge ahead of the sole centre
    heel = 0.12                    # m, heel edge behind the sole centre
    hip_width = 0.09               # m, each hip joint centre beside the CoM's sagittal plane
    com_above_hip = 0.107059       # m, CoM above the hip joint centres (standing keyframe)
    com_ahead_of_hip = 0.021914    # m, CoM ahead of the hip joint centres (standing keyframe)
    knee_min_deg = 10.0            # least knee flexion counted as reachable
    margin = 0.01                  # m kept between the hip-to-ankle distance and the reach
    nominal_height = 1.0           # m, CoM above the footholds where reach allows ("reach" surface)
    least_height = 0.75            # m, the lowest the "reach" surface may go
    dorsiflexion_deg = 51.57       # the ankle's dorsiflexion limit (toe-off keeps below it)
    plantarflexion_deg = 51.57     # the ankle's plantarflexion limit
    ankle_margin_deg = 3.0         # kept from both ankle limits
    knee_flexion_deg = 137.51      # the knee's flexion limit (a swinging leg folds no further)
    knee_margin_deg = 5.0          # kept from it
    toe_off_max_deg = 30.0         # largest toe-off pitch of a trailing foot
    strike_max_deg = 15.0          # largest heel-strike / toe-strike pitch of a landing foot
    toe_off_peak = 0.15            # share of the swing at which the toe-off pitch peaks
    toe_off_swing = 0.5            # share of the swing by which the toe-off pitch is back at 0
    strike_swing = 0.3             # share of the swing in which the strike pitch builds up
    rolling = true                 # false: report the reach only, feet stay flat
    rockers = false                # true: the pendulum's pivot follows the sole's rockers: the
                                   # heel edge after a heel strike until the CoM passes it, the
                                   # toe edge once the CoM passes it (the heel lifts)
    rocker_min_deg = 10.0          # the least pitch of a rocker's roll (more where the leg needs it)
    rocker_lead = 0.0              # m: the heel lifts when the CoM is this far behind the toe edge
                                   # (and the heel rocker ends this far ahead of the heel edge)
    surface_fit = "lower"          # how the "reach" surface is fitted: "lower" (lowered where a
                                   # leg is short) or "band" (the highest smooth surface inside
                                   # the heights both legs and ankles allow)
    hip_model = "keyframe"         # where the hips are for a CoM: "keyframe" (the fixed offsets
                                   # above) or "segments" (the legs' mass moves with the feet)
    thigh_mass = 0.1               # a thigh's share of the total mass ("segments")
    shank_mass = 0.0465            # a shank's share
    foot_mass = 0.0145             # a foot's share
    thigh_com = 0.1941             # m, the thigh's CoM below the hip along the thigh
    shank_com = 0.1949             # m, the shank's CoM below the knee along the shank
    foot_com_x = 0.05              # m, the foot's CoM ahead of the ankle joint centre (sole axes)
    foot_com_z = -0.0357           # m, and above it (< 0: below)
    upper_com_above_hip = 0.329936 # m, CoM of all but the legs above the hip joint centres
    upper_com_ahead_of_hip = 0.0   # m, and ahead of them

    [initial]                      # CoM lateral state as it crosses the first step's apex
    com_y = 0.0
    com_vy = 0.0

    [start]                        # the standing double-support stance the plan starts from
    foot_x = -0.6                  # m, start foothold of the other foot (default: one step back)
    foot_y = 0.1                   # m (default: the lateral position of steps[1])
    duration = 0.7                 # s, rest -> first single support (default: automatic)
    hold = 0.5                     # s standing still before moving

    [stop]                         # the same for the final stance (foot_x default: one step on)

    [lateral]                      # lateral foot placement search (Eq. 18, Algorithm 1)
    tolerance = 1e-6               # m/s, |v_y| at each apex
    max_iterations = 20
    step_width_min = 0.05          # m, |y_k - y_{k-1}| on the correct side
    step_width_max = 0.6

    [swing]
    clearance = 0.05               # m above the terrain between footholds
    sole_length = 0.26             # m, the sole (plus a margin) whose clearance is checked
    sole_width = 0.12              # m
    lift_fraction = 0.15           # share of the swing spent lifting before moving horizontally
    touchdown_speed = 0.0          # m/s downward at the planned landing (0: land at rest)
    down_apex_share = 0.5          # share of a swing onto a lower board at which the foot is
                                   # at its apex (later: it descends at the end)
    up_apex_share = 0.7            # optional: the latest share of a swing onto a higher board
                                   # at which the foot may be at its apex (omitted: mid-swing)
    land_fraction = 0.15           # share of the swing spent descending after moving horizontally
                                   # (default: lift_fraction; more keeps the sole above unknown
                                   # bumps until it is over its foothold)

    [integrator]
    method = "exact"               # "exact" (closed form / spectral) or "paper" (Eqs. 15-17)
    epsilon = 1e-4                 # s, the paper's time step

    [[surface]]                    # optional explicit CoM surface vertices (x strictly increasing)
    x = -0.4
    z = 0.95

    [[terrain]]                    # optional explicit boards instead of one board per step
    centre = [1.0, 0.0, 0.2]       # m, a point of the board's top plane
    size = [1.75, 0.7]             # m, extent along x and y
    roll_deg = 0.0
    pitch_deg = 0.0

    [[steps]]
    x = 0.0                        # m, sagittal foothold (CoP), strictly increasing
    z = 0.0                        # m, foothold height at y = 0 (omit with [[terrain]])
    y = -0.1                       # m, required on the first step; omitted = searched
    apex_velocity = 0.6            # m/s, > 0
    roll_deg = 0.0                 # positive raises the +y side (omit with [[terrain]])
    pitch_deg = 0.0                # positive raises the +x side (omit with [[terrain]])
    foot = "right"                 # optional; first is "right" by default, sides alternate
    rocker_lead = 0.1              # optional, m: reach.rocker_lead for this step's toe rocker
                                   # and the next step's heel rocker (with reach.rockers)
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from planner.body import MAX_SHARE, REFERENCE_BODY, SEGMENT_FIELDS, SEGMENT_LENGTHS, SEGMENT_SHARES
from planner.errors import MISSING, SpecError, SpecProblem
from planner.side import Side

# ---------------------------------------------------------------------------------------------
# Bounds used by validation (all SI).
MAX_GRAVITY = 100.0  # m/s^2
MAX_COM_HEIGHT = 10.0  # m
MAX_BLEND = 2.0  # m
MAX_APEX_VELOCITY = 10.0  # m/s
MAX_TILT_DEG = 60.0  # deg, foothold roll and pitch
MAX_DT = 0.1  # s
MIN_DT = 1e-5  # s: 100 kHz, a hundred times the controllers' 1 kHz; finer sampling only costs memory
MIN_STEPS = 2
MAX_STEPS = 10_000  # [[steps]] entries (a plan's memory is estimated again before it is sampled)
MAX_ITERATIONS_CAP = 1000
MAX_FRICTION = 10.0
MAX_REACH_LENGTH = 5.0  # m, the largest leg dimension of [reach]
DEFAULT_TERRAIN_WIDTH = 2.0  # m
FORMAT_JSON_SUFFIXES = (".json",)


@dataclass(frozen=True)
class StepSpec:
    """One foothold and the sagittal apex velocity of the CoM over it.

    Attributes:
        x: sagittal foothold (CoP) position, m.
        z: foothold height at y = 0, m; ``None`` when read from explicit terrain boards.
        y: lateral foothold, m; ``None`` means found by the lateral search (Eq. 18).
        apex_velocity: sagittal CoM velocity when the CoM crosses ``x``, m/s.
        roll: foothold plane tilt about x, rad (positive raises the +y side); ``None`` = 0 or
            read from explicit terrain.
        pitch: tilt about y, rad (positive raises the +x side); ``None`` as for roll.
        foot: which foot stands on this foothold.
        rocker_lead: ``reach.rocker_lead`` for this step's toe rocker and the next step's heel
            rocker (the pair across the transition after this step, :mod:`planner.pipeline`), m;
            ``None``: ``reach.rocker_lead``. A person stepping up high rises on the stance toes
            early, which lifts the hip over the swing leg folding past the riser (Table I's
            0.385 m step up: its first stance).
    """

    x: float
    z: float | None
    y: float | None
    apex_velocity: float
    roll: float | None
    pitch: float | None
    foot: Side
    rocker_lead: float | None = None


@dataclass(frozen=True)
class SurfaceVertex:
    """A vertex of an explicit piecewise-linear CoM surface z(x), m."""

    x: float
    z: float


@dataclass(frozen=True)
class BoardSpec:
    """An explicit terrain board: a rectangle in x-y with a tilted planar top.

    Attributes:
        centre: a point (x, y, z) of the top plane, at the rectangle's centre, m.
        size: extent along x and y, m.
        roll: tilt about x, rad (positive raises the +y side).
        pitch: tilt about y, rad (positive raises the +x side).
    """

    centre: tuple[float, float, float]
    size: tuple[float, float]
    roll: float = 0.0
    pitch: float = 0.0


@dataclass(frozen=True)
class InitialLateral:
    """CoM lateral state as it crosses the first step's apex (m, m/s)."""

    com_y: float = 0.0
    com_vy: float = 0.0


@dataclass(frozen=True)
class StanceSpec:
    """A standing double-support stance at the start or the end of the plan.

    Attributes:
        foot_x: x of the other foot's foothold, m (``None``: one step length from the first /
            last foothold).
        foot_y: y of that foothold, m (``None``: the lateral position the same foot takes one
            step later / had one step earlier).
        duration: s between rest and single support (``None``: automatic, see
            :mod:`planner.stance`).
        hold: s of standing still at rest before the start / after the stop.
    """

    foot_x: float | None = None
    foot_y: float | None = None
    duration: float | None = None
    hold: float = 0.5


@dataclass(frozen=True)
class LateralSearchSpec:
    """Settings of the lateral foot placement search (Eq. 18, Algorithm 1).

    Attributes:
        tolerance: |v_y| at each apex below which the search stops, m/s.
        max_iterations: cap on secant iterations before the bracketing fallback.
        step_width_min: least lateral distance between consecutive footholds, m.
        step_width_max: largest lateral distance between consecutive footholds, m.
    """

    tolerance: float = 1e-6
    max_iterations: int = 20
    step_width_min: float = 0.05
    step_width_max: float = 0.6


@dataclass(frozen=True)
class SwingSpec:
    """Swing-foot trajectory settings.

    Attributes:
        clearance: least height of the sole above the obstacles under it (see
            :mod:`planner.swing`) and of the swing apex above both footholds, m.
        sole_length: length (along x) of the rectangle under the foot point checked for
            obstacles, m (the biped's 0.24 m sole plus a margin).
        sole_width: its width (along y), m.
        lift_fraction: share of the swing time at each end spent moving vertically only.
        touchdown_speed: downward speed of the sole at the planned landing, m/s (0: it lands at
            rest, as in the paper's Fig. 5; see :mod:`planner.swing`).
        down_apex_share: share of the swing at which a foot landing lower than it lifted is at
            its apex (0.5: mid-swing, as every other swing; later keeps the foot high, nearer the
            hip, while the stance heel is still down, and descends faster at the end).
        up_apex_share: the latest share of the swing at which a foot landing higher than it
            lifted may be at its apex (``None``: mid-swing, as every other swing). Given, the
            share used is the latest of :data:`planner.swing.UP_SHARES` from ``MIN_APEX_SHARE``
            to it whose apex is at most :data:`planner.swing.UP_APEX_TOLERANCE` above the least
            of theirs: with the riser far ahead the foot rises mostly after it has passed under
            the hip, where its knee would otherwise fold furthest (Table I's 0.385 m step up);
            with a riser just ahead of the lift-off foothold it rises early (a later apex would
            be much higher).
        land_fraction: share of the swing time at its landing end spent moving vertically only
            (``None``: ``lift_fraction``, the paper's symmetric swing). Larger, the sole is higher
            above its foothold where its horizontal motion ends, by at least ``clearance`` times
            s(land_fraction / (1 - descent start)) (s the min-jerk profile; 25 mm at 0.25 with
            the defaults): the margin a swing keeps for terrain the planner does not know
            (:mod:`planner.swing`).
    """

    clearance: float = 0.05
    sole_length: float = 0.26
    sole_width: float = 0.12
    lift_fraction: float = 0.15
    touchdown_speed: float = 0.0
    down_apex_share: float = 0.5
    land_fraction: float | None = None
    up_apex_share: float | None = None


@dataclass(frozen=True)
class IntegratorSpec:
    """Which integrator produces the phase curves.

    Attributes:
        method: ``"exact"`` (closed form on straight segments, spectral on blends) or
            ``"paper"`` (the Taylor scheme of Eqs. 15-17 with step ``epsilon``).
        epsilon: the paper's time step, s.
    """

    method: str = "exact"
    epsilon: float = 1e-4


INTEGRATOR_METHODS = ("exact", "paper")
COM_SURFACES = ("fixed", "reach")


@dataclass(frozen=True)
class ReachSpec:
    """The leg's reach and the rolling foot (:mod:`planner.reach`, :mod:`planner.rolling`); SI
    units, angles in radians (``*_deg`` in the file). The presets fill it from the robot; a
    field a spec file leaves out is :data:`~planner.body.REFERENCE_BODY`'s (``models/biped``).

    Attributes:
        thigh, shank: hip to knee and knee to ankle joint centres, m.
        ankle_height: ankle joint centre above the sole plane, m.
        ankle_x: ankle joint centre ahead of the sole centre along the sole's x, m (< 0: behind).
        toe, heel: toe edge ahead of and heel edge behind the sole centre, m.
        hip_width: lateral offset of each hip joint centre from the CoM, m.
        com_above_hip: CoM above the hip joint centres, m.
        com_ahead_of_hip: CoM ahead of the hip joint centres, m (< 0: behind).
        knee_min: least knee flexion counted as reachable (a straight knee is singular), rad.
        margin: distance kept between hip-to-ankle and the reach, m.
        nominal_height: CoM height above the footholds the ``"reach"`` surface keeps where the
            legs allow it, m (``None``: ``com_height``).
        least_height: the lowest CoM height above the footholds it may take, m.
        dorsiflexion, plantarflexion: the ankle pitch limits, rad (both > 0).
        ankle_margin: kept from both ankle limits, rad.
        knee_flexion: the knee's flexion limit, rad: a leg's hip-to-ankle distance is at least
            that of a knee flexed to ``knee_flexion - knee_margin`` (a swinging leg over a riser
            folds most).
        knee_margin: kept from it, rad.
        toe_off_max: largest toe-off pitch, rad.
        strike_max: largest heel- or toe-strike pitch, rad.
        toe_off_peak: share of the swing at which a toe-off pitch peaks (the foot keeps rolling
            up about its toe as it leaves the ground, which lifts the ankle towards the hip).
        toe_off_swing: share of the swing by which a toe-off pitch is back at zero.
        strike_swing: share of the swing over which a strike pitch builds up.
        rolling: plan toe-off and strikes; False: feet stay flat, the reach is only reported.
        rockers: the single-support pendulum turns about the heel edge after a heel strike until
            the CoM passes that edge, and about the toe edge once the CoM passes it
            (:class:`planner.motion.Rocker`), the foot rolling on that edge meanwhile: the
            strike lasts into single support and the toe-off starts there (the heel lifts);
            needs ``rolling`` and the exact integrator.
        rocker_min: the least pitch of a rocker's roll, rad (more where the leg needs it).
        rocker_lead: the heel lifts when the CoM is this far behind the toe edge, and the heel
            rocker ends this far ahead of the heel edge, m (0: over the edges; more lifts the
            heel earlier, the toe's pivot then braking the CoM until it passes the toe).
        surface_fit: how the ``"reach"`` surface is fitted: ``"lower"`` lowers it where a leg is
            short (:mod:`planner.reach_surface`), ``"band"`` takes the highest smooth surface
            inside the CoM heights both legs' reach and both ankles' limits allow
            (:mod:`planner.reach_band`).
        hip_model: where the hips are for a CoM (:mod:`planner.hip_model`): ``"keyframe"`` at the
            fixed offsets ``com_above_hip``, ``com_ahead_of_hip``; ``"segments"`` from the
            segments' masses below, the legs' mass moving with the feet.
        thigh_mass, shank_mass, foot_mass: a leg's segments' shares of the total mass.
        thigh_com, shank_com: the thigh's CoM from the hip, the shank's from the knee, m.
        foot_com_x, foot_com_z: the foot's CoM from the ankle joint centre in the sole's axes, m.
        upper_com_above_hip, upper_com_ahead_of_hip: the CoM of all but the legs from the hip
            joint centres' midpoint, m.
    """

    thigh: float = REFERENCE_BODY.thigh
    shank: float = REFERENCE_BODY.shank
    ankle_height: float = REFERENCE_BODY.ankle_height
    ankle_x: float = REFERENCE_BODY.ankle_x
    toe: float = REFERENCE_BODY.toe
    heel: float = REFERENCE_BODY.heel
    hip_width: float = REFERENCE_BODY.hip_width
    com_above_hip: float = REFERENCE_BODY.com_above_hip
    com_ahead_of_hip: float = REFERENCE_BODY.com_ahead_of_hip
    knee_min: float = math.radians(10.0)
    margin: float = 0.01
    nominal_height: float | None = None
    least_height: float = 0.75
    dorsiflexion: float = REFERENCE_BODY.dorsiflexion
    plantarflexion: float = REFERENCE_BODY.plantarflexion
    ankle_margin: float = math.radians(3.0)
    knee_flexion: float = REFERENCE_BODY.knee_flexion
    knee_margin: float = math.radians(5.0)
    toe_off_max: float = math.radians(30.0)
    strike_max: float = math.radians(15.0)
    toe_off_peak: float = 0.15
    toe_off_swing: float = 0.5
    strike_swing: float = 0.3
    rolling: bool = True
    rockers: bool = False
    rocker_min: float = math.radians(10.0)
    rocker_lead: float = 0.0
    surface_fit: str = "lower"
    hip_model: str = "keyframe"
    thigh_mass: float = REFERENCE_BODY.thigh_mass
    shank_mass: float = REFERENCE_BODY.shank_mass
    foot_mass: float = REFERENCE_BODY.foot_mass
    thigh_com: float = REFERENCE_BODY.thigh_com
    shank_com: float = REFERENCE_BODY.shank_com
    foot_com_x: float = REFERENCE_BODY.foot_com_x
    foot_com_z: float = REFERENCE_BODY.foot_com_z
    upper_com_above_hip: float = REFERENCE_BODY.upper_com_above_hip
    upper_com_ahead_of_hip: float = REFERENCE_BODY.upper_com_ahead_of_hip


_REACH_LENGTHS = (
    "thigh",
    "shank",
    "ankle_height",
    "ankle_x",
    "toe",
    "heel",
    "hip_width",
    "com_above_hip",
    "com_ahead_of_hip",
    "margin",
)
_REACH_SIGNED = ("ankle_x", "com_ahead_of_hip")
_REACH_ANGLES = (
    "knee_min",
    "dorsiflexion",
    "plantarflexion",
    "ankle_margin",
    "toe_off_max",
    "strike_max",
    "rocker_min",
)
_REACH_FOLD = ("knee_flexion", "knee_margin")  # read apart: the flexion limit passes 90 deg
_REACH_KEYS = (
    *_REACH_LENGTHS,
    "nominal_height",
    "least_height",
    *(f"{a}_deg" for a in _REACH_ANGLES),
    *(f"{a}_deg" for a in _REACH_FOLD),
    "toe_off_peak",
    "toe_off_swing",
    "strike_swing",
    "rolling",
    "rockers",
    "surface_fit",
    "rocker_lead",
    "hip_model",
    *SEGMENT_FIELDS,
)
SURFACE_FITS = ("lower", "band")
MIN_APEX_SHARE = 0.2  # the earliest and (1 -) the latest share of a swing its apex may be at
HIP_MODELS = ("keyframe", "segments")
# written only off their defaults
_REACH_NEW = ("rockers", "rocker_min", "rocker_lead", "surface_fit", "hip_model", *_REACH_FOLD, *SEGMENT_FIELDS)


@dataclass(frozen=True)
class GaitSpec:
    """A complete, validated step spec. Build it with :func:`load_spec` or :func:`spec_from_dict`."""

    name: str
    steps: tuple[StepSpec, ...]
    gravity: float = 9.81
    com_height: float = 0.9
    surface_blend: float = 0.1
    double_support_fraction: float = 0.25
    dt: float = 0.001
    friction: float = 1.0
    terrain_width: float = DEFAULT_TERRAIN_WIDTH
    ground_height: float = 0.0
    initial: InitialLateral = field(default_factory=InitialLateral)
    start: StanceSpec = field(default_factory=StanceSpec)
    stop: StanceSpec = field(default_factory=StanceSpec)
    lateral: LateralSearchSpec = field(default_factory=LateralSearchSpec)
    swing: SwingSpec = field(default_factory=SwingSpec)
    integrator: IntegratorSpec = field(default_factory=IntegratorSpec)
    surface: tuple[SurfaceVertex, ...] = ()
    terrain: tuple[BoardSpec, ...] = ()
    com_surface: str = "fixed"
    reach: ReachSpec | None = None

    def with_changes(self, **changes: Any) -> GaitSpec:
        """A copy with top-level fields replaced (validated again through a dict round trip)."""
        return spec_from_dict({**spec_to_dict(self), **changes}, source=f"{self.name} (modified)")


# ---------------------------------------------------------------------------------------------
# Reading and validation


class _Reader:
    """Collects problems while reading raw (TOML/JSON) values into typed fields."""

    def __init__(self) -> None:
        self.problems: list[SpecProblem] = []

    def problem(self, path: str, value: Any, expected: str, hint: str = "") -> None:
        self.problems.append(SpecProblem(path, value, expected, hint))

    def table(self, raw: Mapping[str, Any], key: str, path: str) -> Mapping[str, Any]:
        value = raw.get(key, {})
        if not isinstance(value, Mapping):
            self.problem(path, value, "a table")
            return {}
        return value

    def array_of_tables(self, raw: Mapping[str, Any], key: str, path: str) -> list[Mapping[str, Any]] | None:
        """The entries of ``[[key]]``; ``None`` (after naming the bad entries) when it is not an
        array of tables.
        """
        value = raw.get(key, [])
        if not isinstance(value, list):
            self.problem(path, value, "an array of tables", f"write [[{key}]] entries")
            return None
        bad = [i for i, v in enumerate(value) if not isinstance(v, Mapping)]
        for i in bad:
            self.problem(f"{path}[{i}]", value[i], "a table", f"write a [[{key}]] entry (set a field: {path}[{i}].x)")
        return None if bad else value

    def keys(self, raw: Mapping[str, Any], allowed: tuple[str, ...], path: str) -> None:
        prefix = f"{path}." if path else ""
        for key in raw:
            if key not in allowed:
                close = [a for a in allowed if similar(key, a)]
                hint = f"did you mean {close[0]!r}?" if close else "valid keys: " + ", ".join(allowed)
                self.problem(f"{prefix}{key}", raw[key], "no such key", hint)

    def number(
        self,
        raw: Mapping[str, Any],
        key: str,
        path: str,
        default: Any = MISSING,
        *,
        lo: float = -math.inf,
        hi: float = math.inf,
        lo_open: bool = False,
        hi_open: bool = False,
        unit: str = "",
    ) -> Any:
        """A finite float in [lo, hi] (open ends as flagged); returns ``default`` when absent."""
        full = f"{path}.{key}" if path else key
        value = raw.get(key, MISSING)
        if value is MISSING:
            if default is MISSING:
                self.problem(full, MISSING, f"a number{_in_range(lo, hi, lo_open, hi_open, unit)}")
            return default
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.problem(full, value, f"a number{_in_range(lo, hi, lo_open, hi_open, unit)}")
            return default if default is not MISSING else None
        value = float(value)
        if not math.isfinite(value):
            self.problem(full, value, f"a finite number{_in_range(lo, hi, lo_open, hi_open, unit)}")
            return default if default is not MISSING else None
        below = value <= lo if lo_open else value < lo
        above = value >= hi if hi_open else value > hi
        if below or above:
            self.problem(full, value, f"a number{_in_range(lo, hi, lo_open, hi_open, unit)}")
            return default if default is not MISSING else None
        return value

    def integer(self, raw: Mapping[str, Any], key: str, path: str, default: int, lo: int, hi: int) -> int:
        full = f"{path}.{key}" if path else key
        value = raw.get(key, MISSING)
        if value is MISSING:
            return default
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            self.problem(full, value, f"an integer in [{lo}, {hi}]")
            return default
        return int(value)

    def string(self, raw: Mapping[str, Any], key: str, path: str, default: Any = MISSING) -> Any:
        full = f"{path}.{key}" if path else key
        value = raw.get(key, MISSING)
        if value is MISSING:
            if default is MISSING:
                self.problem(full, MISSING, "a string")
            return default
        if not isinstance(value, str) or not value.strip():
            self.problem(full, value, "a non-empty string")
            return default if default is not MISSING else None
        return value

    def vector(self, raw: Mapping[str, Any], key: str, path: str, n: int, *, positive: bool = False) -> Any:
        full = f"{path}.{key}"
        value = raw.get(key, MISSING)
        kind = f"an array of {n} {'positive ' if positive else ''}finite numbers (m)"
        if value is MISSING:
            self.problem(full, MISSING, kind)
            return None
        ok = (
            isinstance(value, list)
            and len(value) == n
            and all(not isinstance(v, bool) and isinstance(v, int | float) for v in value)
            and all(math.isfinite(v) and (v > 0 or not positive) for v in value)
        )
        if not ok:
            self.problem(full, value, kind)
            return None
        return tuple(float(v) for v in value)


def _in_range(lo: float, hi: float, lo_open: bool, hi_open: bool, unit: str) -> str:
    u = f" {unit}" if unit else ""
    if math.isinf(lo) and math.isinf(hi):
        return f"{u}".rstrip() if not u else f" in{u}"
    if math.isinf(hi):
        return f" {'>' if lo_open else '>='} {lo:g}{u}"
    if math.isinf(lo):
        return f" {'<' if hi_open else '<='} {hi:g}{u}"
    return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}{u}"


def similar(a: str, b: str) -> bool:
    """Cheap typo detector: same letters give or take one edit, or one is a prefix of the other."""
    if a == b:
        return True
    if a.startswith(b) or b.startswith(a):
        return True
    if abs(len(a) - len(b)) > 1:
        return False
    # one substitution, insertion or deletion
    i = 0
    while i < min(len(a), len(b)) and a[i] == b[i]:
        i += 1
    return a[i + 1 :] == b[i + 1 :] or a[i:] == b[i + 1 :] or a[i + 1 :] == b[i:]


SPEC_KEYS = (
    "name",
    "gravity",
    "com_height",
    "surface_blend",
    "double_support_fraction",
    "dt",
    "friction",
    "terrain_width",
    "ground_height",
    "initial",
    "start",
    "stop",
    "lateral",
    "swing",
    "integrator",
    "surface",
    "terrain",
    "steps",
    "com_surface",
    "reach",
)
_STEP_KEYS = ("x", "z", "y", "apex_velocity", "roll_deg", "pitch_deg", "foot", "rocker_lead")
_STANCE_KEYS = ("foot_x", "foot_y", "duration", "hold")
_MAX_HOLD = 60.0  # s
_MAX_STANCE_DURATION = 60.0  # s


def spec_from_dict(raw: Mapping[str, Any], source: str = "") -> GaitSpec:
    """Validate a raw mapping (as parsed from TOML or JSON) into a :class:`GaitSpec`.

    Raises:
        SpecError: listing every problem found.
    """
    if not isinstance(raw, Mapping):
        raise SpecError([SpecProblem("<root>", raw, "a table of spec fields")], source)
    if not raw:
        raise SpecError([SpecProblem("<root>", raw, "a non-empty spec", "the spec is empty")], source)
    r = _Reader()
    r.keys(raw, SPEC_KEYS, "")
    name = r.string(raw, "name", "", default="unnamed")
    gravity = r.number(raw, "gravity", "", 9.81, lo=0.0, hi=MAX_GRAVITY, lo_open=True, unit="m/s^2")
    com_height = r.number(raw, "com_height", "", 0.9, lo=0.0, hi=MAX_COM_HEIGHT, lo_open=True, unit="m")
    blend = r.number(raw, "surface_blend", "", 0.1, lo=0.0, hi=MAX_BLEND, unit="m")
    ds = r.number(raw, "double_support_fraction", "", 0.25, lo=0.0, hi=1.0, hi_open=True)
    dt = r.number(raw, "dt", "", 0.001, lo=MIN_DT, hi=MAX_DT, unit="s")
    friction = r.number(raw, "friction", "", 1.0, lo=0.0, hi=MAX_FRICTION, lo_open=True)
    width = r.number(raw, "terrain_width", "", DEFAULT_TERRAIN_WIDTH, lo=0.0, lo_open=True, unit="m")
    ground = r.number(raw, "ground_height", "", 0.0, unit="m")

    t = r.table(raw, "initial", "initial")
    r.keys(t, ("com_y", "com_vy"), "initial")
    initial = InitialLateral(
        com_y=r.number(t, "com_y", "initial", 0.0, unit="m"),
        com_vy=r.number(t, "com_vy", "initial", 0.0, unit="m/s"),
    )
    start = _read_stance(r, raw, "start")
    stop = _read_stance(r, raw, "stop")

    t = r.table(raw, "lateral", "lateral")
    r.keys(t, tuple(f.name for f in fields(LateralSearchSpec)), "lateral")
    d_lat = LateralSearchSpec()
    lateral = LateralSearchSpec(
        tolerance=r.number(t, "tolerance", "lateral", d_lat.tolerance, lo=0.0, lo_open=True, unit="m/s"),
        max_iterations=r.integer(t, "max_iterations", "lateral", d_lat.max_iterations, 1, MAX_ITERATIONS_CAP),
        step_width_min=r.number(t, "step_width_min", "lateral", d_lat.step_width_min, lo=0.0, unit="m"),
        step_width_max=r.number(t, "step_width_max", "lateral", d_lat.step_width_max, lo=0.0, lo_open=True, unit="m"),
    )
    if lateral.step_width_min >= lateral.step_width_max:
        r.problem(
            "lateral.step_width_max",
            lateral.step_width_max,
            f"a number > lateral.step_width_min = {lateral.step_width_min:g} m",
        )

    t = r.table(raw, "swing", "swing")
    r.keys(t, tuple(f.name for f in fields(SwingSpec)), "swing")
    d_sw = SwingSpec()
    swing = SwingSpec(
        clearance=r.number(t, "clearance", "swing", d_sw.clearance, lo=0.0, hi=1.0, unit="m"),
        sole_length=r.number(t, "sole_length", "swing", d_sw.sole_length, lo=0.0, hi=1.0, unit="m"),
        sole_width=r.number(t, "sole_width", "swing", d_sw.sole_width, lo=0.0, hi=1.0, unit="m"),
        lift_fraction=r.number(t, "lift_fraction", "swing", d_sw.lift_fraction, lo=0.0, hi=0.5, hi_open=True),
        touchdown_speed=r.number(t, "touchdown_speed", "swing", d_sw.touchdown_speed, lo=0.0, hi=1.0, unit="m/s"),
        down_apex_share=r.number(
            t, "down_apex_share", "swing", d_sw.down_apex_share, lo=MIN_APEX_SHARE, hi=1.0 - MIN_APEX_SHARE
        ),
        land_fraction=(
            r.number(t, "land_fraction", "swing", lo=0.0, hi=0.5, hi_open=True) if "land_fraction" in t else None
        ),
        up_apex_share=(
            r.number(t, "up_apex_share", "swing", lo=MIN_APEX_SHARE, hi=1.0 - MIN_APEX_SHARE)
            if "up_apex_share" in t
            else None
        ),
    )

    t = r.table(raw, "integrator", "integrator")
    r.keys(t, ("method", "epsilon"), "integrator")
    method = r.string(t, "method", "integrator", "exact")
    if method not in INTEGRATOR_METHODS:
        r.problem("integrator.method", method, "one of " + ", ".join(repr(m) for m in INTEGRATOR_METHODS))
        method = "exact"
    integrator = IntegratorSpec(
        method=method,
        epsilon=r.number(t, "epsilon", "integrator", 1e-4, lo=0.0, hi=0.01, lo_open=True, unit="s"),
    )

    surface = _read_surface(r, raw)
    terrain = _read_terrain(r, raw)
    com_surface = r.string(raw, "com_surface", "", "fixed")
    if com_surface not in COM_SURFACES:
        r.problem("com_surface", com_surface, "one of " + ", ".join(repr(c) for c in COM_SURFACES))
        com_surface = "fixed"
    reach = _read_reach(r, raw)
    if com_surface == "reach" and reach is None:
        r.problem(
            "reach", MISSING, "a [reach] table", 'com_surface = "reach" derives the surface from the leg\'s reach'
        )
    if com_surface == "reach" and surface:
        r.problem("com_surface", com_surface, '"fixed" with explicit [[surface]] vertices', "drop one of the two")
    if reach is not None and reach.surface_fit == "band" and com_surface != "reach":
        r.problem(
            "reach.surface_fit", "band", f'"lower" with com_surface = "{com_surface}"', 'set com_surface = "reach"'
        )
    if reach is not None and reach.rockers and method != "exact":
        r.problem("reach.rockers", True, 'false with integrator.method = "paper"', 'use integrator.method = "exact"')
    steps = _read_steps(r, raw, explicit_terrain=bool(terrain))
    for i, st in enumerate(steps):
        if st.rocker_lead is None:
            continue
        if reach is None or not reach.rockers:
            r.problem(f"steps[{i}].rocker_lead", st.rocker_lead, "no value without reach.rockers = true", "remove it")
        else:
            _check_lead(r, f"steps[{i}].rocker_lead", st.rocker_lead, reach)
    if steps and start.foot_x is not None and start.foot_x >= steps[0].x:
        r.problem(
            "start.foot_x",
            start.foot_x,
            f"a number < steps[0].x = {steps[0].x:g} m",
            "the start foot stands behind the first foothold",
        )
    if steps and stop.foot_x is not None and stop.foot_x <= steps[-1].x:
        r.problem(
            "stop.foot_x",
            stop.foot_x,
            f"a number > steps[{len(steps) - 1}].x = {steps[-1].x:g} m",
            "the stop foot lands beyond the last foothold",
        )

    if r.problems:
        raise SpecError(r.problems, source)
    return GaitSpec(
        name=name,
        steps=steps,
        gravity=gravity,
        com_height=com_height,
        surface_blend=blend,
        double_support_fraction=ds,
        dt=dt,
        friction=friction,
        terrain_width=width,
        ground_height=ground,
        initial=initial,
        start=start,
        stop=stop,
        lateral=lateral,
        swing=swing,
        integrator=integrator,
        surface=surface,
        terrain=terrain,
        com_surface=com_surface,
        reach=reach,
    )


def _check_lead(r: _Reader, path: str, lead: float, reach: ReachSpec) -> None:
    """A rocker lead (``reach.rocker_lead`` or a step's) keeps the pivot inside the sole."""
    if lead >= min(reach.toe, reach.heel):
        r.problem(
            path,
            lead,
            f"less than reach.toe and reach.heel (min {min(reach.toe, reach.heel):g} m)",
            "the pivot moves inside the sole",
        )


def _read_reach(r: _Reader, raw: Mapping[str, Any]) -> ReachSpec | None:
    if "reach" not in raw:
        return None
    t = r.table(raw, "reach", "reach")
    r.keys(t, _REACH_KEYS, "reach")
    d = ReachSpec()
    values: dict[str, Any] = {}
    for key in _REACH_LENGTHS:
        signed = key in _REACH_SIGNED
        lo = -MAX_REACH_LENGTH if signed else 0.0
        values[key] = r.number(
            t,
            key,
            "reach",
            getattr(d, key),
            lo=lo,
            hi=MAX_REACH_LENGTH,
            lo_open=not signed and key != "margin",
            unit="m",
        )
    values["rocker_lead"] = r.number(t, "rocker_lead", "reach", d.rocker_lead, lo=0.0, hi=MAX_REACH_LENGTH, unit="m")
    values["nominal_height"] = r.number(
        t, "nominal_height", "reach", None, lo=0.0, hi=MAX_COM_HEIGHT, lo_open=True, unit="m"
    )
    values["least_height"] = r.number(
        t, "least_height", "reach", d.least_height, lo=0.0, hi=MAX_COM_HEIGHT, lo_open=True, unit="m"
    )
    for key in (*_REACH_ANGLES, *_REACH_FOLD):
        hi = 180.0 if key == "knee_flexion" else 90.0  # the knee's flexion limit passes 90 deg
        lo_open = key not in ("ankle_margin", "knee_margin")  # a margin may be 0
        deg = r.number(t, f"{key}_deg", "reach", None, lo=0.0, hi=hi, lo_open=lo_open, hi_open=True, unit="deg")
        values[key] = getattr(d, key) if deg is None else math.radians(deg)
    for key in ("toe_off_peak", "toe_off_swing", "strike_swing"):
        values[key] = r.number(t, key, "reach", getattr(d, key), lo=0.0, hi=1.0, lo_open=key != "toe_off_peak")
    fit = t.get("surface_fit", "lower")
    if fit not in SURFACE_FITS:
        r.problem("reach.surface_fit", fit, "one of " + ", ".join(repr(f) for f in SURFACE_FITS))
        fit = "lower"
    values["surface_fit"] = fit
    model = t.get("hip_model", "keyframe")
    if model not in HIP_MODELS:
        r.problem("reach.hip_model", model, "one of " + ", ".join(repr(m) for m in HIP_MODELS))
        model = "keyframe"
    values["hip_model"] = model
    for key in SEGMENT_SHARES:
        values[key] = r.number(t, key, "reach", getattr(d, key), lo=0.0, hi=MAX_SHARE, hi_open=True)
    for key in SEGMENT_LENGTHS:
        values[key] = r.number(t, key, "reach", getattr(d, key), lo=-MAX_REACH_LENGTH, hi=MAX_REACH_LENGTH, unit="m")
    for key, default in (("rolling", True), ("rockers", False)):
        flag = t.get(key, default)
        if not isinstance(flag, bool):
            r.problem(f"reach.{key}", flag, "true or false")
            flag = default
        values[key] = flag
    if any(v is None for k, v in values.items() if k != "nominal_height"):
        return None
    out = ReachSpec(**values)
    if out.toe_off_peak >= out.toe_off_swing:
        r.problem("reach.toe_off_peak", out.toe_off_peak, f"a share < reach.toe_off_swing = {out.toe_off_swing:g}")
    if out.toe_off_swing + out.strike_swing > 1.0:
        r.problem(
            "reach.strike_swing", out.strike_swing, "at most 1 - reach.toe_off_swing", "the two rolls share a swing"
        )
    if out.nominal_height is not None and out.nominal_height < out.least_height:
        r.problem(
            "reach.nominal_height", out.nominal_height, f"a number >= reach.least_height = {out.least_height:g} m"
        )
    legs = 2.0 * (out.thigh_mass + out.shank_mass + out.foot_mass)
    if legs >= 1.0:
        r.problem("reach.thigh_mass", out.thigh_mass, "shares whose two legs sum below 1", f"they sum to {legs:g}")
    if out.rockers and not out.rolling:
        r.problem("reach.rockers", True, "false when reach.rolling is false", "a rocker is a roll of the foot")
    _check_lead(r, "reach.rocker_lead", out.rocker_lead, out)
    if out.rockers and out.rocker_min > min(out.toe_off_max, out.strike_max):
        r.problem(
            "reach.rocker_min_deg",
            math.degrees(out.rocker_min),
            f"at most reach.toe_off_max_deg and reach.strike_max_deg = "
            f"{math.degrees(min(out.toe_off_max, out.strike_max)):g}",
        )
    if out.ankle_margin >= min(out.dorsiflexion, out.plantarflexion):
        r.problem("reach.ankle_margin_deg", math.degrees(out.ankle_margin), "less than both ankle limits")
    if out.knee_flexion - out.knee_margin <= out.knee_min:
        r.problem(
            "reach.knee_margin_deg",
            math.degrees(out.knee_margin),
            f"less than reach.knee_flexion_deg - reach.knee_min_deg = "
            f"{math.degrees(out.knee_flexion - out.knee_min):g}",
            "a leg must be able to bend between the two",
        )
    return out


def _read_stance(r: _Reader, raw: Mapping[str, Any], key: str) -> StanceSpec:
    t = r.table(raw, key, key)
    r.keys(t, _STANCE_KEYS, key)
    return StanceSpec(
        foot_x=r.number(t, "foot_x", key, None, unit="m"),
        foot_y=r.number(t, "foot_y", key, None, unit="m"),
        duration=r.number(t, "duration", key, None, lo=0.0, hi=_MAX_STANCE_DURATION, lo_open=True, unit="s"),
        hold=r.number(t, "hold", key, 0.5, lo=0.0, hi=_MAX_HOLD, unit="s"),
    )


def _read_surface(r: _Reader, raw: Mapping[str, Any]) -> tuple[SurfaceVertex, ...]:
    out: list[SurfaceVertex] = []
    entries = r.array_of_tables(raw, "surface", "surface") or []
    for i, t in enumerate(entries):
        path = f"surface[{i}]"
        r.keys(t, ("x", "z"), path)
        x = r.number(t, "x", path, unit="m")
        z = r.number(t, "z", path, unit="m")
        if x is not None and z is not None:
            if out and x <= out[-1].x:
                r.problem(
                    f"{path}.x",
                    x,
                    f"a number > surface[{i - 1}].x = {out[-1].x:g} m",
                    "vertices must be strictly increasing in x",
                )
            out.append(SurfaceVertex(x, z))
    if len(entries) == 1:
        r.problem("surface", "1 vertex", "at least 2 vertices, or none for the default surface")
    return tuple(out)


def _read_terrain(r: _Reader, raw: Mapping[str, Any]) -> tuple[BoardSpec, ...]:
    out: list[BoardSpec] = []
    for i, t in enumerate(r.array_of_tables(raw, "terrain", "terrain") or []):
        path = f"terrain[{i}]"
        r.keys(t, ("centre", "size", "roll_deg", "pitch_deg"), path)
        centre = r.vector(t, "centre", path, 3)
        size = r.vector(t, "size", path, 2, positive=True)
        roll = r.number(
            t, "roll_deg", path, 0.0, lo=-MAX_TILT_DEG, hi=MAX_TILT_DEG, lo_open=True, hi_open=True, unit="deg"
        )
        pitch = r.number(
            t, "pitch_deg", path, 0.0, lo=-MAX_TILT_DEG, hi=MAX_TILT_DEG, lo_open=True, hi_open=True, unit="deg"
        )
        if centre is not None and size is not None and roll is not None and pitch is not None:
            out.append(BoardSpec(centre, size, math.radians(roll), math.radians(pitch)))
    return tuple(out)


def _read_steps(r: _Reader, raw: Mapping[str, Any], explicit_terrain: bool) -> tuple[StepSpec, ...]:
    entries = r.array_of_tables(raw, "steps", "steps")
    if entries is None:
        return ()
    if not MIN_STEPS <= len(entries) <= MAX_STEPS:
        r.problem("steps", f"{len(entries)} step(s)", f"{MIN_STEPS} to {MAX_STEPS} [[steps]] entries")
    out: list[StepSpec] = []
    prev_x: float | None = None
    prev_side: Side | None = None
    for i, t in enumerate(entries):
        path = f"steps[{i}]"
        r.keys(t, _STEP_KEYS, path)
        x = r.number(t, "x", path, unit="m")
        if explicit_terrain:
            for k in ("z", "roll_deg", "pitch_deg"):
                if k in t:
                    r.problem(
                        f"{path}.{k}",
                        t[k],
                        "no value when [[terrain]] boards are given",
                        "the terrain gives the foothold's height and tilt; remove the key",
                    )
            z = None
            roll = pitch = None
        else:
            z = r.number(t, "z", path, unit="m")
            roll_deg = r.number(
                t, "roll_deg", path, 0.0, lo=-MAX_TILT_DEG, hi=MAX_TILT_DEG, lo_open=True, hi_open=True, unit="deg"
            )
            pitch_deg = r.number(
                t, "pitch_deg", path, 0.0, lo=-MAX_TILT_DEG, hi=MAX_TILT_DEG, lo_open=True, hi_open=True, unit="deg"
            )
            roll = None if roll_deg is None else math.radians(roll_deg)
            pitch = None if pitch_deg is None else math.radians(pitch_deg)
        default_y: Any = MISSING if i == 0 else None
        y = r.number(t, "y", path, default_y, unit="m")
        if i == 0 and "y" not in t:
            r.problems[-1] = SpecProblem(
                f"{path}.y",
                MISSING,
                "a number (m)",
                "the first step's lateral foothold must be given; later ones may be searched",
            )
        v = r.number(t, "apex_velocity", path, lo=0.0, hi=MAX_APEX_VELOCITY, lo_open=True, unit="m/s")
        lead = r.number(t, "rocker_lead", path, lo=0.0, hi=MAX_REACH_LENGTH, unit="m") if "rocker_lead" in t else None
        side_raw = t.get("foot", MISSING)
        if side_raw is MISSING:
            side = Side.RIGHT if prev_side is None else prev_side.other
        else:
            try:
                side = Side.parse(side_raw) if isinstance(side_raw, str) else Side.parse(repr(side_raw))
            except ValueError:
                r.problem(f"{path}.foot", side_raw, "'left' or 'right'")
                side = Side.RIGHT if prev_side is None else prev_side.other
            if prev_side is not None and side is prev_side:
                r.problem(
                    f"{path}.foot",
                    side_raw,
                    f"{prev_side.other.value!r}",
                    f"steps[{i - 1}] is also {prev_side.value!r}; sides must alternate",
                )
        if x is not None and prev_x is not None and x <= prev_x:
            r.problem(
                f"{path}.x",
                x,
                f"a number > steps[{i - 1}].x = {prev_x:g} m",
                "footholds must be strictly increasing in x",
            )
        if x is not None:
            prev_x = x
        prev_side = side
        if (
            x is not None
            and v is not None
            and (explicit_terrain or (z is not None and roll is not None and pitch is not None))
        ):
            out.append(StepSpec(x=x, z=z, y=y, apex_velocity=v, roll=roll, pitch=pitch, foot=side, rocker_lead=lead))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# Files


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name} is not allowed")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def parse_spec_text(text: str, *, json_format: bool, source: str = "") -> GaitSpec:
    """Parse TOML (or JSON) text into a validated :class:`GaitSpec`.

    Raises:
        SpecError: for syntax errors and every validation problem.
    """
    if not text.strip():
        raise SpecError([SpecProblem("<root>", "", "a non-empty spec", "the spec is empty")], source)
    try:
        raw = (
            json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
            if json_format
            else tomllib.loads(text)
        )
    except (ValueError, tomllib.TOMLDecodeError) as exc:
        kind = "JSON" if json_format else "TOML"
        raise SpecError([SpecProblem("<syntax>", str(exc), f"valid {kind}")], source) from None
    return spec_from_dict(raw, source)


def load_spec(path: str | Path) -> GaitSpec:
    """Load a step spec from a TOML file (or ``.json`` with the same structure).

    Raises:
        SpecError: the file is missing, empty, malformed or invalid (all problems at once).
    """
    p = Path(path)
    if not p.is_file():
        raise SpecError([SpecProblem("<file>", str(p.resolve()), "an existing spec file", "check the path")])
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(
            [
                SpecProblem(
                    "<file>",
                    f"byte {exc.object[exc.start]:#04x} at offset {exc.start}",
                    "UTF-8 text",
                    "save the spec as UTF-8 (TOML and JSON are UTF-8)",
                )
            ],
            str(p),
        ) from None
    except OSError as exc:
        raise SpecError([SpecProblem("<file>", str(p.resolve()), "a readable spec file", str(exc))]) from None
    return parse_spec_text(text, json_format=p.suffix.lower() in FORMAT_JSON_SUFFIXES, source=str(p))


# ---------------------------------------------------------------------------------------------
# Writing


_ULPS = 4  # neighbours of math.degrees(a) tried each way for one that converts back exactly


def degrees_exact(a: float) -> float:
    """Degrees ``d`` of an angle ``a`` [rad] with ``math.radians(d) == a`` where one exists near
    ``math.degrees(a)`` (the shortest such decimal first), so that writing a spec and reading it
    back gives bitwise the same radians (``math.degrees`` alone does not: radians(3.0) comes back
    1 ulp off).
    """
    d = math.degrees(a)
    for digits in (6, 9, 12, 15):
        c = round(d, digits)
        if math.radians(c) == a:
            return c
    up = down = d
    for _ in range(_ULPS):
        up, down = math.nextafter(up, math.inf), math.nextafter(down, -math.inf)
        for c in (up, down):
            if math.radians(c) == a:
                return c
    return d


def spec_to_dict(spec: GaitSpec) -> dict[str, Any]:
    """The spec as a plain mapping in file units (degrees), suitable for TOML/JSON round trips
    (:func:`spec_from_dict` of it is equal to ``spec``, bitwise).
    """

    def deg(a: float | None) -> float | None:
        return None if a is None else degrees_exact(a)

    def stance(s: StanceSpec) -> dict[str, Any]:
        return _drop_none({"foot_x": s.foot_x, "foot_y": s.foot_y, "duration": s.duration, "hold": s.hold})

    out: dict[str, Any] = {
        "name": spec.name,
        "gravity": spec.gravity,
        "com_height": spec.com_height,
        "surface_blend": spec.surface_blend,
        "double_support_fraction": spec.double_support_fraction,
        "dt": spec.dt,
        "friction": spec.friction,
        "terrain_width": spec.terrain_width,
        "ground_height": spec.ground_height,
        "initial": {"com_y": spec.initial.com_y, "com_vy": spec.initial.com_vy},
        "start": stance(spec.start),
        "stop": stance(spec.stop),
        "lateral": {f.name: getattr(spec.lateral, f.name) for f in fields(spec.lateral)},
        # down_apex_share, land_fraction and up_apex_share only off their defaults, so that a spec
        # without them writes as before
        "swing": {
            f.name: getattr(spec.swing, f.name)
            for f in fields(spec.swing)
            if f.name not in ("down_apex_share", "land_fraction", "up_apex_share")
            or getattr(spec.swing, f.name) != getattr(SwingSpec(), f.name)
        },
        "integrator": {"method": spec.integrator.method, "epsilon": spec.integrator.epsilon},
    }
    if spec.surface:
        out["surface"] = [{"x": v.x, "z": v.z} for v in spec.surface]
    if spec.terrain:
        out["terrain"] = [
            {
                "centre": list(b.centre),
                "size": list(b.size),
                "roll_deg": degrees_exact(b.roll),
                "pitch_deg": degrees_exact(b.pitch),
            }
            for b in spec.terrain
        ]
    if spec.com_surface != "fixed":
        out["com_surface"] = spec.com_surface
    if spec.reach is not None:
        rs = spec.reach
        reach: dict[str, Any] = {k: getattr(rs, k) for k in _REACH_LENGTHS}
        if rs.nominal_height is not None:
            reach["nominal_height"] = rs.nominal_height
        reach["least_height"] = rs.least_height
        reach.update({f"{k}_deg": degrees_exact(getattr(rs, k)) for k in _REACH_ANGLES if k not in _REACH_NEW})
        reach.update({k: getattr(rs, k) for k in ("toe_off_peak", "toe_off_swing", "strike_swing", "rolling")})
        # the rockers' and the band fit's fields only where they differ from the defaults, so that
        # a spec without them writes (and hashes) as it did before they existed
        d = ReachSpec()
        for k in _REACH_NEW:
            if getattr(rs, k) != getattr(d, k):
                angle = k in _REACH_ANGLES or k in _REACH_FOLD
                reach[f"{k}_deg" if angle else k] = degrees_exact(getattr(rs, k)) if angle else getattr(rs, k)
        out["reach"] = reach
    out["steps"] = [
        _drop_none(
            {
                "x": s.x,
                "z": s.z,
                "y": s.y,
                "apex_velocity": s.apex_velocity,
                "roll_deg": deg(s.roll),
                "pitch_deg": deg(s.pitch),
                "foot": s.foot.value,
                "rocker_lead": s.rocker_lead,
            }
        )
        for s in spec.steps
    ]
    return out


def _drop_none(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def spec_to_toml(spec: GaitSpec) -> str:
    """Serialise a spec to TOML text that :func:`parse_spec_text` reads back to an equal spec."""
    d = spec_to_dict(spec)
    lines: list[str] = [f"# footplace step spec {spec.name!r}", ""]
    tables: list[tuple[str, Mapping[str, Any]]] = []
    arrays: list[tuple[str, list[Mapping[str, Any]]]] = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            tables.append((k, v))
        elif isinstance(v, list) and v and isinstance(v[0], Mapping):
            arrays.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, t in tables:
        lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in t.items()]
    for k, entries in arrays:
        for e in entries:
            lines += ["", f"[[{k}]]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in e.items()]
    return "\n".join(lines) + "\n"


_PATH_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[-?[0-9]+\])*)")
_INDEX = re.compile(r"\[(-?[0-9]+)\]")


def _path_tokens(key: str) -> list[str | int] | None:
    """``steps[3].apex_velocity`` -> ``["steps", 3, "apex_velocity"]``; ``None`` if malformed."""
    tokens: list[str | int] = []
    for part in key.split("."):
        match = _PATH_PART.fullmatch(part)
        if match is None:
            return None
        tokens.append(match.group(1))
        tokens.extend(int(i) for i in _INDEX.findall(match.group(2)))
    return tokens


def apply_overrides(
    raw: dict[str, Any], overrides: Mapping[str, str], on_problem: Callable[[SpecProblem], None]
) -> dict[str, Any]:
    """Apply ``KEY=VALUE`` overrides given as spec paths, written as the error messages write
    them: dotted table keys and ``[k]`` list indices (``lateral.tolerance``,
    ``steps[3].apex_velocity``, ``steps[-1].roll_deg``; a negative index counts from the end).

    Values are parsed as TOML values (``0.5``, ``"left"``, ``[1, 2]``); a bare word is a string.
    Unknown top-level paths, malformed paths, indices out of range and paths through a value
    that is not a table or list are reported through ``on_problem``; validating the values is
    left to the spec loader.
    """
    out = json.loads(json.dumps(raw))  # deep copy of plain data
    for key, text in overrides.items():
        tokens = _path_tokens(key)
        if tokens is None:
            on_problem(
                SpecProblem(key, text, "a spec path of dotted keys and [k] indices", "e.g. steps[3].apex_velocity")
            )
            continue
        if tokens[0] not in SPEC_KEYS:
            on_problem(SpecProblem(key, text, "a spec field path", "valid top-level keys: " + ", ".join(SPEC_KEYS)))
            continue
        value = parse_value(text)
        node: Any = out
        where = ""
        for i, token in enumerate(tokens):
            if isinstance(token, int):
                if not isinstance(node, list):
                    hint = "index only [[array]] fields such as steps"
                    on_problem(SpecProblem(key, text, f"a list at {where}", hint))
                    break
                if not -len(node) <= token < len(node):
                    on_problem(
                        SpecProblem(key, text, f"an index of {where} in [{-len(node)}, {len(node)})", "count from 0")
                    )
                    break
            elif not isinstance(node, dict):
                on_problem(SpecProblem(key, text, f"a table at {where}", "a path into a table"))
                break
            if i == len(tokens) - 1:
                old = node[token] if isinstance(token, int) or token in node else None
                if isinstance(old, dict | list) and not isinstance(value, type(old)):
                    kind = "table" if isinstance(old, dict) else "list"
                    on_problem(
                        SpecProblem(
                            key,
                            text,
                            f"a {kind} ({key} is a {kind} in the spec)",
                            f"set one of its fields instead, e.g. {key}.{next(iter(old), 'x')}=..."
                            if isinstance(old, dict)
                            else f"set one entry, e.g. {key}[0]=...",
                        )
                    )
                    break
                node[token] = value
                break
            if isinstance(token, int):
                node, where = node[token], f"{where}[{token}]"
            else:
                node, where = node.setdefault(token, {}), (f"{where}.{token}" if where else token)
    return out


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    """``["a=1", "b.c=x"]`` -> ``{"a": "1", "b.c": "x"}``.

    Raises:
        SpecError: an item without ``=``.
    """
    out: dict[str, str] = {}
    problems = []
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            problems.append(SpecProblem("--set", item, "KEY=VALUE"))
            continue
        out[key.strip()] = value.strip()
    if problems:
        raise SpecError(problems)
    return out


def parse_value(text: str) -> Any:
    """Parse a command-line value as a TOML value; fall back to the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


__all__ = [
    "COM_SURFACES",
    "INTEGRATOR_METHODS",
    "BoardSpec",
    "GaitSpec",
    "InitialLateral",
    "IntegratorSpec",
    "LateralSearchSpec",
    "ReachSpec",
    "StanceSpec",
    "StepSpec",
    "SurfaceVertex",
    "SwingSpec",
    "apply_overrides",
    "load_spec",
    "parse_sets",
    "parse_spec_text",
    "parse_value",
    "spec_from_dict",
    "spec_to_dict",
    "spec_to_toml",
]
