"""The point-mass ZMP of a planned CoM motion and its margin inside a support polygon (not in the
paper; used to time rolls so that the plan stays dynamically consistent, :mod:`planner.rolling`).

For a point mass at the CoM c with acceleration a over contacts at height z_0, moment balance
about the ZMP p (Eqs. 1-6 with the CoP taken at z_0) gives

    p_xy = c_xy - (c_z - z_0) a_xy / (g + a_z).

A plan is consistent at a sample when p lies inside the convex hull of the contact points then
(a flat sole's four corners, a rolling sole's two edge corners). On footholds at different
heights z_0 is taken as their corners' mean (an approximation: the exact ZMP of a non-planar
support is not a point).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def zmp(com: FloatArray, acceleration: FloatArray, ground: FloatArray, gravity: float) -> FloatArray:
    """The ZMP (N, 2) of CoM positions and accelerations (N, 3) over contacts at heights ``ground``
    (N,), m (module docstring).
    """
    com = np.asarray(com, dtype=float)
    acc = np.asarray(acceleration, dtype=float)
    lever = (com[:, 2] - np.asarray(ground, dtype=float)) / (gravity + acc[:, 2])
    return com[:, :2] - lever[:, None] * acc[:, :2]


def hull_margin(point: FloatArray, corners: FloatArray) -> float:
    """Signed distance of ``point`` (2,) inside the convex hull of ``corners`` (M, 2), m: > 0
    inside, < 0 outside (for fewer than 3 corners, or collinear ones, minus the distance to their
    segment).
    """
    hull = _monotone_chain(np.asarray(corners, dtype=float))
    if len(hull) < 3:  # noqa: PLR2004
        a, b = hull[0], hull[-1]
        u = b - a
        s = 0.0 if not np.any(u) else float(np.clip(np.dot(point - a, u) / np.dot(u, u), 0.0, 1.0))
        return -float(np.linalg.norm(point - (a + s * u)))
    inside = np.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        edge = b - a
        normal = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)  # outward for a ccw hull
        inside = min(inside, -float(np.dot(point - a, normal)))
    return inside


def _monotone_chain(pts: FloatArray) -> FloatArray:
    """The convex hull (counter-clockwise, no repeated or collinear points) of 2-D points."""
    order = np.lexsort((pts[:, 1], pts[:, 0]))
    p = [tuple(x) for x in pts[order]]
    unique = [q for i, q in enumerate(p) if i == 0 or q != p[i - 1]]
    if len(unique) < 3:  # noqa: PLR2004
        return np.array(unique)

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    for q in unique:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 1e-15:  # noqa: PLR2004
            lower.pop()
        lower.append(q)
    upper: list[tuple[float, ...]] = []
    for q in reversed(unique):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 1e-15:  # noqa: PLR2004
            upper.pop()
        upper.append(q)
    return np.array(lower[:-1] + upper[:-1])


__all__ = ["hull_margin", "zmp"]
