"""Swing-foot trajectories (Sec. III-D, Fig. 5b-d): lift off and land at the planned times with
zero velocity and acceleration (or, with ``touchdown_speed``, descending), clearing the terrain
between the footholds.

The swing lasts T from lift-off at t0. With tau = (t - t0) / T:

* horizontally the foot follows a minimum-jerk profile s(r) = 10 r^3 - 15 r^4 + 6 r^5 with
  r = (tau - a) / (1 - a - b), so it moves vertically only during the first ``a`` =
  ``lift_fraction`` and the last ``b`` = ``land_fraction`` (default a) of the swing; a larger b
  keeps the sole higher above its foothold where its horizontal motion ends (by at least
  ``clearance`` s(b / (1 - descent start)): 25 mm at b = 0.25 with the defaults), so that a bump
  the planner does not know meets the sole over its foothold, not short of it (``flat`` with
  10 mm of unknown noise, seed 6: ``lift_fraction`` 0 ends the horizontal motion at the
  landing, the sole's toe met a bump 8 cm short of the foothold 77 ms before the planned landing,
  and the walk fell at step 4);
* vertically it rises from the lift-off height to an apex height A over the first half with the
  same profile, and descends to the landing height over the second half (C2 at the apex); onto a
  lower board the apex is at the share ``down_apex_share`` of the swing instead of a half (the
  foot stays high while the stance heel is down, then descends faster); where a higher board in
  between would make so late an apex higher (a late apex rises slowly past it: 0.67 m above
  lift-off over a 0.19 m board at 0.65 with ``lift_fraction`` 0, the swing knee then at its
  flexion limit), the rise ends earlier and the foot holds its apex height until the descent
  starts at that share (:func:`plan_swing`; C2 at both ends of the hold). Onto a higher board
  with ``up_apex_share`` given, the apex is at the latest of :data:`UP_SHARES` shares from
  ``MIN_APEX_SHARE`` to it whose apex is within :data:`UP_APEX_TOLERANCE` of the least of
  theirs: with the riser far ahead of the lift-off the foot rises mostly after it has passed
  under the hip (Table I's first swing: a mid-swing apex under the hip folded its knee to 146
  deg against the 137.5 deg joint; at 0.7 of the swing, 134 deg), with a riser just ahead it
  rises early (the board's second swing: 0.5 m up by a third of the swing, where a mid-swing
  apex would be 0.73 m high). With a
  touchdown speed v > 0 (``swing.touchdown_speed``; the paper's Fig. 5 lands at rest, v = 0) the
  descent is the quintic with z = A, z' = z'' = 0 at the apex and z = landing height, z' = -v,
  z'' = 0 at the planned landing: with sigma = (tau - a_z) / (1 - a_z) and h = (1 - a_z) T, a_z
  the share at which the descent starts (the apex's, or the hold's end),
  z = A - (A - z1) s(sigma) + v h sigma^3 (1 - sigma)(4 - 3 sigma), never below the min-jerk
  descent, so a foot that meets ground higher than planned lands early by about height / v
  instead of the time a foot arriving at rest needs, and one that meets none keeps descending
  (the controller continues at v past the planned time);
* its orientation turns from the lift-off foothold's tilt to the landing one's along the shortest
  rotation, with the horizontal profile.

A is the least height such that the foot is at least ``clearance`` above both footholds at the
apex, and at every moment at least ``clearance`` above every *obstacle* under the sole (a
``sole_length`` x ``sole_width`` rectangle centred on the foot point): terrain higher than the
plane of the board the foot left (while it rises), of the lower of the two boards' planes
(while it holds its apex height) or of the board it lands on (while it descends) -- a riser,
a higher board in between, a bump. Terrain at or below that plane is no obstacle, so the foot can
leave and reach its footholds; an obstacle under the sole at lift-off or touchdown (a
foothold too close to a riser) is an error. While it descends the sole (tilted as planned) also
stays above the board it lands on by ``clearance`` (1 - s), s the horizontal progress, zero at
touchdown: a riser in front of a board that slopes down towards the foothold (Table I's board)
is that board's plane, so no obstacle, but the sole's front reaches it before the foot point
does (without the rule the sole's front cut 37 mm into the riser's top). Over a flat board the
rule does not bind for ``lift_fraction`` <= 1/4 (the descent then lags the horizontal profile);
of the report's and ``experiments.heel_toe``'s 156 plans it changed only ``mocap_board``'s (and
``inclined_level`` seed 0's heel-to-toe one, through the band fit's knee bound). A is chosen on
the min-jerk descent; the touchdown-speed term only raises the descent, so it clears the same
obstacles.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.errors import SwingError
from planner.rotations import matrices_from_quats, quat_multiply, relative_rotation_vector
from planner.spec import MIN_APEX_SHARE, SwingSpec
from planner.terrain import Board, Terrain

FloatArray = NDArray[np.float64]

_CHECK_POINTS = 61  # samples of tau used to choose the apex height
_GRID = (7, 3)  # points along x and y of the sole rectangle checked for obstacles
OBSTACLE_TOLERANCE = 1e-4  # m above the reference board plane that makes terrain an obstacle
DOWN_SHARES = 6  # apex shares tried onto a lower board, from down_apex_share to 1/2
APEX_TOLERANCE = 0.005  # m a later apex may rise above a mid-swing one
UP_SHARES = 11  # apex shares tried onto a higher board, from MIN_APEX_SHARE to up_apex_share
UP_APEX_TOLERANCE = 0.015  # m above the least of their apexes the share used may have
DESCENT_REFINE = 4  # the landing board's rule is sampled this many times finer than the obstacles'


_Ends = tuple[
    tuple[float, float, float],
    tuple[float, float, float],
    tuple[float, float, float, float],
    tuple[float, float, float, float],
    float,
    float,
]  # a swing's (p0, p1, q0, q1, t0, t1), as :class:`Swing` takes them


def min_jerk(r: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """s, ds/dr, d2s/dr2 of the minimum-jerk profile 10 r^3 - 15 r^4 + 6 r^5, r clipped to [0, 1]."""
    r = np.clip(r, 0.0, 1.0)
    return (
        r**3 * (10.0 - 15.0 * r + 6.0 * r**2),
        30.0 * r**2 * (1.0 - r) ** 2,
        60.0 * r * (1.0 - r) * (1.0 - 2.0 * r),
    )


def horizontal_profile(
    t: FloatArray, t0: float, t1: float, lift_fraction: float, land_fraction: float | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """s(t), ds/dt, d2s/dt2 of a swing's horizontal min-jerk profile (module docstring): from 0 at
    t0 + a T to 1 at t1 - b T, with T = t1 - t0, a = ``lift_fraction`` and b = ``land_fraction``
    (``None``: a); constant outside.
    """
    dur = t1 - t0
    a = lift_fraction
    ends = 2.0 * a if land_fraction is None else a + land_fraction  # 2 a as before when symmetric
    span = (1.0 - ends) * dur
    s, ds, dds = min_jerk(((t - t0) / dur - a) / (1.0 - ends))
    return s, ds / span, dds / span**2


@dataclass(frozen=True)
class Swing:
    """One swing of a foot from p0 (orientation q0) at t0 to p1 (q1) at t1."""

    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    q0: tuple[float, float, float, float]
    q1: tuple[float, float, float, float]
    t0: float
    t1: float
    apex_height: float
    lift_fraction: float
    touchdown_speed: float = 0.0
    apex_share: float = 0.5
    descent_share: float | None = None
    land_fraction: float | None = None

    def __post_init__(self) -> None:
        if self.descent_share is not None and not (self.apex_share <= self.descent_share < 1.0):
            raise ValueError(
                f"Swing.descent_share must be in [apex_share = {self.apex_share!r}, 1), got {self.descent_share!r}"
            )

    @property
    def descent_start(self) -> float:
        """The share of the swing at which the descent begins (``descent_share``; the apex's when
        ``None``): the foot stays at its apex height from ``apex_share`` until then.
        """
        return self.apex_share if self.descent_share is None else self.descent_share

    def _shares(self, tau: FloatArray) -> tuple[NDArray[np.bool_], FloatArray, FloatArray]:
        """(not yet descending, rise/descent profile argument, its time span per unit) at shares
        ``tau``; on the apex plateau the rise's argument is held at 1.
        """
        a, f = self.apex_share, self.descent_start
        up = tau <= f
        arg = np.where(up, np.minimum(tau / a, 1.0), (1.0 - tau) / (1.0 - f))
        return up, arg, np.where(up, a, 1.0 - f)

    def _horizontal(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        return horizontal_profile(t, self.t0, self.t1, self.lift_fraction, self.land_fraction)

    def _vertical(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        dur = self.t1 - self.t0
        tau = np.clip((t - self.t0) / dur, 0.0, 1.0)
        up, arg, share = self._shares(tau)
        rise = np.where(up, self.apex_height - self.p0[2], self.apex_height - self.p1[2])
        s, ds, dds = min_jerk(arg)
        h = share * dur
        z = self.apex_height - rise * (1.0 - s)
        dz = np.where(up, rise, -rise) * ds / h
        ddz = rise * dds / h**2
        v = self.touchdown_speed
        if v > 0.0:  # the descent's touchdown-speed term (module docstring), zero at the apex
            a = self.descent_start
            sig = np.where(up, 0.0, (tau - a) / (1.0 - a))
            z = z + v * h * sig**3 * (1.0 - sig) * (4.0 - 3.0 * sig)
            dz = dz + v * sig**2 * (12.0 - 28.0 * sig + 15.0 * sig**2)
            ddz = ddz + (v / h) * sig * (24.0 - 84.0 * sig + 60.0 * sig**2)
        return z, dz, ddz

    def orientation(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Orientations (n, 4) at horizontal progress ``s`` (n,) (module docstring), and the
        rotation vector from q0 to q1.
        """
        q0 = np.array(self.q0)
        rv = relative_rotation_vector(q0, np.array(self.q1))
        angle = float(np.linalg.norm(rv))
        if angle == 0.0:
            return np.tile(q0, (len(s), 1)), rv
        half = 0.5 * angle * s
        rel = np.empty((len(s), 4))
        rel[:, 0] = np.cos(half)
        rel[:, 1:] = np.sin(half)[:, None] * (rv / angle)
        return quat_multiply(rel, q0), rv

    def evaluate(self, t: FloatArray) -> dict[str, FloatArray]:
        """Position, velocity, acceleration (n, 3), orientation (n, 4), angular velocity (n, 3)."""
        t = np.asarray(t, float)
        n = len(t)
        p0, p1 = np.array(self.p0), np.array(self.p1)
        s, ds, dds = self._horizontal(t)
        z, dz, ddz = self._vertical(t)
        d = p1 - p0
        pos = np.empty((n, 3))
        vel = np.empty((n, 3))
        acc = np.empty((n, 3))
        pos[:, :2] = p0[:2] + s[:, None] * d[:2]
        vel[:, :2] = ds[:, None] * d[:2]
        acc[:, :2] = dds[:, None] * d[:2]
        pos[:, 2], vel[:, 2], acc[:, 2] = z, dz, ddz
        quat, rv = self.orientation(s)
        return {
            "position": pos,
            "velocity": vel,
            "acceleration": acc,
            "quat": quat,
            "angular_velocity": ds[:, None] * rv[None, :],
        }


