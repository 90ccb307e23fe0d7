"""Footholds too near a height jump (not in the paper).

The lateral search (Eq. 18, Algorithm 1) places each foothold where the CoM's lateral motion
needs it and knows nothing of a board's extent, so a foothold may come out near a board's side
(on Table I's 0.7 m board some gaits put one at y = 0.22-0.30 m). The simulator refuses a plan
with a foothold closer to a height jump (a riser, or a board's edge over a drop) than the sole
reaches from its centre (``sim.terrain.check_footholds``, with :func:`nearest_jump`, plus a cell
on a heightfield); :func:`footings` applies the same rule to the plan, so ``python -m planner
check`` names such a foothold before any simulation (and ``--strict`` exits 1 on it). The sole's
reach is the distance from its centre to a corner, hypot(length / 2, width / 2): a circle, since
the foot may turn (0.130 m for the check's default, the biped's 0.24 m x 0.10 m sole; the
simulator measures its own on the MJCF sole, 0.1325 m there, so a foothold 0.130-0.1325 m from a
jump passes here and not there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.plan import Plan
from planner.side import Side
from planner.terrain import Terrain

JUMP_TOLERANCE = 1e-3  # m: a height difference across a board edge above this is a jump
EDGE_PROBE = 1e-6  # m: offset either side of a board edge when looking for a jump
SPACING = 0.025  # m: the "cell" of nearest_jump on exact terrain (edges sampled every 6 mm)


@dataclass(frozen=True)
class Footing:
    """The nearest height jump to one foothold.

    Attributes:
        foothold: index in ``plan.footholds``.
        step: its spec step (``None``: a start or stop stance foot).
        foot: whose foot.
        distance: from the foothold to the nearest jump within the sole's reach, m (inf: none).
        jump: that jump's height, m (0: none).
        at: where on the board edge, (x, y) m (NaN: none).
        ok: no jump within the sole's reach.
    """

    foothold: int
    step: int | None
    foot: Side
    distance: float
    jump: float
    at: tuple[float, float]
    ok: bool


def nearest_jump(
    terrain: Terrain, px: float, py: float, radius: float, cell: float
) -> tuple[float, float, float, float] | None:
    """(distance, jump, x, y) of the closest height jump (a board edge whose two sides differ by
    more than :data:`JUMP_TOLERANCE`) within ``radius`` of (px, py), or ``None``; each edge inside
    the circle is sampled every ``cell`` / 4 (at least 1 mm), m.
    """
    best: tuple[float, float, float, float] | None = None
    spacing = max(cell / 4, 1e-3)
    for b in terrain.boards:
        corners = ((b.x_min, b.y_min), (b.x_max, b.y_min), (b.x_max, b.y_max), (b.x_min, b.y_max))
        for (ax, ay), (bx, by) in zip(corners, corners[1:] + corners[:1], strict=True):
            ex, ey = bx - ax, by - ay
            length = math.hypot(ex, ey)
            if length == 0:
                continue
            ux, uy = ex / length, ey / length
            # chord of the circle on the edge's line, clipped to the segment
            t_c = (px - ax) * ux + (py - ay) * uy
            d_line = abs((px - ax) * uy - (py - ay) * ux)
            if d_line > radius:
                continue
            half = math.sqrt(radius * radius - d_line * d_line)
            t0, t1 = max(t_c - half, 0.0), min(t_c + half, length)
            if t0 > t1:
                continue
            t = np.unique(np.concatenate([np.linspace(t0, t1, int((t1 - t0) / spacing) + 2), [min(max(t_c, t0), t1)]]))
            qx, qy = ax + t * ux, ay + t * uy
            nx, ny = uy, -ux  # outward normal for the counter-clockwise corner order
            h_in = terrain.height(qx - EDGE_PROBE * nx, qy - EDGE_PROBE * ny)
            h_out = terrain.height(qx + EDGE_PROBE * nx, qy + EDGE_PROBE * ny)
            jump = np.abs(h_in - h_out)
            dist = np.hypot(qx - px, qy - py)
            hit = (jump > JUMP_TOLERANCE) & (dist < radius)
            if np.any(hit):
                i = int(np.argmin(np.where(hit, dist, np.inf)))
                if best is None or dist[i] < best[0]:
                    best = (float(dist[i]), float(jump[i]), float(qx[i]), float(qy[i]))
    return best


def footings(plan: Plan, sole_length: float, sole_width: float) -> tuple[Footing, ...]:
    """:class:`Footing` of every foothold of ``plan`` for a ``sole_length`` x ``sole_width`` sole, m."""
    reach = math.hypot(sole_length / 2, sole_width / 2)
    out = []
    for k, f in enumerate(plan.footholds):
        found = nearest_jump(plan.terrain, float(f.position[0]), float(f.position[1]), reach, SPACING)
        if found is None:
            out.append(Footing(k, f.step, f.foot, math.inf, 0.0, (math.nan, math.nan), True))
        else:
            d, jump, qx, qy = found
            out.append(Footing(k, f.step, f.foot, d, jump, (qx, qy), False))
    return tuple(out)


def format_footing(rows: tuple[Footing, ...], sole_length: float, sole_width: float) -> str:
    """The report ``python -m planner check`` prints."""
    reach = math.hypot(sole_length / 2, sole_width / 2)
    bad = [r for r in rows if not r.ok]
    if not bad:
        return f"footing: no height jump within the sole's reach ({reach:.3f} m) of any of {len(rows)} footholds"
    lines = [
        f"footing: {len(bad)} of {len(rows)} footholds have a height jump within the sole's reach ({reach:.3f} m); "
        "the simulator refuses them (the lateral search knows no board's extent)"
    ]
    for r in bad:
        name = "a stance foot" if r.step is None else f"steps[{r.step}]"
        hint = "" if r.step is None else f"; give steps[{r.step}].y or x, or narrow lateral.step_width_max"
        lines.append(
            f"  foothold {r.foothold} ({name}, {r.foot.value} foot): a {r.jump:.3f} m jump at "
            f"({r.at[0]:.3f}, {r.at[1]:.3f}) m, {r.distance:.3f} m away{hint}"
        )
    return "\n".join(lines)


__all__ = ["EDGE_PROBE", "JUMP_TOLERANCE", "Footing", "footings", "format_footing", "nearest_jump"]
