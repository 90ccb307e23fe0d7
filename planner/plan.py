"""The plan: what the planner produces (frozen), and its JSON form ``footplace.plan/1``.

Times are seconds from the plan's start (standing at rest). Arrays are read-only.
"""

from __future__ import annotations

import enum
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.side import Side
from planner.spec import GaitSpec, spec_to_dict
from planner.surface import CoMSurface
from planner.terrain import Terrain

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

PLAN_FORMAT = "footplace.plan/1"

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


@dataclass(frozen=True)
class LateralSearchInfo:
    """How a searched lateral foothold was found (Algorithm 1)."""

    iterations: int
    residual: float
    method: str


@dataclass(frozen=True)
class PlannedStep:
    """A step of the plan.

    Attributes:
        index: position in the spec's ``steps``.
        foot: which foot stands on it.
        cop: the foothold (CoP) on the terrain, m.
        quat: the foot's orientation on the foothold (the board's tilt), (w, x, y, z).
        apex_time: when the CoM crosses x = cop[0], s.
        apex_com: the CoM there, m.
        apex_velocity: (xdot, ydot) there, m/s; ydot ~ 0 when the foothold was searched.
        lateral_search: search report, or ``None`` when y was given.
        heel_rocker: (time s, (x, y, z) m) of the heel rocker (``reach.rockers``,
            :class:`planner.motion.Rocker`): when the CoM passes the rocker's x
            (``rocker_lead`` ahead of the heel edge), the pivot moving from the heel edge's
            midpoint (the point given) to the sole centre; ``None`` without one.
        toe_rocker: the same for the toe edge: when the CoM passes ``rocker_lead`` behind it, the
            heel lifting.
    """

    index: int
    foot: Side
    cop: Vec3
    quat: Quat
    apex_time: float
    apex_com: Vec3
    apex_velocity: tuple[float, float]
    lateral_search: LateralSearchInfo | None
    heel_rocker: tuple[float, Vec3] | None = None
    toe_rocker: tuple[float, Vec3] | None = None


@dataclass(frozen=True)
class Transition:
    """The single-contact switch from step ``index`` to ``index + 1`` (where phase curves meet)."""

    index: int
    time: float
    com: Vec3
    velocity: Vec3


@dataclass(frozen=True)
class Window:
    """A double-support interval [start, end] (s). Multi-contact windows have ``index`` = the
    transition they surround; the start and stop stances are reported separately.
    """

    index: int
    start: float
    end: float


@dataclass(frozen=True)
class Stance:
    """The standing double support at the start or the stop.

    Attributes:
        foot: the foot on the stance foothold (the other one stands on the first/last step).
        position: that foothold, m; quat: its orientation.
        com_rest: the CoM at rest, m.
        rest_until / rest_from: the start stance is at rest on [0, rest_until]; the stop stance
            from rest_from to the end.
        junction_time: when single support begins (start) or ends (stop), s.
        junction_com: the CoM there, m.
    """

    foot: Side
    position: Vec3
    quat: Quat
    com_rest: Vec3
    rest_until: float
    rest_from: float
    junction_time: float
    junction_com: Vec3


@dataclass(frozen=True)
class Foothold:
    """One placement of a foot: from ``land_time`` (0 if there at the start) to ``lift_time``
    (``None`` if it stays to the end). ``step`` is the spec step index, or ``None`` for the
    start and stop stance footholds.
    """

    foot: Side
    position: Vec3
    quat: Quat
    land_time: float
    lift_time: float | None
    step: int | None


class ContactMode(enum.IntEnum):
    """What a foot does at a sample (the plan JSON's ``{side}_mode``, by :attr:`label`):
    ``flat`` on its foothold, rolling about its ``toe`` or ``heel`` edge (:mod:`planner.rolling`),
    or in ``swing``.
    """

    FLAT = 0
    TOE = 1
    HEEL = 2
    SWING = 3

    @property
    def label(self) -> str:
        """The name used in the plan JSON."""
        return self.name.lower()


@dataclass(frozen=True)
class FootTrajectory:
    """A foot's sampled motion: the sole centre's pose (on the foothold while flat; rolled about
    an edge in ``toe`` and ``heel`` mode), ``contact`` (any mode but swing), ``mode``
    (:class:`ContactMode` codes, int8) and ``pitch``, the roll about the edge (rad, > 0 toes down).
    """

    position: FloatArray
    quat: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    angular_velocity: FloatArray
    contact: BoolArray
    mode: NDArray[np.int8]
    pitch: FloatArray