def _board_of(terrain: Terrain, foothold: FloatArray) -> int | None:
    """Index of the board under ``foothold`` (``None``: on the ground)."""
    return terrain.board_index(float(foothold[0]), float(foothold[1]))


def _board_apex(
    board: Board,
    rot: FloatArray,
    xy: FloatArray,
    s: FloatArray,
    frac: FloatArray,
    sole: FloatArray,
    p1: FloatArray,
    settings: SwingSpec,
) -> float:
    """The least apex height that keeps a descending sole (rotations ``rot`` (n, 3, 3), foot point
    ``xy`` (n, 2), horizontal progress ``s``, descent profile ``frac`` (n,), all > 0) above the
    board it lands on by ``clearance (1 - s)`` (:func:`_apex`); -inf where nothing binds. The
    plane is linear, so over the part of the sole above the board it is highest at a corner of
    that part: the sole's ``sole`` grid points (its x-y offsets, m) clipped into the board's
    rectangle, at the sole plane's height over each (the riser's edge included).
    """
    offset = np.einsum("nkj,ij->nik", rot[:, :, :2], sole)  # R g of each grid point g (yaw-free sole)
    px, py = xy[:, None, 0] + offset[..., 0], xy[:, None, 1] + offset[..., 1]
    over = np.any(board.contains(px, py), axis=1)
    if not np.any(over):
        return -math.inf
    qx = np.clip(px[over], board.x_min, board.x_max) - xy[over, None, 0]
    qy = np.clip(py[over], board.y_min, board.y_max) - xy[over, None, 1]
    r = rot[over]
    # the sole plane's height over (qx, qy) from the foot point: g solves R[:2, :2] g = q
    det = r[:, 0, 0] * r[:, 1, 1] - r[:, 0, 1] * r[:, 1, 0]
    gx = (r[:, 1, 1, None] * qx - r[:, 0, 1, None] * qy) / det[:, None]
    gy = (r[:, 0, 0, None] * qy - r[:, 1, 0, None] * qx) / det[:, None]
    lift = r[:, 2, 0, None] * gx + r[:, 2, 1, None] * gy
    need = board.plane_height(xy[over, None, 0] + qx, xy[over, None, 1] + qy) - lift
    need = need.max(axis=1) + settings.clearance * (1.0 - s[over]) - p1[2]
    bind = need > OBSTACLE_TOLERANCE  # touchdown's own round-off is no need
    if not np.any(bind):
        return -math.inf
    return float(np.max(p1[2] + need[bind] / frac[over][bind]))


