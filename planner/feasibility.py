"""The check the paper skipped: can the planned CoM motion be produced with the terrain's friction?

The paper notes that its multi-contact phases entail internal forces that "would then need to be
validated against the friction characteristics of the terrain", and that this was "not done
here". This module does it for every phase of a plan, before any simulation.

Model (stated):

* the robot is a point mass m at the CoM (the planner's own model, Eq. 2 with m_com = 0), so the
  net contact force is F = m (a_com - g), g = (0, 0, -g), and its net moment about the CoM is zero;
* each stance foot is a flat rectangular sole (``sole_length`` x ``sole_width``, centred on its
  foothold, lying on the foothold's tilted board) pushing with forces at its four corners, each
  inside a friction cone of coefficient mu about the sole normal (so the CoP of each sole may be
  anywhere inside it, and torsion about the normal is available);
* single support: the force through the CoM and the planned CoP is parallel for every corner, so
  the least mu is the force's own tangential-to-normal ratio, mu = |F_t| / F_n about the sole's
  normal (closed form; F_n <= 0 means the leg would have to pull);
* a foot rolling about its toe or heel (:mod:`planner.rolling`; in double support, and with
  ``reach.rockers`` in single support too) pushes at that edge's two corners only (in single
  support the force then passes through the edge's midpoint, the rocker's pivot, and the least
  mu is the same ratio);
* double support (the multi-contact windows and the start/stop stances): the least mu for which
  corner forces of both soles exist with the planned net force and zero net moment about the CoM,
  found by bisection on mu, each step a non-negative least-squares feasibility test; each cone
  is approximated from inside by a 16-sided pyramid, which overestimates the least mu by at most 1/cos(pi/16) - 1 = 2 %.

The *margin* of a phase is 1 - mu_required / mu_available (negative: infeasible).

What the point-mass model leaves out (:data:`LEAVES_OUT`, printed with every report): the swing
leg's momentum (the stance foot also stops and starts the swing leg, a shear the point mass never
asks for), the touchdown impact (a landing sole skids for a few milliseconds on its first load),
and the whole-body controller's friction safety factor (its QP commands at most
``friction_safety`` x mu, 0.7 by default, so a phase needing more than 0.7 mu is outside what the
controller will ask for even where physics would allow it). A feasible phase is therefore a
necessary condition, not a sufficient one: ``python -m experiments.report`` puts MuJoCo's measured
demand per phase next to this prediction, and the ratio is the margin to apply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from planner.body import REFERENCE_BODY
from planner.plan import ContactMode, Foothold, Plan
from planner.rotations import matrix_from_quat

FloatArray = NDArray[np.float64]

SOLE_LENGTH = REFERENCE_BODY.sole_length  # m, default sole (models/biped's; pass the robot's)
SOLE_WIDTH = REFERENCE_BODY.sole_width  # m
CONE_FACETS = 16  # sides of the inner pyramid approximating each friction cone
MU_MAX = 10.0  # largest coefficient searched; above it a phase is reported as needing > MU_MAX
MU_TOLERANCE = 1e-3  # bisection tolerance on mu
SAMPLE_PERIOD = 0.01  # s between checked samples inside a phase
_PULL = "pull"
_BRACKET = 1.03  # first bracket around the previous sample's answer (demand varies smoothly)
_FIRST_GUESS = 0.5
_FEASIBLE_RESIDUAL = 1e-9  # relative residual of the non-negative least-squares feasibility test
LEAVES_OUT = (
    "the point-mass model leaves out the swing leg's momentum, the touchdown impact and the "
    "whole-body QP's friction safety factor (it commands at most 0.7 mu by default): a feasible "
    "phase is necessary, not sufficient; python -m experiments.report measures the demand per phase "
    "in MuJoCo next to this prediction (the ratio is the margin to apply)"
)


@dataclass(frozen=True)
class PhaseCheck:
    """Friction demand of one phase of the plan.

    Attributes:
        kind: ``"single"`` (single support on ``step``), ``"double"`` (the multi-contact window
            after ``step``), ``"start"`` or ``"stop"`` (the standing double supports).
        step: the step index the phase belongs to.
        start: phase start time, s; end: phase end time, s.
        mu_required: the largest least-mu over the phase's samples (``math.inf`` if some sample
            needs a pulling contact or more than ``MU_MAX``).
        time_of_max: when that largest demand occurs, s.
        mu_available: the terrain's friction coefficient.
        margin: 1 - mu_required / mu_available.
        feasible: mu_required <= mu_available.
        note: why a phase is infeasible beyond friction (e.g. ``"pull"``), else empty.
    """

    kind: str
    step: int
    start: float
    end: float
    mu_required: float
    time_of_max: float
    mu_available: float
    margin: float
    feasible: bool
    note: str = ""


def single_support_mu(force: FloatArray, normal: FloatArray) -> float:
    """Least mu for a force on one sole with the given unit normal (inf if it would pull)."""
    fn = float(force @ normal)
    if fn <= 0.0:
        return math.inf
    return float(np.linalg.norm(force - fn * normal)) / fn


def _sole_corners(
    hold: Foothold, length: float, width: float, edges: tuple[int, ...] = (1, -1)
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Corner positions (4, 3) (or (2, 3) of one edge: ``edges`` (1,) the toe, (-1,) the heel),
    the sole normal and the two in-plane unit axes (2, 3).
    """
    r = matrix_from_quat(np.array(hold.quat))
    centre = np.array(hold.position)
    corners = np.array(
        [centre + r @ np.array([sx * length / 2, sy * width / 2, 0.0]) for sx in edges for sy in (1, -1)]
    )
    return corners, r[:, 2], r[:, :2].T


