"""The ``com_surface = "reach"`` CoM surface: the paper's piecewise-linear surface (Eq. 7), with
its vertices chosen from the footholds and the legs' reach instead of a fixed height.

Vertices (the skeleton; corners are blended by ``surface_blend`` as for any surface):

* the *base* vertices of the default surface (:func:`planner.pipeline.build_surface`): the start
  and stop rest points and every step's apex x_k, at ``nominal_height`` above the footholds
  (``reach.nominal_height``, default ``com_height``), each apex capped where the stance leg, its
  hip straight above, could not reach: h <= ankle_height + com_above_hip + sqrt((L - margin)^2 -
  ankle_x^2) (:func:`planner.reach.reach_length`);
* a *mid* vertex halfway between consecutive base vertices, on the line between them, where they
  are at least two ``surface_blend`` apart (a segment without one is lowered at both ends; the
  blend is narrowed to the shortest segment where one is shorter than it).

The planner then runs on the surface, and wherever a foot, in contact or swinging (toe-off and strikes
counted, :mod:`planner.rolling`) has less slack than ``margin`` the surface is lowered locally
by the vertical drop that restores it, dz = v_z - sqrt((L - margin)^2 - v_x^2 - v_y^2) (v the
hip-ankle vector): by the mid vertex of the segment when the sample lies in the middle half of
it (the double supports, where the legs are spread), else by the nearer base vertex, each time
by 1.1 dz + 1 mm, never below ``least_height``. Planning and lowering alternate until no sample
is short (at most :data:`MAX_PASSES` passes); the surface stays as high as that allows, and it
is the default surface exactly where nothing is short except for the (collinear) mid vertices.
The surface is a PIPM surface like any other, so the phase curves, transitions and the lateral
search run on it unchanged; the plan's ``reach`` report says what the last pass left short.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.reach import reach_length, sample_legs
from planner.spec import GaitSpec, ReachSpec
from planner.surface import CoMSurface
from planner.terrain import Terrain, stance_foot_x

FloatArray = NDArray[np.float64]

MAX_PASSES = 8  # planning passes of the reach surface
_GAIN = 1.1  # over-correction of each lowering (the drop is linear in the vertex only near it)
_EXTRA = 0.001  # m added to each lowering
_SHORT = 1e-6  # m of slack below the margin that counts as short


@dataclass
class ReachSurface:
    """The vertices of a reach surface being fitted (module docstring).

    Attributes:
        xs: base vertex x, ascending, m.
        ref: the footholds' height under each base vertex, m.
        z: base vertex heights, m.
        drop: per segment, how far its mid vertex lies below the line of its base vertices, m.
        least: the least CoM height above the footholds, m.
        blend: corner blend width, m.
        top: the first pass's base vertex heights (the highest the band fit may take), m.
    """

    xs: list[float]
    ref: list[float]
    z: list[float]
    drop: list[float]
    least: float
    blend: float
    top: list[float]

    @classmethod
    def initial(cls, spec: GaitSpec, terrain: Terrain) -> ReachSurface:
        """The first pass's vertices (module docstring)."""
        r = spec.reach
        assert r is not None
        h = spec.com_height if r.nominal_height is None else r.nominal_height
        apex = r.ankle_height + r.com_above_hip + math.sqrt(max((reach_length(r) - r.margin) ** 2 - r.ankle_x**2, 0.0))
        xs_steps = [s.x for s in spec.steps]
        start_x, stop_x = stance_foot_x(spec)
        z_at = [terrain.height_at(x, 0.0) for x in xs_steps]
        xs = [(start_x + xs_steps[0]) / 2, *xs_steps, (xs_steps[-1] + stop_x) / 2]
        ref = [
            (terrain.height_at(start_x, 0.0) + z_at[0]) / 2,
            *z_at,
            (z_at[-1] + terrain.height_at(stop_x, 0.0)) / 2,
        ]
        heights = [h] + [min(h, apex)] * len(xs_steps) + [h]
        z = [a + b for a, b in zip(ref, heights, strict=True)]
        return cls(xs, ref, z, [0.0] * (len(xs) - 1), max(r.least_height, 0.0), spec.surface_blend, list(z))

    def has_mid(self, i: int) -> bool:
        """Whether segment i has a mid vertex (it is at least two blends long)."""
        return self.xs[i + 1] - self.xs[i] >= 2.0 * self.blend

    def vertices(self) -> list[tuple[float, float]]:
        """The skeleton: base and mid vertices, ascending in x."""
        out: list[tuple[float, float]] = []
        for i, (x, z) in enumerate(zip(self.xs, self.z, strict=True)):
            out.append((x, z))
            if i < len(self.xs) - 1 and self.has_mid(i):
                xm = 0.5 * (x + self.xs[i + 1])
                out.append((xm, 0.5 * (z + self.z[i + 1]) - self.drop[i]))
        return out

    def blend_width(self) -> float:
        """The corner blend: ``blend``, narrowed to the shortest segment."""
        v = self.vertices()
        return min(self.blend, *(b[0] - a[0] for a, b in itertools.pairwise(v)))

    def surface(self) -> CoMSurface:
        """The surface of the current vertices; the blend is narrowed to the shortest segment."""
        return CoMSurface.build(self.vertices(), self.blend_width())

    def lower(self, x: FloatArray, dz: FloatArray) -> bool:
        """Lower the vertices for drops ``dz`` needed at CoM x (module docstring); False when the
        least height stopped every change.
        """
        xs = np.array(self.xs)
        seg = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
        lo, hi = xs[seg], xs[seg + 1]
        u = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
        w_mid = 1.0 - np.abs(2.0 * u - 1.0)
        base = np.where(u < 0.5, seg, seg + 1)  # noqa: PLR2004
        need_mid: dict[int, float] = {}
        need_base: dict[int, float] = {}
        for s, b, w, d in zip(seg.tolist(), base.tolist(), w_mid.tolist(), dz.tolist(), strict=True):
            if w >= 0.5 and self.has_mid(s):  # noqa: PLR2004
                need_mid[s] = max(need_mid.get(s, 0.0), d / w)
            elif not self.has_mid(s):
                for j in (s, s + 1):  # no mid vertex: lower both ends (the drop is linear between them)
                    need_base[j] = max(need_base.get(j, 0.0), d)
            else:
                need_base[b] = max(need_base.get(b, 0.0), d / (1.0 - w))
        changed = False
        for b, d in need_base.items():
            floor = self.ref[b] + self.least
            new = max(self.z[b] - (_GAIN * d + _EXTRA), floor)
            changed |= new < self.z[b]
            self.z[b] = new
        for s, d in need_mid.items():
            line = 0.5 * (self.z[s] + self.z[s + 1])
            floor = 0.5 * (self.ref[s] + self.ref[s + 1]) + self.least
            new = min(self.drop[s] + _GAIN * d + _EXTRA, max(line - floor, 0.0))
            changed |= new > self.drop[s]
            self.drop[s] = new
        return changed


def shortfalls(tr_com_x: FloatArray, legs: dict, r: ReachSpec) -> tuple[FloatArray, FloatArray]:
    """(CoM x, vertical drop needed) at every sample where a foot is short of reach."""
    target = reach_length(r) - r.margin
    xs, drops = [], []
    for slack, _, v in legs.values():
        short = np.nan_to_num(slack, nan=np.inf) < r.margin - _SHORT
        if not np.any(short):
            continue
        vv = v[short]
        horizontal = vv[:, 0] ** 2 + vv[:, 1] ** 2
        drop = vv[:, 2] - np.sqrt(np.maximum(target**2 - horizontal, 0.0))
        xs.append(tr_com_x[short])
        drops.append(np.maximum(drop, 0.0))
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(drops)


__all__ = ["MAX_PASSES", "ReachSurface", "sample_legs", "shortfalls"]
