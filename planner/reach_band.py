"""The ``reach.surface_fit = "band"`` fit of the ``"reach"`` CoM surface: the highest smooth
surface inside the band of CoM heights both legs allow (not in the paper).

The vertices are :class:`planner.reach_surface.ReachSurface`'s base vertices (the rest points
and every step's apex x, their heights capped as there) with :data:`SUBDIVISIONS` - 1 more
evenly between each pair (:class:`BandSurface`); only the heights are chosen here. Each pass:

1. **The band.** At every :data:`STRIDE`-th sample of the last plan, each foot allows CoM heights
   z + delta (the CoM moved vertically, its x and y kept) for which its leg keeps ``margin`` of
   slack and, for a foot on the ground, its ankle stays ``ankle_margin`` inside both limits at
   some pitch the foot's roll may take there (0 where it is flat; up to the cap times the roll's
   own profile where it rolls, :mod:`planner.rolling`: the roll's peak may still grow); a
   swinging foot's leg must reach the planned sole (from above) and fold no further than
   ``knee_flexion - knee_margin`` (from below: a foot passing close under its hip, over a
   riser, needs the hip high enough; :func:`planner.reach.fold_length`); its ankle is free.
   The band is the intersection over both feet: [lo_i, hi_i]. Over a foot's
   pitches it is taken as [least lo, greatest hi] (an approximation: a height between two
   pitches' intervals would need a pitch between them, which the 7 tried may not show).
2. **The fit.** A linear programme (SciPy's HiGHS) over the vertex heights v (the surface, its
   corner blends included, is linear in them: :func:`surface_basis`; w_j is vertex j's share of
   the surface's length):

   maximise  sum_j w_j v_j - LAMBDA sum_j |kink_j| - PENALTY sum_i (s_i + u_i)
   subject to  lo_i - s_i <= z(x_i; v) <= hi_i + u_i,  s, u >= 0,
               ref_j + least_height <= v_j <= ref_j + nominal_height (apexes capped as in
               :class:`~planner.reach_surface.ReachSurface`),

   where kink_j is the change of slope at vertex j. The surface is as high as the band allows,
   bent only where the band makes it, and where the band is empty (no height works for both
   legs) it takes the least violation; the plan's ``reach`` report then names the step.

Planning and fitting alternate (at most :data:`MAX_PASSES`); the CoM's timing moves with the
surface, so the pass whose plan has the fewest steps out of reach (then the least total
shortfall) is kept.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linprog
from scipy.sparse import coo_matrix, csr_matrix, hstack, identity, vstack

from planner.errors import PlanError
from planner.plan import ContactMode, FootTrajectory, Trajectory
from planner.reach import ankles, fold_length, hip_pair, leg, reach_length, rolled
from planner.reach_surface import ReachSurface
from planner.rolling import Roll, rise_candidates
from planner.rotations import matrices_from_quats
from planner.side import Side
from planner.spec import ReachSpec
from planner.surface import CoMSurface

FloatArray = NDArray[np.float64]

MAX_PASSES = 6  # planning passes of the band fit
STRIDE = 20  # samples between the band's samples (20 ms at the default 1 ms)
LOWEST = -0.45  # m, the lowest CoM height shift considered (below it the band is open)
BISECT_STEPS = 12  # halvings of each band edge (0.2 mm on the 0.45 m+ interval)
BAND_MARGIN = 0.002  # m kept inside both band edges (the corner blends, the timing's shift)
PITCHES = 7  # pitches tried per sample between flat and the roll's largest
LAMBDA = 0.05  # m of height given up per unit of slope change
PENALTY = 1000.0  # per m of band violation
CONVERGED = 0.001  # m: a pass moving no vertex by more than this ends the fit
_ROUND_OFF = 1e-15  # basis entries below this are the blend's round-off, dropped
SUBDIVISIONS = 2  # segments per step between base vertices (more follow the band closer but
# bend the surface within a step, and the halves' unequal timing then grows Eq. 18's apex offsets
# until the step width leaves its range: 3 on inclined seed 0)


class FitError(PlanError):
    """The band fit's linear programme did not solve (the planner keeps its best pass)."""