@dataclass(frozen=True)
class StepReach:
    """The legs' reach over one step (:mod:`planner.reach`), from its landing (0 for step 0) to
    the next step's landing (the end for the last step).

    Attributes:
        step: the step index.
        margin: the least slack L - d of either leg, in contact or swinging, m (the plan wants >=
            ``reach.margin``).
        time: when it occurs, s; foot: whose leg.
        dorsiflexion: the largest ankle dorsiflexion of a foot in contact, rad (< 0: plantarflexion).
        plantarflexion: the largest plantarflexion of a foot in contact, rad.
        toe_off: the toe-off pitch of the foot lifting in this step's span, rad (0: none).
        strike: the strike pitch of this step's landing, rad (> 0 toe, < 0 heel, 0 flat).
        ok: margin >= ``reach.margin``, both ankle pitches ``ankle_margin`` inside their limits
            and the knees ``knee_margin`` inside their flexion limit.
        knee_flexion: the largest knee flexion of either leg, in contact or swinging, rad.
    """

    step: int
    margin: float
    time: float
    foot: Side
    dorsiflexion: float
    plantarflexion: float
    toe_off: float
    strike: float
    ok: bool
    knee_flexion: float = 0.0


@dataclass(frozen=True)
class Trajectory:
    """Time trajectories sampled every ``dt``."""

    dt: float
    t: FloatArray
    com: FloatArray
    com_velocity: FloatArray
    com_acceleration: FloatArray
    feet: Mapping[Side, FootTrajectory]


@dataclass(frozen=True)
class VelocityPeaks:
    """Peak CoM speeds between the first and last single support, with and without the
    multi-contact windows (the paper's Fig. 4 claim), m/s.
    """

    sagittal_single_contact: float
    sagittal_with_windows: float
    lateral_single_contact: float
    lateral_with_windows: float