def _plane(terrain: Terrain, foothold: FloatArray) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """Height of the plane of the board under ``foothold`` (the ground's when it is on none)."""
    i = _board_of(terrain, foothold)
    if i is None:
        return lambda x, y: np.full(np.broadcast(x, y).shape, terrain.ground_height)
    return terrain.boards[i].plane_height


def plan_swing(
    p0: FloatArray,
    q0: FloatArray,
    p1: FloatArray,
    q1: FloatArray,
    t0: float,
    t1: float,
    terrain: Terrain,
    settings: SwingSpec,
) -> Swing:
    """Choose the swing's apex height for the clearance rule of the module docstring; onto a
    lower board with ``down_apex_share`` above 1/2 the descent starts at ``down_apex_share`` and
    the rise ends at the latest of :data:`DOWN_SHARES` shares from there down to 1/2 whose apex
    is within :data:`APEX_TOLERANCE` of the one a rise by 1/2 needs (the foot then holds its apex
    height until the descent); a ``down_apex_share`` below 1/2 is the apex itself, no hold. Onto
    a higher board with ``up_apex_share`` given, the apex share is chosen as the module
    docstring says (no hold).

    Raises:
        SwingError: an obstacle lies under the sole at lift-off or touchdown.
    """
    down = settings.down_apex_share
    ends: _Ends = (tuple(p0), tuple(p1), tuple(q0), tuple(q1), t0, t1)
    if p1[2] < p0[2] and down > 0.5:  # noqa: PLR2004
        fastest = _apex(ends, terrain, settings, 0.5, down)
        for share in np.linspace(down, 0.5, DOWN_SHARES).tolist():
            apex = _apex(ends, terrain, settings, share, down)
            if apex <= fastest + APEX_TOLERANCE:  # the last share, 1/2, is the fastest rise itself
                break
        return Swing(*ends, apex, settings.lift_fraction, settings.touchdown_speed, share, down, settings.land_fraction)
    up = settings.up_apex_share
    if p1[2] > p0[2] and up is not None:
        shares = np.linspace(MIN_APEX_SHARE, up, UP_SHARES).tolist()
        apexes = [_apex(ends, terrain, settings, a, a) for a in shares]
        least = min(apexes)
        pairs = reversed(list(zip(shares, apexes, strict=True)))
        share, apex = next((a, h) for a, h in pairs if h <= least + UP_APEX_TOLERANCE)  # the latest low enough
    else:
        share = down if p1[2] < p0[2] else 0.5  # an earlier apex onto a lower board needs no hold
        apex = _apex(ends, terrain, settings, share, share)
    return Swing(
        *ends, apex, settings.lift_fraction, settings.touchdown_speed, share, land_fraction=settings.land_fraction
    )