def bands(tr: Trajectory, rolls: list[Roll], r: ReachSpec, stride: int = STRIDE) -> tuple[FloatArray, ...]:
    """(x, lo, hi) of the band (module docstring) at every ``stride``-th sample: the CoM x, m, and
    the least and greatest CoM heights, m (-inf / +inf where nothing bounds them; lo > hi where
    no height works).
    """
    idx = np.arange(0, len(tr.t), stride)
    t = tr.t[idx]
    com = tr.com[idx]
    lo = np.full(len(idx), -np.inf)
    hi = np.full(len(idx), np.inf)
    target = reach_length(r) - r.margin
    soles = {s: (np.asarray(tr.feet[s].position)[idx], matrices_from_quats(tr.feet[s].quat[idx])) for s in Side}
    pair = hip_pair(com, r, soles)
    for side in Side:
        foot = tr.feet[side]
        mode = np.asarray(foot.mode)[idx]
        pos, rot = soles[side]
        hip = pair[side]
        swing = mode == ContactMode.SWING
        # a swinging leg: closed form, hip z <= ankle z + sqrt(target^2 - horizontal^2)
        if np.any(swing):
            v = hip[swing] - ankles(pos[swing], rot[swing], r)
            room = target**2 - v[:, 0] ** 2 - v[:, 1] ** 2
            top = np.where(room >= 0.0, -v[:, 2] + np.sqrt(np.maximum(room, 0.0)), -np.inf)
            hi[swing] = np.minimum(hi[swing], com[swing, 2] + top)
            # and from below: hip z >= ankle z + sqrt(F^2 - horizontal^2), the knee folding no
            # further than knee_flexion - knee_margin (reach.fold_length)
            fold = fold_length(r)
            room = fold**2 - v[:, 0] ** 2 - v[:, 1] ** 2
            low = np.where(room > 0.0, np.sqrt(np.maximum(room, 0.0)) - v[:, 2], -np.inf)
            lo[swing] = np.maximum(lo[swing], com[swing, 2] + low)
        ground = np.flatnonzero(~swing)
        if len(ground) == 0:
            continue
        lo_g, hi_g = _ground_band(t[ground], hip[ground], foot, idx[ground], side, rolls, r)
        lo[ground] = np.maximum(lo[ground], com[ground, 2] + lo_g)
        hi[ground] = np.minimum(hi[ground], com[ground, 2] + hi_g)
    return com[:, 0].copy(), lo + BAND_MARGIN, hi - BAND_MARGIN


def _ground_band(
    t: FloatArray,
    hip: FloatArray,
    foot: FootTrajectory,
    idx: NDArray[np.intp],
    side: Side,
    rolls: list[Roll],
    r: ReachSpec,
) -> tuple[FloatArray, FloatArray]:
    """(least, greatest) CoM shift at samples where ``foot`` is on the ground (module docstring)."""
    n = len(t)
    pitch_now = np.asarray(foot.pitch)[idx]
    mode = np.asarray(foot.mode)[idx]
    # the flat sole under the rolled one: roll the planned pose back about its edge
    edge = np.where(mode == ContactMode.HEEL, -r.heel, r.toe)
    rot_now = matrices_from_quats(np.asarray(foot.quat)[idx])
    pos_now = np.asarray(foot.position)[idx]
    pos_flat, rot_flat = _unroll(pos_now, rot_now, edge, pitch_now)
    # the largest pitch the foot's roll may take at each sample: its cap times the roll's shape
    allow = np.zeros(n)
    for roll in (x for x in rolls if x.foot is side and x.kind in ("toe_off", "strike")):
        on = (t >= roll.t_start) & (t <= roll.t_end)
        if not np.any(on) or roll.pitch == 0.0:
            continue
        cap = r.toe_off_max if roll.kind == "toe_off" else r.strike_max
        fastest = roll
        if roll.t_hold is not None:  # a toe rocker's toe-off may rise as fast as MIN_RISE
            fastest = replace(roll, t_peak=float(rise_candidates(roll)[-1]))
        shape = np.abs(fastest.profile(t[on])[0] / roll.pitch)
        allow[on] = np.maximum(allow[on], cap * shape)
    sign = np.where(mode == ContactMode.HEEL, -1.0, 1.0)
    k = PITCHES
    frac = np.linspace(0.0, 1.0, k)
    pitch = (sign * allow)[:, None] * frac[None, :]  # (n, k)
    pos_g, rot_g = rolled(
        np.repeat(pos_flat, k, axis=0), np.repeat(rot_flat, k, axis=0), np.repeat(edge, k), pitch.ravel()
    )
    ank = ankles(pos_g, rot_g, r)
    hip_g = np.repeat(hip, k, axis=0)
    v = hip_g - ank
    target = reach_length(r) - r.margin
    room = target**2 - v[:, 0] ** 2 - v[:, 1] ** 2
    top = np.where(room >= 0.0, -v[:, 2] + np.sqrt(np.maximum(room, 0.0)), -np.inf)  # slack >= margin
    floor = np.full(len(v), LOWEST)
    reachable = np.isfinite(top) & (top > floor)
    top = np.where(reachable, top, 0.0)

    def dorsi(delta: FloatArray) -> FloatArray:
        h = hip_g.copy()
        h[:, 2] += delta
        return leg(h, ank, rot_g, r)[1]

    d_max = r.dorsiflexion - r.ankle_margin
    p_max = r.plantarflexion - r.ankle_margin
    at_top, at_floor = dorsi(top), dorsi(floor)
    # the dorsiflexion falls as the hip rises (the knee straightens): a lower bound where it
    # meets d_max; none if even the lowest height is within it, no height if the highest is not
    lo = np.where(at_floor <= d_max, -np.inf, np.inf)
    search = reachable & (at_floor > d_max) & (at_top <= d_max)
    lo = np.where(search, _bisect(dorsi, floor, top, search, lambda q: q <= d_max, True), lo)
    # a straight leg leaning back plantarflexes past -p_max: an upper bound below the reach's
    hi = top.copy()
    cut = reachable & (at_top < -p_max)
    hi = np.where(cut & (at_floor < -p_max), -np.inf, hi)
    search = cut & (at_floor >= -p_max)
    hi = np.where(search, _bisect(dorsi, floor, top, search, lambda q: q >= -p_max, False), hi)
    ok = reachable & (lo <= hi)
    lo = np.where(ok, lo, np.inf).reshape(n, k)
    hi = np.where(ok, hi, -np.inf).reshape(n, k)
    return lo.min(axis=1), hi.max(axis=1)