def _generators(normal: FloatArray, axes: FloatArray, mu: float) -> FloatArray:
    """Edges of the inner friction pyramid: n + mu (cos a t1 + sin a t2), (CONE_FACETS, 3)."""
    ang = 2.0 * np.pi * np.arange(CONE_FACETS) / CONE_FACETS
    t = np.cos(ang)[:, None] * axes[0] + np.sin(ang)[:, None] * axes[1]
    return normal[None, :] + mu * t


def double_support_mu(
    force: FloatArray, com: FloatArray, soles: list[tuple[FloatArray, FloatArray, FloatArray]], hint: float
) -> float:
    """Least mu (bisection) for corner forces of several soles with resultant ``force`` and zero
    moment about ``com``; ``hint`` (a previous sample's answer, or 0) narrows the first bracket.
    Returns inf above ``MU_MAX``.
    """
    b_eq = np.concatenate([force, np.zeros(3)])
    scale = float(np.linalg.norm(force))

    def feasible(mu: float) -> bool:
        blocks = []
        for corners, normal, axes in soles:
            gen = _generators(normal, axes, mu)  # (F, 3)
            arms = corners - com  # (4, 3)
            moments = np.cross(arms[:, None, :], gen[None, :, :])  # (4, F, 3)
            forces = np.broadcast_to(gen, moments.shape)
            blocks.append(np.concatenate([forces, moments], axis=2).reshape(-1, 6))
        a_eq = np.concatenate(blocks).T
        _, residual = nnls(a_eq, b_eq)  # b in the cone of the columns <=> zero residual
        return bool(residual <= _FEASIBLE_RESIDUAL * scale)

    # bracket [lo, hi] with feasible(hi) and not feasible(lo) (lo = 0 counts as infeasible)
    if hint > 0:
        lo, hi = hint / _BRACKET, hint * _BRACKET
        if not feasible(hi):
            lo, hi = hi, hi * 2.0
        elif feasible(lo):
            lo, hi = 0.0, lo
    else:
        lo, hi = 0.0, _FIRST_GUESS
    while not feasible(hi):
        lo, hi = hi, hi * 2.0
        if hi > MU_MAX:
            return math.inf
    while hi - lo > MU_TOLERANCE:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def check_plan(
    plan: Plan, mass: float = 1.0, sole_length: float = SOLE_LENGTH, sole_width: float = SOLE_WIDTH
) -> list[PhaseCheck]:
    """The friction demand of every phase of a complete plan (see the module docstring).

    ``mass`` scales forces only; the required mu does not depend on it.

    Raises:
        ValueError: the plan has no trajectory.
    """
    tr = plan.trajectory
    if tr is None:
        raise ValueError("the plan is incomplete: nothing to check")
    mu_avail = plan.terrain.friction
    g = np.array([0.0, 0.0, -plan.spec.gravity])
    soles = {id(f): _sole_corners(f, sole_length, sole_width) for f in plan.footholds}
    edge_soles = {
        (id(f), mode): _sole_corners(f, sole_length, sole_width, (1,) if mode == ContactMode.TOE else (-1,))
        for f in plan.footholds
        for mode in (ContactMode.TOE, ContactMode.HEEL)
    }

    def sole(f: Foothold, i: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """A foot's contact points at sample i: its edge while it rolls (planner.rolling)."""
        mode = ContactMode(
            int(tr.feet[f.foot].mode[i])
        )  # (a sample rounded onto a lift-off or touchdown may read swing)
        return edge_soles[(id(f), mode)] if mode in (ContactMode.TOE, ContactMode.HEEL) else soles[id(f)]

    def stance_at(t: float) -> list[Foothold]:
        return [f for f in plan.footholds if f.land_time <= t and (f.lift_time is None or t <= f.lift_time)]

    phases: list[tuple[str, int, float, float]] = []
    assert plan.start is not None and plan.stop is not None
    phases.append(("start", 0, plan.start.rest_until, plan.start.junction_time))
    n = len(plan.steps)
    for k in range(n):
        lo = plan.start.junction_time if k == 0 else plan.double_support[k - 1].end
        hi = plan.stop.junction_time if k == n - 1 else plan.double_support[k].start
        phases.append(("single", k, lo, hi))
        if k < n - 1 and plan.double_support[k].end > plan.double_support[k].start:
            phases.append(("double", k, plan.double_support[k].start, plan.double_support[k].end))
    phases.append(("stop", n - 1, plan.stop.junction_time, plan.stop.rest_from))

    out: list[PhaseCheck] = []
    for kind, step, t0, t1 in phases:
        count = max(2, math.ceil((t1 - t0) / SAMPLE_PERIOD) + 1)
        times = np.linspace(t0, t1, count)
        # keep samples strictly inside the phase so the stance set is unambiguous
        eps = 1e-6
        times = np.clip(times, t0 + eps, t1 - eps) if t1 - t0 > 2 * eps else np.array([0.5 * (t0 + t1)])
        worst, worst_t, note, hint = 0.0, float(times[0]), "", 0.0
        for t in times:
            i = min(round(t / tr.dt), len(tr.t) - 1)
            force = mass * (tr.com_acceleration[i] - g)
            feet = stance_at(float(t))
            if kind == "single":
                foot = next(f for f in feet if f.foot is plan.steps[step].foot)
                mu = single_support_mu(force, soles[id(foot)][1])
                if mu == math.inf:
                    note = _PULL
            else:
                mu = double_support_mu(force, tr.com[i], [sole(f, i) for f in feet], hint)
                hint = mu if math.isfinite(mu) else hint
            if mu > worst:
                worst, worst_t = mu, float(t)
        margin = 1.0 - worst / mu_avail if math.isfinite(worst) else -math.inf
        out.append(PhaseCheck(kind, step, t0, t1, worst, worst_t, mu_avail, margin, worst <= mu_avail, note))
    return out


def format_report(checks: list[PhaseCheck]) -> str:
    """A text table of :func:`check_plan`'s result."""
    head = ("phase", "step", "t0 (s)", "t1 (s)", "mu req", "at (s)", "mu avail", "margin")
    lines = [f"{head[0]:8s} " + " ".join(f"{h:>8s}" for h in head[1:]) + "  verdict"]
    for c in checks:
        req = "inf" if not math.isfinite(c.mu_required) else f"{c.mu_required:.3f}"
        verdict = "ok" if c.feasible else f"INFEASIBLE{' (' + c.note + ')' if c.note else ''}"
        cells = (f"{c.step:d}", f"{c.start:.3f}", f"{c.end:.3f}", req, f"{c.time_of_max:.3f}", f"{c.mu_available:.3f}")
        lines.append(f"{c.kind:8s} " + " ".join(f"{v:>8s}" for v in cells) + f" {c.margin:8.3f}  {verdict}")
    bad = [c for c in checks if not c.feasible]
    lines.append(
        f"{len(checks)} phases, {len(bad)} infeasible; largest demand mu = {max(c.mu_required for c in checks):.3f}"
    )
    lines.append(f"note: {LEAVES_OUT}")
    return "\n".join(lines)


__all__ = ["PhaseCheck", "check_plan", "double_support_mu", "format_report", "single_support_mu"]