def _apex(ends: _Ends, terrain: Terrain, settings: SwingSpec, share: float, descent: float) -> float:
    """The least apex height of the swing between ``ends`` that reaches it at ``share`` of the
    swing and starts its descent at ``descent`` (module docstring).
    """
    trial = Swing(*ends, 0.0, settings.lift_fraction, 0.0, share, descent, settings.land_fraction)
    p0, p1 = np.array(ends[0]), np.array(ends[1])
    t0, t1 = ends[4], ends[5]
    apex = max(p0[2], p1[2]) + settings.clearance
    t = np.linspace(t0, t1, _CHECK_POINTS)
    s, _, _ = trial._horizontal(t)
    xy = p0[None, :2] + s[:, None] * (p1[:2] - p0[:2])[None, :]
    gx = np.linspace(-0.5, 0.5, _GRID[0]) * settings.sole_length
    gy = np.linspace(-0.5, 0.5, _GRID[1]) * settings.sole_width
    sole = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    pts = xy[:, None, :] + sole[None, :, :]
    qx, qy = pts[..., 0], pts[..., 1]
    tau = (t - t0) / (t1 - t0)
    up, arg, _ = trial._shares(tau)
    ground = terrain.height(qx, qy)
    lift_plane, land_plane = _plane(terrain, p0)(qx, qy), _plane(terrain, p1)(qx, qy)
    holding = (up & (tau > share))[:, None]  # at the apex height, between the rise and the descent
    ref = np.where(holding, np.minimum(lift_plane, land_plane), np.where(up[:, None], lift_plane, land_plane))
    obstacle = np.where(ground > ref + OBSTACLE_TOLERANCE, ground, -np.inf).max(axis=1)
    need = obstacle + settings.clearance
    frac, _, _ = min_jerk(arg)
    z_from = np.where(up, p0[2], p1[2])
    blocked = np.isfinite(obstacle) & (frac <= 0.0) & (need > z_from)
    if np.any(blocked):
        where = p0 if up[np.flatnonzero(blocked)[0]] else p1
        raise SwingError(
            f"the swing from ({p0[0]:.3f}, {p0[1]:.3f}) to ({p1[0]:.3f}, {p1[1]:.3f}) m cannot clear the terrain: "
            f"at the foothold ({where[0]:.3f}, {where[1]:.3f}) m terrain higher than the foot's board lies under the "
            f"{settings.sole_length:g} x {settings.sole_width:g} m sole (swing.sole_length, swing.sole_width); "
            "move the foothold away from the board edge"
        )
    ok = np.isfinite(obstacle) & (frac > 0.0)
    if np.any(ok):
        apex = max(apex, float(np.max(z_from[ok] + (need[ok] - z_from[ok]) / frac[ok])))
    # descending, the sole stays above the board it lands on by the clearance shrinking with the
    # horizontal progress to zero at touchdown (the sole tilted as planned): a riser in front of a
    # board that slopes down towards the foothold is no obstacle by its plane, but the sole's
    # front reaches the board before the foot point does
    # (sampled DESCENT_REFINE times finer: the need peaks as the sole's front reaches the board)
    i = _board_of(terrain, p1)
    if i is not None:
        td = np.linspace(t0, t1, DESCENT_REFINE * (_CHECK_POINTS - 1) + 1)
        sd, _, _ = trial._horizontal(td)
        up_d, arg_d, _ = trial._shares((td - t0) / (t1 - t0))
        frac_d, _, _ = min_jerk(arg_d)
        down = ~up_d & (frac_d > 0.0)
        if np.any(down):
            xy_d = p0[None, :2] + sd[down, None] * (p1[:2] - p0[:2])[None, :]
            rot = matrices_from_quats(trial.orientation(sd[down])[0])
            board = terrain.boards[i]
            apex = max(apex, _board_apex(board, rot, xy_d, sd[down], frac_d[down], sole, p1, settings))
    return apex