def _bisect(
    f: Callable[[FloatArray], FloatArray],
    a: FloatArray,
    b: FloatArray,
    sel: NDArray[np.bool_],
    ok: Callable[[FloatArray], NDArray[np.bool_]],
    ok_above: bool,
) -> FloatArray:
    """Per element where ``sel``: the edge between a and b of the condition ``ok(f(delta))``,
    monotone in delta (true above the edge if ``ok_above``, else below it), to
    :data:`BISECT_STEPS` halvings; the returned value is on the condition's true side.
    """
    lo, hi = a.copy(), b.copy()
    for _ in range(BISECT_STEPS):
        mid = 0.5 * (lo + hi)
        good = ok(f(mid))
        upper = good if ok_above else ~good  # the edge lies below mid
        hi = np.where(sel & upper, mid, hi)
        lo = np.where(sel & ~upper, mid, lo)
    return hi if ok_above else lo


def _unroll(pos: FloatArray, rot: FloatArray, edge: FloatArray, pitch: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The flat sole (position, rotation) a sole rolled by ``pitch`` about ``edge`` came from
    (:func:`planner.reach.rolled` inverted).
    """
    c, s = np.cos(pitch), np.sin(pitch)
    ry = np.zeros((len(pitch), 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = c, s, 1.0, -s, c
    rot_flat = rot @ np.transpose(ry, (0, 2, 1))
    offset = np.column_stack([edge * (1.0 - c), np.zeros_like(pitch), edge * s])
    return pos - np.einsum("nij,nj->ni", rot_flat, offset), rot_flat


def surface_basis(vx: FloatArray, blend: float, x: FloatArray) -> csr_matrix:
    """B with z(x_i) = (B v)_i for the surface through vertices (vx, v) with corners blended by
    ``blend`` (:meth:`planner.surface.CoMSurface.build` is linear in the heights for fixed x and
    blend: each blend parabola meets its two lines in value and slope).
    """
    cols = []
    for j in range(len(vx)):
        e = np.zeros(len(vx))
        e[j] = 1.0
        cols.append(CoMSurface.build(list(zip(vx.tolist(), e.tolist(), strict=True)), blend).z(x))
    dense = np.column_stack(cols)
    dense[np.abs(dense) < _ROUND_OFF] = 0.0
    return csr_matrix(dense)


def fit_heights(
    vx: FloatArray,
    floor: FloatArray,
    ceiling: FloatArray,
    x: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    blend: float,
) -> FloatArray:
    """Vertex heights (module docstring's linear programme) for vertices at ``vx`` (ascending)
    between ``floor`` and ``ceiling``, corners blended by ``blend``, and the band (x, lo, hi).
    """
    n = len(vx)
    inside = (x >= vx[0]) & (x <= vx[-1])
    x, lo, hi = x[inside], lo[inside], hi[inside]
    interp = surface_basis(vx, blend, x)
    has_lo, has_hi = np.isfinite(lo), np.isfinite(hi)
    # kinks: slope change at each inner vertex, |kink_j| <= k_j
    h = np.diff(vx)
    kr, kc, kv = [], [], []
    for j in range(1, n - 1):
        kr += [j - 1] * 3
        kc += [j - 1, j, j + 1]
        kv += [1.0 / h[j - 1], -1.0 / h[j - 1] - 1.0 / h[j], 1.0 / h[j]]
    kink = coo_matrix((kv, (kr, kc)), shape=(n - 2, n)).tocsr()
    n_lo, n_hi, n_k = int(has_lo.sum()), int(has_hi.sum()), n - 2
    # variables: v (n), s (n_lo), u (n_hi), k (n_k)
    z = lambda a, b: coo_matrix((a, b))  # noqa: E731
    a_lo = hstack([-interp[has_lo], -identity(n_lo), z(n_lo, n_hi), z(n_lo, n_k)])
    a_hi = hstack([interp[has_hi], z(n_hi, n_lo), -identity(n_hi), z(n_hi, n_k)])
    a_k1 = hstack([kink, z(n_k, n_lo), z(n_k, n_hi), -identity(n_k)])
    a_k2 = hstack([-kink, z(n_k, n_lo), z(n_k, n_hi), -identity(n_k)])
    a_ub = vstack([a_lo, a_hi, a_k1, a_k2]).tocsc()
    b_ub = np.concatenate([-lo[has_lo], hi[has_hi], np.zeros(2 * n_k)])
    weight = np.zeros(n)  # each vertex's share of the surface's length
    weight[:-1] += h / 2
    weight[1:] += h / 2
    weight /= weight.mean()
    c = np.concatenate([-weight, np.full(n_lo + n_hi, PENALTY), np.full(n_k, LAMBDA)])
    bounds = [(float(a), float(b)) for a, b in zip(floor, ceiling, strict=True)] + [(0.0, None)] * (n_lo + n_hi + n_k)
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0 or res.x is None:
        raise FitError(f"the band fit's linear programme failed: {res.message}")
    return np.asarray(res.x[:n], dtype=float)


@dataclass
class BandSurface:
    """The band fit's vertices: :class:`~planner.reach_surface.ReachSurface`'s base vertices with
    :data:`SUBDIVISIONS` - 1 more evenly between each pair, their floors and ceilings (the base
    ones' interpolated), and their heights (the ceilings at first).

    Attributes:
        x: vertex x, ascending, m.
        floor: least height, m.
        ceiling: greatest height, m.
        v: heights, m.
        blend: corner blend width (narrowed to the shortest segment), m.
    """

    x: FloatArray
    floor: FloatArray
    ceiling: FloatArray
    v: FloatArray
    blend: float

    @classmethod
    def from_skeleton(cls, base: ReachSurface) -> BandSurface:
        """Subdivide ``base``'s base vertices (module docstring)."""
        bx = np.array(base.xs)
        xs = [bx[0]]
        for a, b in itertools.pairwise(bx):
            xs.extend(np.linspace(a, b, SUBDIVISIONS + 1)[1:].tolist())
        x = np.array(xs)
        ref = np.interp(x, bx, np.array(base.ref))
        ceiling = np.interp(x, bx, np.array(base.top))
        floor = ref + base.least
        ceiling = np.maximum(ceiling, floor)
        blend = min(base.blend, float(np.min(np.diff(x))))
        return cls(x, floor, ceiling, ceiling.copy(), blend)

    def surface(self) -> CoMSurface:
        """The CoM surface through the vertices."""
        return CoMSurface.build(list(zip(self.x.tolist(), self.v.tolist(), strict=True)), self.blend)


def shortfall(legs: dict[Side, tuple[FloatArray, FloatArray, FloatArray]], r: ReachSpec) -> float:
    """How far a plan is outside the legs' reach and the ankles' limits, summed over its samples
    (m of slack and rad of ankle, both counted as numbers): the band fit's tie-break. ``legs`` is
    :func:`planner.reach.sample_legs` of the plan, as the planner keeps it.
    """
    total = 0.0
    for slack, dorsi, _ in legs.values():
        total += float(np.sum(np.maximum(r.margin - np.nan_to_num(slack, nan=math.inf), 0.0)))
        d = np.nan_to_num(dorsi, nan=0.0)
        total += float(np.sum(np.maximum(d - (r.dorsiflexion - r.ankle_margin), 0.0)))
        total += float(np.sum(np.maximum(-d - (r.plantarflexion - r.ankle_margin), 0.0)))
    return total


__all__ = ["CONVERGED", "MAX_PASSES", "BandSurface", "FitError", "bands", "fit_heights", "shortfall", "surface_basis"]