@dataclass(frozen=True)
class Plan:
    """A gait plan. ``complete`` is False for the partial plan of a failed planning run."""

    spec: GaitSpec
    terrain: Terrain
    surface: CoMSurface
    steps: tuple[PlannedStep, ...]
    transitions: tuple[Transition, ...]
    double_support: tuple[Window, ...] = ()
    start: Stance | None = None
    stop: Stance | None = None
    footholds: tuple[Foothold, ...] = ()
    trajectory: Trajectory | None = None
    velocity_peaks: VelocityPeaks | None = None
    complete: bool = True
    failure: str | None = None
    info: Mapping[str, Any] = field(default_factory=dict)
    reach: tuple[StepReach, ...] = ()

    @property
    def duration(self) -> float:
        """Total duration of the trajectory, s (0 for a partial plan)."""
        return float(self.trajectory.t[-1]) if self.trajectory is not None else 0.0

    def start_targets(self) -> tuple[Vec3, Mapping[Side, tuple[Vec3, Quat]]]:
        """The start stance as a standing pose's targets: the CoM at rest, and per foot the sole
        pose (position, quat) of the start foothold and of the first step's foothold.

        Raises:
            ValueError: the plan is partial, or its first two footholds are not both feet.
        """
        if not self.complete or self.start is None or len(self.footholds) < 2:  # noqa: PLR2004
            raise ValueError(f"a partial plan ({self.failure})")
        first, second = self.footholds[0], self.footholds[1]
        if first.foot is not self.start.foot or second.foot is not first.foot.other:
            raise ValueError(
                f"footholds[0:2] on the feet {[first.foot.value, second.foot.value]}, not the start foot "
                f"{self.start.foot.value} then the other"
            )
        return self.start.com_rest, {f.foot: (f.position, f.quat) for f in (first, second)}

    def to_dict(self) -> dict[str, Any]:
        """The plan as plain JSON-compatible data (format ``footplace.plan/1``)."""
        out: dict[str, Any] = {
            "format": PLAN_FORMAT,
            "complete": self.complete,
            "failure": self.failure,
            "name": self.spec.name,
            "steps": [
                {
                    "index": s.index,
                    "foot": s.foot.value,
                    "cop": list(s.cop),
                    "quat": list(s.quat),
                    "apex_time": s.apex_time,
                    "apex_com": list(s.apex_com),
                    "apex_velocity": list(s.apex_velocity),
                    "lateral_search": None
                    if s.lateral_search is None
                    else {
                        "iterations": s.lateral_search.iterations,
                        "residual": s.lateral_search.residual,
                        "method": s.lateral_search.method,
                    },
                    "heel_rocker": _rocker_dict(s.heel_rocker),
                    "toe_rocker": _rocker_dict(s.toe_rocker),
                }
                for s in self.steps
            ],
            "transitions": [
                {"index": t.index, "com": list(t.com), "velocity": list(t.velocity), "time": t.time}
                for t in self.transitions
            ],
            "double_support": [{"index": w.index, "start": w.start, "end": w.end} for w in self.double_support],
            "start": _stance_dict(self.start),
            "stop": _stance_dict(self.stop),
            "footholds": [
                {
                    "foot": f.foot.value,
                    "position": list(f.position),
                    "quat": list(f.quat),
                    "land_time": f.land_time,
                    "lift_time": f.lift_time,
                    "step": f.step,
                }
                for f in self.footholds
            ],
            "velocity_peaks": None
            if self.velocity_peaks is None
            else {
                "sagittal_single_contact": self.velocity_peaks.sagittal_single_contact,
                "sagittal_with_windows": self.velocity_peaks.sagittal_with_windows,
                "lateral_single_contact": self.velocity_peaks.lateral_single_contact,
                "lateral_with_windows": self.velocity_peaks.lateral_with_windows,
            },
            "surface": {"vertices": [list(v) for v in self.surface.vertices], "blend": self.surface.blend},
            "terrain": {
                "ground_height": self.terrain.ground_height,
                "friction": self.terrain.friction,
                "boards": [
                    {
                        "x": [b.x_min, b.x_max],
                        "y": [b.y_min, b.y_max],
                        "origin": list(b.origin),
                        "roll": b.roll,
                        "pitch": b.pitch,
                    }
                    for b in self.terrain.boards
                ],
            },
            "info": dict(self.info),
            "reach": [
                {
                    "step": r.step,
                    "margin": r.margin,
                    "time": r.time,
                    "foot": r.foot.value,
                    "dorsiflexion": r.dorsiflexion,
                    "plantarflexion": r.plantarflexion,
                    "toe_off": r.toe_off,
                    "strike": r.strike,
                    "knee_flexion": r.knee_flexion,
                    "ok": r.ok,
                }
                for r in self.reach
            ],
            "spec": spec_to_dict(self.spec),
            "trajectory": None,
        }
        tr = self.trajectory
        if tr is not None:
            traj: dict[str, Any] = {
                "dt": tr.dt,
                "t": tr.t.tolist(),
                "com": tr.com.tolist(),
                "com_velocity": tr.com_velocity.tolist(),
                "com_acceleration": tr.com_acceleration.tolist(),
            }
            for side, foot in tr.feet.items():
                p = side.value
                traj[f"{p}_foot"] = foot.position.tolist()
                traj[f"{p}_foot_quat"] = foot.quat.tolist()
                traj[f"{p}_foot_velocity"] = foot.velocity.tolist()
                traj[f"{p}_foot_acceleration"] = foot.acceleration.tolist()
                traj[f"{p}_foot_angular_velocity"] = foot.angular_velocity.tolist()
                traj[f"{p}_contact"] = foot.contact.tolist()
                traj[f"{p}_mode"] = [_MODE_LABELS[int(m)] for m in foot.mode]
                traj[f"{p}_pitch"] = foot.pitch.tolist()
            out["trajectory"] = traj
        return out

    def to_json(self, indent: int | None = None) -> str:
        """JSON text of :meth:`to_dict` (strict: non-finite numbers raise)."""
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)


_MODE_LABELS = {int(m): m.label for m in ContactMode}


def _rocker_dict(r: tuple[float, Vec3] | None) -> dict[str, Any] | None:
    return None if r is None else {"time": r[0], "cop": list(r[1])}


def _stance_dict(s: Stance | None) -> dict[str, Any] | None:
    if s is None:
        return None
    return {
        "foot": s.foot.value,
        "position": list(s.position),
        "quat": list(s.quat),
        "com_rest": list(s.com_rest),
        "rest_until": s.rest_until,
        "rest_from": s.rest_from,
        "junction_time": s.junction_time,
        "junction_com": list(s.junction_com),
    }


def frozen(a: Any) -> FloatArray:
    """``a`` as a read-only float64 array: frozen in place when it is a float64 array owning its
    data (the planner's own temporaries), otherwise a frozen copy.
    """
    if isinstance(a, np.ndarray) and a.dtype == np.float64 and a.base is None:
        a.setflags(write=False)
        return a
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def vec3(a: Any) -> Vec3:
    """A tuple of three floats."""
    x, y, z = (float(v) for v in a)
    return (x, y, z)


def quat4(a: Any) -> Quat:
    """A tuple of four floats (w, x, y, z)."""
    w, x, y, z = (float(v) for v in a)
    return (w, x, y, z)
