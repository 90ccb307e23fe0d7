"""Metrics of a closed-loop walk, computed from its log (pure numpy, no MuJoCo).

The log is a mapping of arrays sampled every control tick (see :mod:`experiments.walklog`):

* ``t`` (n,) s, the simulation time; ``plan_time`` (n,) s, the plan time the references were read
  at (``t`` unless the clock is re-timed, :mod:`controllers.clock`; the ``*_plan`` channels are
  the plan there); ``com_plan``, ``com_sim`` (n, 3), m; ``com_reference`` (n, 3), m, the CoM reference
  the controller tracked (the plan's, laterally translated where the replanning of
  :mod:`controllers.step_adjust` moved footholds; logs without it are read as ``com_plan``);
* per side ``s`` in ``left``/``right``: ``{s}_loaded`` (n,) bool (MuJoCo normal force above the
  load threshold), ``{s}_planned_contact`` (n,) bool, ``{s}_cop`` (n, 3) (NaN when unloaded),
  ``{s}_slip_speed`` (n,) m/s (the fastest loaded contact's tangential speed, 0 unless the foot is
  loaded), ``{s}_skidding`` (n,) bool (loaded in the first 20 ms of a stance: the touchdown skid),
  ``{s}_skid_distance`` (n,) m (slid during it), ``{s}_slip_distance`` (n,) m
  (accumulated while loaded), ``{s}_friction_use`` (n,) the largest |f_t|/(mu f_n) of its loaded
  contacts and ``{s}_net_friction_use`` (n,) the same for the foot's total force (NaN unless
  the foot carries at least 20 % of the normal load);
* ``margins`` (n, K) the friction-cone margins 1 - |f_t|/(mu f_n) of every loaded MuJoCo contact
  (a contact with at least 15 N of normal force, the threshold that makes a foot loaded; NaN
  padding) and ``margins_all`` (n, K) those of every contact of a loaded foot, however light;
  ``qp_margin_min`` (n,) the smallest margin of the QP's own forces; ``qp_friction_slack`` (n,)
  the soft friction pyramid's largest corner slack, N (0 with the hard one, NaN for an external
  controller);
* ``qp_ok`` (n,) bool, ``qp_solve_time`` (n,) s (OSQP's, plus the fallback's when it ran),
  ``tick_time`` (n,) s; ``qp_fallback`` (n,) int8, whose solution a tick applied when OSQP's failed
  (0 none, 1 DAQP's exact one, 2 DAQP's with the stance rows relaxed:
  :mod:`controllers.qp_fallback`), ``qp_stance_slack`` (n,) the relaxed rows' largest slack, m/s²
  or rad/s² (0 otherwise).

plus the run's events: touchdowns (planned and realised foothold and time), apex crossings
(planned and realised velocity), the failure reason and whether the robot fell.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from planner.plan import Foothold, Plan
from planner.side import Side

LOG_STAGE_RELAXED = 2  # the qp_fallback value of a tick that applied the relaxed solution (qp_fallback.STAGES)

if TYPE_CHECKING:
    from experiments.failure import Failure

FloatArray = NDArray[np.float64]

METRIC_KEYS = (
    "fell",
    "failure",
    "steps_planned",
    "steps_completed",
    "sim_time",
    "wall_time",
    "real_time_factor",
    "com_error_rms",
    "com_error_max",
    "landing_error_max",
    "foothold_shift_max",
    "slip_events",
    "slip_max_speed",
    "slip_max_distance",
    "touchdown_skid_max_speed",
    "touchdown_skid_max_distance",
    "friction_margin_min",
    "friction_margin_p05",
    "friction_margin_min_all_contacts",
    "friction_margin_p05_all_contacts",
    "friction_margin_qp_min",
    "qp_friction_slack_max",
    "cop_offset_max",
    "qp_failures",
    "qp_fallback_ticks",
    "qp_relaxed_ticks",
    "qp_stance_slack_max",
    "qp_solve_time_median",
    "qp_solve_time_p99",
    "per_step",
)


@dataclass(frozen=True)
class Metrics:
    """The fixed metrics of an episode, typed (one field per :data:`METRIC_KEYS` name, SI units;
    ``None`` where nothing was measured). :func:`compute_metrics` documents each; ``failure`` is
    the :class:`experiments.failure.Failure` record as plain data and ``per_step`` one mapping per
    planned step.
    """

    fell: bool | None
    failure: Mapping[str, Any] | None
    steps_planned: int | None
    steps_completed: int | None
    sim_time: float | None
    wall_time: float | None
    real_time_factor: float | None
    com_error_rms: float | None
    com_error_max: float | None
    landing_error_max: float | None
    foothold_shift_max: float | None
    slip_events: int | None
    slip_max_speed: float | None
    slip_max_distance: float | None
    touchdown_skid_max_speed: float | None
    touchdown_skid_max_distance: float | None
    friction_margin_min: float | None
    friction_margin_p05: float | None
    friction_margin_min_all_contacts: float | None
    friction_margin_p05_all_contacts: float | None
    friction_margin_qp_min: float | None
    qp_friction_slack_max: float | None
    cop_offset_max: float | None
    qp_failures: int | None
    qp_fallback_ticks: int | None
    qp_relaxed_ticks: int | None
    qp_stance_slack_max: float | None
    qp_solve_time_median: float | None
    qp_solve_time_p99: float | None
    per_step: tuple[Mapping[str, Any], ...]

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Metrics:
        """The metrics of a ``metrics.json``-shaped mapping (keys other than the fixed ones are ignored)."""
        values: dict[str, Any] = {k: data.get(k) for k in METRIC_KEYS}
        values["per_step"] = tuple(data.get("per_step") or ())
        return cls(**values)

    def to_dict(self) -> dict[str, Any]:
        """Plain data, every fixed key (``metrics.json``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["per_step"] = [dict(s) for s in self.per_step]
        return out

    @property
    def walked(self) -> bool:
        """Every planned step completed, without a fall or a failure."""
        return (
            self.failure is None
            and not self.fell
            and self.steps_planned is not None
            and self.steps_completed == self.steps_planned
        )


@dataclass(frozen=True)
class Touchdown:
    """A foot landing: the foothold planned, where the controller sent the foot (``None``: the
    planned one) and where the sole site was when it loaded.
    """

    foothold: int  # index into plan.footholds
    side: Side
    planned_time: float
    time: float
    planned_position: tuple[float, float, float]
    position: tuple[float, float, float]
    target_position: tuple[float, float, float] | None = None

    @property
    def target(self) -> tuple[float, float, float]:
        """Where the controller sent the foot: the replanned foothold, else the planned one, m."""
        return self.planned_position if self.target_position is None else self.target_position

    @property
    def error(self) -> float:
        """Horizontal distance between the foothold aimed at (:attr:`target`) and the realised one, m."""
        return math.hypot(self.position[0] - self.target[0], self.position[1] - self.target[1])

    @property
    def shift(self) -> float:
        """Horizontal distance the replanning moved the foothold from the planned one, m."""
        return math.hypot(self.target[0] - self.planned_position[0], self.target[1] - self.planned_position[1])


@dataclass(frozen=True)
class ApexCrossing:
    """The CoM crossing step k's foothold x in the simulation."""

    step: int
    planned_time: float
    time: float
    planned_velocity: tuple[float, float]
    velocity: tuple[float, float]


def _nan_stat(fn: Any, a: FloatArray) -> float | None:
    a = a[np.isfinite(a)]
    return float(fn(a)) if a.size else None


def count_events(flag: NDArray[np.bool_]) -> int:
    """Number of maximal runs of True in a boolean series."""
    if flag.size == 0:
        return 0
    f = flag.astype(np.int8)
    return int(np.count_nonzero(np.diff(f) == 1) + f[0])


def compute_metrics(
    plan: Plan,
    log: Mapping[str, np.ndarray],
    touchdowns: Sequence[Touchdown],
    apexes: Sequence[ApexCrossing],
    *,
    fell: bool,
    failure: Failure | None,
    wall_time: float,
) -> dict[str, Any]:
    """The fixed metrics of a walk (SI units; ``None`` where a quantity never occurred).

    Args:
        plan: the plan that was tracked.
        log: the per-tick arrays (see the module docstring), possibly cut short by a failure.
        touchdowns: realised landings.
        apexes: realised apex crossings.
        fell: whether the robot fell.
        failure: why the run ended early, or None (stored as its record).
        wall_time: s of wall-clock time the closed loop took.
    """
    t = np.asarray(log["t"], float)
    n = t.size
    sim_time = float(t[-1] - t[0]) if n > 1 else 0.0
    com_ref = np.asarray(log["com_reference"] if "com_reference" in log else log["com_plan"])
    err = np.linalg.norm(np.asarray(log["com_sim"]) - com_ref, axis=1) if n else np.zeros(0)
    sides = (Side.LEFT, Side.RIGHT)
    slip_speed = {s: np.asarray(log[f"{s.value}_slip_speed"], float) for s in sides}
    loaded = {s: np.asarray(log[f"{s.value}_loaded"], bool) for s in sides}
    slipping = {s: np.asarray(log[f"{s.value}_slipping"], bool) for s in sides}
    skidding = {s: np.asarray(log[f"{s.value}_skidding"], bool) for s in sides}
    margins = np.asarray(log["margins"], float).ravel()
    margins = margins[np.isfinite(margins)]
    margins_all = np.asarray(log["margins_all"], float).ravel()
    margins_all = margins_all[np.isfinite(margins_all)]
    qp_ok = np.asarray(log["qp_ok"], bool)
    fallback = np.asarray(log["qp_fallback"], np.int8) if "qp_fallback" in log else np.zeros(0, np.int8)
    stance_slack = np.asarray(log["qp_stance_slack"], float) if "qp_stance_slack" in log else np.zeros(0)
    stance_slack = stance_slack[np.isfinite(stance_slack)]
    solve = np.asarray(log["qp_solve_time"], float)

    by_hold = {td.foothold: td for td in touchdowns}
    index_of = {id(h): i for i, h in enumerate(plan.footholds)}

    def cop_excursion(hold: Foothold) -> float:
        """Largest horizontal CoP distance from the point foothold aimed at in its single support."""
        td = by_hold.get(index_of[id(hold)])
        centre = np.array((td.target if td else hold.position)[:2])
        lo = hold.land_time
        hi = hold.lift_time if hold.lift_time is not None else math.inf
        other = np.asarray(log[f"{hold.foot.other.value}_planned_contact"], bool)
        sel = (t >= lo) & (t <= hi) & ~other & loaded[hold.foot]
        if not np.any(sel):
            return 0.0
        d = np.linalg.norm(np.asarray(log[f"{hold.foot.value}_cop"])[sel, :2] - centre, axis=1)
        return float(np.nanmax(d)) if np.isfinite(d).any() else 0.0

    cop_offset = max((cop_excursion(h) for h in plan.footholds), default=0.0)
    per_step = []
    by_apex = {a.step: a for a in apexes}
    for k, step in enumerate(plan.steps):
        hold_index = k + 1  # plan.footholds[0] is the start stance foothold
        hold = plan.footholds[hold_index]
        td = by_hold.get(hold_index)
        ap = by_apex.get(k)
        lo = hold.land_time
        hi = hold.lift_time if hold.lift_time is not None else math.inf
        sel = (t >= lo) & (t <= hi)
        use = np.asarray(log[f"{step.foot.value}_net_friction_use"], float)[sel]
        per_step.append(
            {
                "step": k,
                "foot": step.foot.value,
                "planned_apex_velocity": list(step.apex_velocity),
                "apex_velocity": list(ap.velocity) if ap else None,
                "planned_apex_time": step.apex_time,
                "apex_time": ap.time if ap else None,
                "planned_touchdown_time": hold.land_time if k > 0 else None,
                "touchdown_time": td.time if td else None,
                "landing_error": td.error if td else None,
                "foothold_shift": td.shift if td else None,
                "cop_excursion": cop_excursion(hold),
                "peak_friction_use": _nan_stat(np.max, use),  # |F_t| / (mu F_n) of the foot's total force
            }
        )
    steps_completed = sum(
        1 for s in per_step if s["apex_time"] is not None and (s["step"] == 0 or s["touchdown_time"] is not None)
    )
    slip_dist = max((float(np.max(log[f"{s.value}_slip_distance"])) for s in sides if n), default=0.0)
    skid_dist = max((float(np.max(log[f"{s.value}_skid_distance"])) for s in sides if n), default=0.0)
    sliding = {s: loaded[s] & ~skidding[s] for s in sides}  # loaded after the touchdown skid
    return {
        "fell": bool(fell),
        "failure": None if failure is None else failure.to_json(),
        "steps_planned": len(plan.steps),
        "steps_completed": steps_completed,
        "sim_time": sim_time,
        "wall_time": wall_time,
        "real_time_factor": sim_time / wall_time if wall_time > 0 else None,
        "com_error_rms": float(np.sqrt(np.mean(err**2))) if n else None,
        "com_error_max": float(np.max(err)) if n else None,
        "landing_error_max": max((td.error for td in touchdowns), default=None),
        "foothold_shift_max": max((td.shift for td in touchdowns), default=None),
        "slip_events": sum(count_events(slipping[s]) for s in sides),
        "slip_max_speed": max(
            (float(np.max(slip_speed[s][sliding[s]])) for s in sides if sliding[s].any()), default=0.0
        ),
        "slip_max_distance": slip_dist,
        "touchdown_skid_max_speed": max(
            (float(np.max(slip_speed[s][skidding[s]])) for s in sides if skidding[s].any()), default=0.0
        ),
        "touchdown_skid_max_distance": skid_dist,
        "friction_margin_min": float(np.min(margins)) if margins.size else None,
        "friction_margin_p05": float(np.percentile(margins, 5)) if margins.size else None,
        # the same over every contact of a loaded foot, including grazing ones under 15 N
        "friction_margin_min_all_contacts": float(np.min(margins_all)) if margins_all.size else None,
        "friction_margin_p05_all_contacts": float(np.percentile(margins_all, 5)) if margins_all.size else None,
        "friction_margin_qp_min": _nan_stat(np.min, np.asarray(log["qp_margin_min"], float)),
        # the soft friction pyramid's largest corner slack (controllers.wbc.WBCConfig.friction_hard)
        "qp_friction_slack_max": _nan_stat(np.max, np.asarray(log["qp_friction_slack"], float))
        if "qp_friction_slack" in log
        else None,
        "cop_offset_max": cop_offset,
        "qp_failures": int(np.count_nonzero(~qp_ok)),
        # ticks that applied controllers.qp_fallback's solution (WBCConfig.qp_fallback; logs without it: 0)
        "qp_fallback_ticks": int(np.count_nonzero(fallback)),
        "qp_relaxed_ticks": int(np.count_nonzero(fallback == LOG_STAGE_RELAXED)),
        "qp_stance_slack_max": float(np.max(stance_slack, initial=0.0)),
        "qp_solve_time_median": _nan_stat(np.median, solve),
        "qp_solve_time_p99": _nan_stat(lambda a: np.percentile(a, 99), solve),
        "per_step": per_step,
    }


def empty_metrics(plan: Plan | None, *, failure: Failure | None, wall_time: float) -> dict[str, Any]:
    """The fixed metrics of a run that simulated nothing (planning or the start stance failed, or
    it was interrupted first): every key of :data:`METRIC_KEYS`, ``None`` where nothing was measured.
    """
    out: dict[str, Any] = dict.fromkeys(METRIC_KEYS)
    out |= {
        "fell": False,
        "failure": None if failure is None else failure.to_json(),
        "wall_time": wall_time,
        "steps_planned": len(plan.steps) if plan is not None else None,
        "steps_completed": 0 if plan is not None else None,
        "per_step": [],
    }
    return out
