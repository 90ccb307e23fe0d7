"""Single-contact motion of the CoM over one foot: the step's phase curve and its time course.

A :class:`StepMotion` is anchored at the step's apex (x_k, xdot = v_k) and covers a domain of x
around it (from the previous to the next foothold). Forward integration from the apex gives the
curve for x > x_k and backward integration the curve for x < x_k (Sec. II-C, Fig. 3b); here both
are exact: the phase curve xdot(x) is closed form on every surface piece (see
:mod:`planner.pendulum`) and is propagated piece by piece, so the pendulum height changes exactly
where the CoM crosses a surface vertex. Durations, the lateral motion (Eq. 13) and time samples
come from the arcs of :mod:`planner.arcs`.

**Rockers** (not in the paper; :mod:`planner.rolling`). A step's pivot may follow the sole's
rockers (:class:`Rocker`): the heel edge's midpoint while the CoM is behind that edge (the foot
landed on its heel), the sole centre in between, and the toe edge's midpoint once the CoM has
passed it (the heel lifts). Each segment's pendulum (Eq. 10) turns about its own pivot (x_p, z_p)
and is measured from it, so the curve stays closed form piece by piece; the velocity is
continuous where the pivot moves and the acceleration steps, as it steps at every transition of
the paper's point feet. Heel and toe rockers mirror each other, so on even ground the forward
half of a step takes as long as the backward half and the lateral gait of Eq. 18 stays periodic
(a toe rocker alone makes the forward half slower and the apex offsets grow by about a third per
step). The lateral CoP y_c does not move (a zero-yaw foot's edge midpoints have the sole centre's
y), so Eq. 13's maps stay linear.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from planner.arcs import Arc, make_arc
from planner.errors import SurfaceError
from planner.pendulum import PendulumPiece
from planner.surface import CoMSurface

FloatArray = NDArray[np.float64]

MIN_PENDULUM_HEIGHT = 0.05  # m; a CoM closer to the CoP plane than this is rejected


@dataclass(frozen=True)
class Rocker:
    """A pivot on a sole edge (module docstring): the heel's while the CoM is behind ``x``, the
    toe's once it is past ``x``.

    Attributes:
        x: the CoM x where the pivot moves between the edge and the sole centre, m.
        cop_x: the edge midpoint's x, m.
        cop_z: its z, m.
    """

    x: float
    cop_x: float
    cop_z: float


class SingleContactMotion(Protocol):
    """What the pipeline needs of a step's single-contact motion (exact or the paper's scheme)."""

    cop_x: float
    apex_velocity: float

    def w(self, x: float) -> float:
        """xdot^2 on the phase curve at x."""
        ...

    def velocity(self, x: float) -> float:
        """Xdot at x."""
        ...

    def stiffness(self, x: float) -> float:
        """Omega^2 at x."""
        ...

    def duration(self, x_a: float, x_b: float) -> float:
        """Time from x_a to x_b."""
        ...

    def lateral_map(self, x_a: float, x_b: float) -> FloatArray:
        """Lateral state-transition matrix from x_a to x_b."""
        ...

    def check_support(self, x_a: float, x_b: float) -> None:
        """Raise if the leg would have to pull on [x_a, x_b]."""
        ...

    def sample(self, x_a: float, x_b: float, tau: FloatArray, lateral0: tuple[float, float]) -> dict[str, FloatArray]:
        """Samples at times tau after the CoM passed x_a."""
        ...


class PendulumStep:
    """The data every single-contact motion shares: one foot's pendulum on the CoM surface.

    Args:
        surface: the CoM surface.
        cop_x: x_c, m.
        cop_z: z_c, m.
        apex_velocity: xdot when x = x_c, m/s (> 0).
        gravity: g, m/s^2.
        lo: lower end of the x domain the curve is needed on (< cop_x), m.
        hi: upper end (> cop_x), m.
        label: how error messages name this step (e.g. ``"steps[3]"``).
    """

    def __init__(
        self,
        surface: CoMSurface,
        cop_x: float,
        cop_z: float,
        apex_velocity: float,
        gravity: float,
        lo: float,
        hi: float,
        label: str = "step",
    ) -> None:
        self.surface = surface
        self.cop_x = cop_x
        self.cop_z = cop_z
        self.apex_velocity = apex_velocity
        self.gravity = gravity
        self.lo = lo
        self.hi = hi
        self.label = label


class StepMotion(PendulumStep):
    """The CoM's single-contact motion over one foot with CoP (x_c, z_c) and apex velocity v,
    exact (see the module docstring); constructed like :class:`PendulumStep`.

    Raises:
        SurfaceError: the surface comes closer than ``MIN_PENDULUM_HEIGHT`` to the CoP.
    """

    def __init__(
        self,
        surface: CoMSurface,
        cop_x: float,
        cop_z: float,
        apex_velocity: float,
        gravity: float,
        lo: float,
        hi: float,
        label: str = "step",
        heel: Rocker | None = None,
        toe: Rocker | None = None,
    ) -> None:
        super().__init__(surface, cop_x, cop_z, apex_velocity, gravity, lo, hi, label)
        if heel is not None and not heel.x < cop_x:
            raise ValueError(f"{label}: the heel rocker's x {heel.x} must lie behind the CoP x {cop_x}")
        if toe is not None and not toe.x > cop_x:
            raise ValueError(f"{label}: the toe rocker's x {toe.x} must lie ahead of the CoP x {cop_x}")
        self.heel = heel if heel is not None and heel.x > lo else None
        self.toe = toe if toe is not None and toe.x < hi else None
        # segments: surface pieces, also split at the apex so that the arcs of the forward and
        # backward curves are shared by every interval that contains them (arc cache), and where
        # the pivot moves between a rocker edge and the sole centre (module docstring)
        bps = surface.breakpoints()
        inside = bps[bisect.bisect_right(bps, lo) : bisect.bisect_left(bps, hi)]
        cuts = set(inside) | ({cop_x} if lo < cop_x < hi else set())
        cuts |= {r.x for r in (self.heel, self.toe) if r is not None}
        self._bounds = [lo, *sorted(cuts), hi]
        self._pend: list[PendulumPiece] = []
        self._cx: list[float] = []  # each segment's pivot x
        for a, b in zip(self._bounds, self._bounds[1:], strict=False):
            piece = surface.pieces[surface.piece_index(0.5 * (a + b))]
            cx, cz = cop_x, cop_z
            if self.toe is not None and a >= self.toe.x:
                cx, cz = self.toe.cop_x, self.toe.cop_z
            elif self.heel is not None and b <= self.heel.x:
                cx, cz = self.heel.cop_x, self.heel.cop_z
            pend = PendulumPiece(piece.z(cx) - cz, piece.c2, gravity)
            ua, ub = a - cx, b - cx
            p_min = min(pend.p(ua), pend.p(ub), pend.p(min(max(0.0, ua), ub)))
            if p_min < MIN_PENDULUM_HEIGHT:
                raise SurfaceError(
                    f"{label}: the CoM surface between x = {a:.4g} and {b:.4g} m is only {p_min:.4g} m "
                    f"above the CoP (x = {cx:.4g}, z = {cz:.4g} m) measured as in Eq. 10; the "
                    f"pendulum needs at least {MIN_PENDULUM_HEIGHT} m: raise com_height or the surface"
                )
            self._pend.append(pend)
            self._cx.append(cx)
        # anchor of each segment: (x, w) at its end nearest the apex, propagated from the apex
        j0 = self._segment(cop_x)
        n = len(self._pend)
        anchors: list[tuple[float, float]] = [(0.0, 0.0)] * n
        anchors[j0] = (cop_x, apex_velocity**2)
        for j in range(j0 + 1, n):
            x_prev, w_prev = anchors[j - 1]
            xb, c = self._bounds[j], self._cx[j - 1]
            anchors[j] = (xb, self._pend[j - 1].w(xb - c, x_prev - c, w_prev))
        for j in range(j0 - 1, -1, -1):
            x_next, w_next = anchors[j + 1]
            xb, c = self._bounds[j + 1], self._cx[j + 1]
            anchors[j] = (xb, self._pend[j + 1].w(xb - c, x_next - c, w_next))
        self._anchors = anchors
        self._arc_cache: dict[tuple[int, float, float], Arc] = {}

    # -- phase curve --------------------------------------------------------------------------
    def _segment(self, x: float) -> int:
        return min(max(bisect.bisect_right(self._bounds, x) - 1, 0), len(self._pend) - 1)

    def w(self, x: float) -> float:
        """xdot^2 on the phase curve at x (closed form)."""
        j = self._segment(x)
        x0, w0 = self._anchors[j]
        c = self._cx[j]
        return self._pend[j].w(x - c, x0 - c, w0)

    def velocity(self, x: float) -> float:
        """Sagittal velocity xdot > 0 at x."""
        return math.sqrt(self.w(x))

    def accel(self, x: float) -> float:
        """Sagittal acceleration xddot at x (Eq. 10, general form)."""
        j = self._segment(x)
        return self._pend[j].accel(x - self._cx[j], self.w(x))

    def stiffness(self, x: float) -> float:
        """Omega^2 at x: yddot = Omega^2 (y - y_c) (Eq. 13, general form)."""
        j = self._segment(x)
        return self._pend[j].stiffness(x - self._cx[j], self.w(x))

    # -- arcs -------------------------------------------------------------------------------
    def arcs(self, x_a: float, x_b: float) -> list[Arc]:
        """The arcs covering [x_a, x_b] in order (x_a < x_b, both inside the domain)."""
        return [arc for arc, _ in self._arcs(x_a, x_b)]

    def _arcs(self, x_a: float, x_b: float) -> list[tuple[Arc, float]]:
        """The arcs covering [x_a, x_b] in order, each with its pivot x (its u = x - pivot)."""
        if not self.lo - 1e-12 <= x_a < x_b <= self.hi + 1e-12:
            raise ValueError(f"{self.label}: [{x_a}, {x_b}] is not inside the domain [{self.lo}, {self.hi}]")
        out: list[tuple[Arc, float]] = []
        for j in range(self._segment(x_a), len(self._pend)):
            a = max(x_a, self._bounds[j])
            b = min(x_b, self._bounds[j + 1])
            if b <= a:
                if self._bounds[j] >= x_b:
                    break
                continue
            c = self._cx[j]
            u0, u1 = a - c, b - c
            key = (j, u0, u1)
            arc = self._arc_cache.get(key)
            if arc is None:
                xa, wa = self._anchors[j]
                arc = make_arc(self._pend[j], u0, u1, self._pend[j].w(u0, xa - c, wa))
                self._arc_cache[key] = arc
            out.append((arc, c))
        return out

    def duration(self, x_a: float, x_b: float) -> float:
        """Time the CoM takes from x_a to x_b (x_a <= x_b)."""
        if x_b == x_a:
            return 0.0
        return sum(a.duration for a in self.arcs(x_a, x_b))

    def lateral_map(self, x_a: float, x_b: float) -> FloatArray:
        """Phi: (y - y_c, ydot) at x_a -> at x_b (x_a <= x_b), Eq. 13 integrated with this
        step's sagittal timing.
        """
        phi = np.eye(2)
        if x_b == x_a:
            return phi
        for arc in self.arcs(x_a, x_b):
            phi = arc.phi @ phi
        return phi

    def check_support(self, x_a: float, x_b: float) -> None:
        """Raise if the leg would have to pull (g + z'' xdot^2 <= 0) anywhere on [x_a, x_b]."""
        for arc, c in self._arcs(x_a, x_b):
            for u, w in ((arc.u0, arc.w0), (arc.u1, arc.v1**2)):
                if arc.piece.gravity + arc.piece.kappa * w <= 0.0:
                    raise SurfaceError(
                        f"{self.label}: at x = {u + c:.4g} m the CoM would leave the ground: "
                        f"the surface curvature {arc.piece.kappa:.4g} 1/m at xdot = {math.sqrt(w):.4g} m/s "
                        "needs a pulling leg (g + z'' xdot^2 <= 0); widen surface_blend or slow down"
                    )

    def sample(self, x_a: float, x_b: float, tau: FloatArray, lateral0: tuple[float, float]) -> dict[str, FloatArray]:
        """Samples at times ``tau`` (s since the CoM passed x_a; within [0, duration]).

        Args:
            x_a: start of the interval, m.
            x_b: end of the interval, m.
            tau: sample times since x_a, s.
            lateral0: (y - y_c, ydot) at x_a.

        Returns:
            ``x``, ``xd``, ``xdd``, ``e`` (= y - y_c), ``yd``, ``ydd``, arrays shaped like tau.
        """
        tau = np.asarray(tau, float)
        out = {k: np.empty_like(tau) for k in ("x", "xd", "xdd", "e", "yd", "ydd")}
        if tau.size == 0:
            return out
        pairs = self._arcs(x_a, x_b) if x_b > x_a else []
        arcs = [arc for arc, _ in pairs]
        if not arcs:  # a zero-length interval: the state at x_a
            om2 = self.stiffness(x_a)
            out["x"][:], out["xd"][:], out["xdd"][:] = x_a, self.velocity(x_a), self.accel(x_a)
            out["e"][:], out["yd"][:], out["ydd"][:] = lateral0[0], lateral0[1], om2 * lateral0[0]
            return out
        starts = np.cumsum([0.0] + [a.duration for a in arcs])
        state = np.array(lateral0, float)
        which = np.clip(np.searchsorted(starts, tau, side="right") - 1, 0, max(len(arcs) - 1, 0))
        for i, arc in enumerate(arcs):
            sel = which == i
            if np.any(sel):
                t_local = tau[sel] - starts[i]
                u, xd, xdd = arc.sample(t_local)
                e, yd, ydd = arc.lateral(t_local, u, float(state[0]), float(state[1]))
                out["x"][sel] = u + pairs[i][1]
                out["xd"][sel], out["xdd"][sel] = xd, xdd
                out["e"][sel], out["yd"][sel], out["ydd"][sel] = e, yd, ydd
            state = arc.phi @ state
        return out
