"""The planner's terrain function as MuJoCo geometry: exact solids, or a heightfield.

:func:`solids` (the default of :func:`sim.scene.build_scene`) builds one convex prism per board,
its top the board's plane and its sides vertical, and flat prisms of ground over the rest of the
extent: planes are exact (to the float32 of MuJoCo's mesh vertices) and risers are vertical steps.
:func:`rasterize` builds a heightfield, which is what terrain noise unknown to the planner needs;
on planar boards its triangle edges give a sole sphere resting near one a second contact with a
tilted normal (see :mod:`sim.scene`), so it is not used without noise. The rest of this docstring
is about the heightfield.

The grid's vertices lie on multiples of the cell size in world x and y, and each vertex holds the
planner's :meth:`planner.terrain.Terrain.height` there. MuJoCo interpolates linearly over two
triangles per cell, so a planar board is reproduced exactly (to float32 rounding) wherever all
three vertices of a triangle lie on it; a height jump between boards (a riser) becomes a one-cell
ramp, which :func:`check_footholds` keeps away from the feet.

MuJoCo facts encoded here (``doc/XMLreference.rst``, asset/hfield, and the project notes):

- ``size = (radius_x, radius_y, elevation_z, base_z)``; columns span x, rows span y.
- MjSpec ``userdata`` and ``m.hfield_data`` put row 0 at -y (the XML ``elevation`` attribute is
  top-first; it is not used here).
- The compiler min-max normalises the data to [0, 1]. We pass data already normalised
  (minimum 0, maximum 1) with ``elevation_z = max - min`` and put the geom at z = min, so
  absolute heights (negative ones too) survive; a constant terrain gets all-zero data and a
  nominal ``elevation_z``.
- ``base_z`` is a box under the minimum: the heightfield is a union of prisms, not a half space.

Default cell size, chosen by measurement (``python -m sim cells``): a free rigid sole of 35 kg
(half the biped; its four corner spheres of 0.0125 m radius on the 0.24 m x 0.10 m rectangle and
its contact parameters, :mod:`sim.probe`) dropped from 2 cm onto the first step's foothold of every
preset (default parameters, flat and tilted by 10 deg) and settled for 1.5 s; mujoco 4.0.1, the
biped's elliptic cones, impratio 10, solref 0.004. Settle error: the sole's height above the
planner's surface along its normal at the end, worst over the presets (negative: the rest
penetration); contacts: the most seen at once for the sole (MuJoCo keeps 50 per geom pair).

========  ==================  ============  ===========  ===============
cell [m]  settle error [mm]   max contacts  creep [um/s]  mj_step [us]
========  ==================  ============  ===========  ===============
0.010     -0.0011             4             4.5           21.3
0.020     -0.0011             4             4.5           13.9
0.025     -0.0011             4             4.5           12.5
0.050     -0.0011             4             4.5           9.7
0.100     -0.0011             4             4.5           8.8
========  ==================  ============  ===========  ===============

Sphere feet never approach the contact cap (box feet do below 2 cm), so every size settles within
5 um and accuracy on the boards is float32 rounding (mj_ray within 0.03 um of the planner's height
on every preset, more than a cell from board edges). The choice is made by the risers, which are
one-cell ramps that footholds must keep half a sole plus a cell away from: 0.025 m keeps the
ramps short (a 0.2 m riser becomes an 83 deg ramp), puts the presets' board edges (multiples of
0.025 m) on grid lines, costs about 12.5 us per step, and keeps the 25-step ``inclined`` grid at
161 x 737 vertices. Finer cells cost step time (21 us at 1 cm).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from planner.footing import nearest_jump
from sim.errors import RiserTooClose, TerrainError, describe

if TYPE_CHECKING:
    from planner.plan import Plan
    from planner.terrain import Terrain

FloatArray = NDArray[np.float64]

DEFAULT_CELL = 0.025  # [m] grid spacing; see the module docstring for the measurement
DEFAULT_MARGIN = 1.0  # [m] of terrain beyond the boards (and the footholds) on every side
DEFAULT_BASE = 0.2  # [m] depth of the box MuJoCo adds under the lowest point
FLAT_ELEVATION = 1e-3  # [m] nominal elevation_z of a constant terrain (MuJoCo needs > 0)
MIN_CELL = 1e-3  # [m] finer grids are refused (and would blow the contact cap for any foot)
MAX_VERTICES = 20_000_000  # largest grid accepted (160 MB of float64)
_SNAP = 1e-9  # [m] vertices this close to a board edge count as on it (grid coordinates are k * cell)


@dataclass(frozen=True)
class HeightNoise:
    """Seeded, spatially correlated height noise the planner does not know about.

    Attributes:
        amplitude_m: standard deviation of the added heights, in [m] (>= 0).
        correlation_m: standard deviation of the Gaussian smoothing kernel applied to white noise,
            in [m] (>= 0; below half a cell the noise is white per vertex).
    """

    amplitude_m: float
    correlation_m: float

    def __post_init__(self) -> None:
        for name in ("amplitude_m", "correlation_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise TerrainError(describe(f"HeightNoise.{name}", v, "a finite number >= 0 m"))

    def sample(self, shape: tuple[int, int], cell: float, rng: np.random.Generator) -> FloatArray:
        """A noise field on a grid of ``shape`` with spacing ``cell`` [m], drawn from ``rng``."""
        white = rng.standard_normal(shape)
        sigma = self.correlation_m / cell
        field = gaussian_filter(white, sigma=sigma, mode="reflect") if sigma >= 0.5 else white  # noqa: PLR2004
        std = float(field.std())
        return field * (self.amplitude_m / std) if std > 0 else np.zeros(shape)


@dataclass(frozen=True)
class Heightfield:
    """A terrain rasterised for MuJoCo.

    Vertex ``(i, j)`` sits at ``x = x_min + j * cell``, ``y = y_min + i * cell``; row 0 is at
    ``y_min`` (-y), which is MuJoCo's row order for MjSpec ``userdata`` and ``m.hfield_data``.

    Attributes:
        heights: (nrow, ncol) absolute heights in [m], noise included; read-only.
        cell: grid spacing, in [m].
        x_min, x_max, y_min, y_max: extent of the grid, in [m].
        base: depth of MuJoCo's base box under the lowest point, in [m].
        size: MuJoCo's ``(radius_x, radius_y, elevation_z, base_z)``, in [m].
        userdata: (nrow * ncol,) float32 heights normalised to [0, 1], row-major, row 0 = -y.
        noise: the noise added, or ``None``.
    """

    heights: FloatArray
    cell: float
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    base: float
    size: tuple[float, float, float, float]
    userdata: NDArray[np.float32]
    noise: HeightNoise | None = None

    @property
    def nrow(self) -> int:
        """Number of rows (along y)."""
        return int(self.heights.shape[0])

    @property
    def ncol(self) -> int:
        """Number of columns (along x)."""
        return int(self.heights.shape[1])

    @property
    def z_min(self) -> float:
        """Lowest height, in [m]: the z of the geom that carries the heightfield."""
        return float(self.heights.min())

    @property
    def geom_pos(self) -> tuple[float, float, float]:
        """Position of the hfield geom (grid centre, lowest height), in [m]."""
        return ((self.x_min + self.x_max) / 2, (self.y_min + self.y_max) / 2, self.z_min)

    def vertex_xy(self) -> tuple[FloatArray, FloatArray]:
        """The vertex coordinates: x of every column (ncol,) and y of every row (nrow,), in [m]."""
        x = np.asarray(self.x_min + self.cell * np.arange(self.ncol), dtype=np.float64)
        y = np.asarray(self.y_min + self.cell * np.arange(self.nrow), dtype=np.float64)
        return x, y

    def contains(self, x: float, y: float) -> bool:
        """Whether (x, y) [m] lies on the grid."""
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


def rasterize(
    terrain: Terrain,
    cell: float = DEFAULT_CELL,
    margin: float = DEFAULT_MARGIN,
    noise: HeightNoise | None = None,
    rng: np.random.Generator | None = None,
    *,
    bounds: tuple[float, float, float, float] | None = None,
    base: float = DEFAULT_BASE,
) -> Heightfield:
    """Sample ``terrain.height`` on a grid aligned with multiples of ``cell``.

    Args:
        terrain: the planner's terrain function.
        cell: grid spacing, in [m].
        margin: terrain added beyond ``bounds`` on every side, in [m].
        noise: optional height noise added to every vertex (needs ``rng``).
        rng: the generator the noise is drawn from.
        bounds: (x_min, x_max, y_min, y_max) to cover, in [m]; default ``terrain.bounds()``.
            Pass the union with the footholds when some lie on the ground outside every board.
        base: depth of the box under the lowest point, in [m].

    Returns:
        The heightfield, ready for :func:`sim.scene.build_scene`.

    Raises:
        TerrainError: for a non-positive or non-finite cell, margin or base, noise without a
            generator, bad bounds or a grid larger than ``MAX_VERTICES``.
    """
    _check_length("cell", cell, MIN_CELL, "finer grids multiply contacts and cost")
    _check_length("margin", margin, 0.0)
    _check_length("base", base, MIN_CELL, "MuJoCo needs a base box under the heightfield")
    if noise is not None and rng is None:
        raise TerrainError(
            describe(
                "rasterize rng", None, "a numpy Generator when noise is given", "pass rng=np.random.default_rng(seed)"
            )
        )
    bx0, bx1, by0, by1 = terrain.bounds() if bounds is None else bounds
    if not all(math.isfinite(v) for v in (bx0, bx1, by0, by1)) or bx1 < bx0 or by1 < by0:
        raise TerrainError(
            describe("rasterize bounds", (bx0, bx1, by0, by1), "finite (x_min <= x_max, y_min <= y_max)")
        )
    # vertex indices on the world grid k * cell; at least 2 x 2 (MuJoCo's minimum)
    i0, i1 = math.floor((bx0 - margin) / cell + 1e-9), math.ceil((bx1 + margin) / cell - 1e-9)
    j0, j1 = math.floor((by0 - margin) / cell + 1e-9), math.ceil((by1 + margin) / cell - 1e-9)
    ncol, nrow = max(i1 - i0, 1) + 1, max(j1 - j0, 1) + 1
    if nrow * ncol > MAX_VERTICES:
        raise TerrainError(
            describe(
                "heightfield size",
                f"{nrow} x {ncol} vertices",
                f"at most {MAX_VERTICES}",
                "use a coarser cell or a smaller margin",
            )
        )
    x = np.asarray(i0 * cell + cell * np.arange(ncol), dtype=np.float64)
    y = np.asarray(j0 * cell + cell * np.arange(nrow), dtype=np.float64)
    heights = _sample(terrain, x, y)
    if noise is not None and rng is not None:
        heights = heights + noise.sample(heights.shape, cell, rng)
    if not np.all(np.isfinite(heights)):
        raise TerrainError(describe("terrain heights", "non-finite values", "finite heights", "check the terrain spec"))
    return _heightfield(heights, cell, float(x[0]), float(y[0]), base, noise)


def _sample(terrain: Terrain, x: FloatArray, y: FloatArray) -> FloatArray:
    """Terrain heights at the vertices (x[j], y[i]), with the planner's rule: the highest board
    containing a vertex, else the ground. A vertex within ``_SNAP`` of a board's edge counts as on
    the board, so that rounding in the board's edge (0.30000000000000004) does not move a riser by
    a cell. Each board only touches the vertices in its own window.
    """
    best = np.full((y.size, x.size), -np.inf)
    for b in terrain.boards:
        j0, j1 = np.searchsorted(x, b.x_min - _SNAP, "left"), np.searchsorted(x, b.x_max + _SNAP, "right")
        i0, i1 = np.searchsorted(y, b.y_min - _SNAP, "left"), np.searchsorted(y, b.y_max + _SNAP, "right")
        if j0 < j1 and i0 < i1:
            window = best[i0:i1, j0:j1]
            np.maximum(window, b.plane_height(x[None, j0:j1], y[i0:i1, None]), out=window)
    return np.where(np.isfinite(best), best, terrain.ground_height)


def _check_length(name: str, value: float, low: float, hint: str = "") -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= low):
        raise TerrainError(describe(f"rasterize {name}", value, f"a finite number >= {low} m", hint))


def _heightfield(
    heights: FloatArray, cell: float, x_min: float, y_min: float, base: float, noise: HeightNoise | None
) -> Heightfield:
    nrow, ncol = heights.shape
    z_min, z_max = float(heights.min()), float(heights.max())
    span = z_max - z_min
    if span > 0:
        userdata = ((heights - z_min) / span).astype(np.float32).ravel()
        elevation = span
    else:
        userdata = np.zeros(nrow * ncol, dtype=np.float32)
        elevation = FLAT_ELEVATION
    heights = np.array(heights, dtype=float)
    heights.setflags(write=False)
    userdata.setflags(write=False)
    x_max, y_max = x_min + (ncol - 1) * cell, y_min + (nrow - 1) * cell
    return Heightfield(
        heights=heights,
        cell=float(cell),
        x_min=x_min,
        x_max=x_max,
        y_min=y_min,
        y_max=y_max,
        base=float(base),
        size=((x_max - x_min) / 2, (y_max - y_min) / 2, elevation, float(base)),
        userdata=userdata,
        noise=noise,
    )


SOLID_DEPTH = 0.5  # [m] the solids reach this far below the lowest top
MAX_SOLIDS = 2000  # board and ground pieces accepted in one terrain


@dataclass(frozen=True)
class Prism:
    """A convex solid: vertical sides over an axis-aligned rectangle, a planar top.

    Attributes:
        name: the geom (and mesh) name, ``terrain_board_{k}`` or ``terrain_ground_{k}``.
        x_min, x_max, y_min, y_max: its footprint, in [m].
        corners_z: top heights at (x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max), in [m].
        bottom: z of its flat bottom, in [m].
        board: index into ``terrain.boards``, or ``None`` for a piece of ground.
    """

    name: str
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    corners_z: tuple[float, float, float, float]
    bottom: float
    board: int | None

    def vertices(self) -> list[float]:
        """The 8 corners, flattened (x, y, z, ...), top then bottom at each footprint corner."""
        out: list[float] = []
        xy = ((self.x_min, self.y_min), (self.x_max, self.y_min), (self.x_max, self.y_max), (self.x_min, self.y_max))
        for (x, y), z in zip(xy, self.corners_z, strict=True):
            out += [x, y, z, x, y, self.bottom]
        return out


@dataclass(frozen=True)
class TerrainSolids:
    """The planner's terrain as exact solids for MuJoCo: one :class:`Prism` per board (its top
    the board's plane, its sides vertical, so risers are vertical steps) and flat prisms at the
    ground height over the rest of the extent. Where boards overlap the union of the solids is the
    highest top, the planner's rule.

    Attributes:
        prisms: the solids.
        x_min, x_max, y_min, y_max: the extent covered, in [m].
    """

    prisms: tuple[Prism, ...]
    x_min: float
    x_max: float
    y_min: float
    y_max: float

    def contains(self, x: float, y: float) -> bool:
        """Whether (x, y) [m] lies in the covered extent."""
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


def solids(
    terrain: Terrain,
    margin: float = DEFAULT_MARGIN,
    *,
    bounds: tuple[float, float, float, float] | None = None,
    depth: float = SOLID_DEPTH,
) -> TerrainSolids:
    """The exact solids of ``terrain`` over ``bounds`` (default ``terrain.bounds()``) plus ``margin``.

    The ground is cut along every board edge into rectangles, and a rectangle no board covers
    becomes a ground prism; boards are clipped to the extent.

    Raises:
        TerrainError: bad bounds, margin or depth, or more than ``MAX_SOLIDS`` pieces.
    """
    _check_length("margin", margin, 0.0)
    _check_length("depth", depth, MIN_CELL, "the solids need a thickness under their lowest top")
    bx0, bx1, by0, by1 = terrain.bounds() if bounds is None else bounds
    if not all(math.isfinite(v) for v in (bx0, bx1, by0, by1)) or bx1 < bx0 or by1 < by0:
        raise TerrainError(describe("solids bounds", (bx0, bx1, by0, by1), "finite (x_min <= x_max, y_min <= y_max)"))
    x0, x1, y0, y1 = bx0 - margin, bx1 + margin, by0 - margin, by1 + margin
    boards = [
        (k, max(b.x_min, x0), min(b.x_max, x1), max(b.y_min, y0), min(b.y_max, y1), b)
        for k, b in enumerate(terrain.boards)
        if b.x_max > x0 and b.x_min < x1 and b.y_max > y0 and b.y_min < y1
    ]
    xs = sorted({x0, x1, *(v for _, a, c, _, _, _ in boards for v in (a, c))})
    ys = sorted({y0, y1, *(v for _, _, _, a, c, _ in boards for v in (a, c))})
    ground: list[tuple[float, float, float, float]] = []
    for ya, yb in itertools.pairwise(ys):
        run: list[float] | None = None
        for xa, xb in itertools.pairwise(xs):
            cx, cy = (xa + xb) / 2, (ya + yb) / 2
            covered = any(a <= cx <= c and lo <= cy <= hi for _, a, c, lo, hi, _ in boards)
            if covered:
                if run is not None:
                    ground.append((run[0], run[1], ya, yb))
                run = None
            elif run is None:
                run = [xa, xb]
            else:
                run[1] = xb
        if run is not None:
            ground.append((run[0], run[1], ya, yb))
    if len(boards) + len(ground) > MAX_SOLIDS:
        raise TerrainError(describe("terrain pieces", len(boards) + len(ground), f"at most {MAX_SOLIDS}"))
    tops: list[tuple[float, float, float, float]] = []
    for _, a, c, lo, hi, b in boards:
        z = b.plane_height(np.array([a, c, c, a]), np.array([lo, lo, hi, hi]))
        tops.append((float(z[0]), float(z[1]), float(z[2]), float(z[3])))
    lowest = min([terrain.ground_height, *(min(t) for t in tops)])
    bottom = lowest - depth
    prisms = [
        Prism(f"terrain_board_{k}", a, c, lo, hi, top, bottom, k)
        for (k, a, c, lo, hi, _), top in zip(boards, tops, strict=True)
    ]
    g = terrain.ground_height
    prisms += [
        Prism(f"terrain_ground_{i}", a, c, lo, hi, (g, g, g, g), bottom, None)
        for i, (a, c, lo, hi) in enumerate(ground)
    ]
    return TerrainSolids(tuple(prisms), x0, x1, y0, y1)


def plan_bounds(plan: Plan, pad: float = 0.0) -> tuple[float, float, float, float]:
    """(x_min, x_max, y_min, y_max) of the plan's boards and of its footholds padded by ``pad``
    [m] (footholds may stand on the ground outside every board, as in ``mocap_board``).
    """
    tx0, tx1, ty0, ty1 = plan.terrain.bounds()
    xs = [f.position[0] for f in plan.footholds] or [tx0]
    ys = [f.position[1] for f in plan.footholds] or [ty0]
    return (min(tx0, min(xs) - pad), max(tx1, max(xs) + pad), min(ty0, min(ys) - pad), max(ty1, max(ys) + pad))


def check_footholds(plan: Plan, surface: Heightfield | TerrainSolids, sole_half_length: float) -> None:
    """Refuse a plan with a foothold near a riser.

    A riser is a board edge across which the terrain height jumps by more than
    ``JUMP_TOLERANCE``. Every foothold (start and stop stances included) must be at least
    ``sole_half_length`` from every riser, in any direction (the sole may have any yaw), plus a
    cell on a heightfield (where a riser is a one-cell ramp; on :class:`TerrainSolids` it is a
    vertical step), and on the terrain's extent.

    Args:
        plan: the plan; its ``terrain`` and ``footholds`` are read.
        surface: the terrain as MuJoCo gets it (its extent, and a heightfield's cell).
        sole_half_length: how far the sole reaches from its centre, in [m].

    Raises:
        RiserTooClose: naming the step, foot, distance and the required distance.
        TerrainError: for a foothold off the grid or a bad ``sole_half_length``.
    """
    if not (math.isfinite(sole_half_length) and sole_half_length >= 0):
        raise TerrainError(describe("sole_half_length", sole_half_length, "a finite number >= 0 m"))
    ramp = surface.cell if isinstance(surface, Heightfield) else 0.0
    required = sole_half_length + ramp
    terrain = plan.terrain
    for k, foothold in enumerate(plan.footholds):
        px, py = foothold.position[0], foothold.position[1]
        where = _foothold_name(plan, k)
        if not surface.contains(px, py):
            raise TerrainError(
                describe(
                    f"{where} ({foothold.foot.value} foot) position",
                    f"({px:.3f}, {py:.3f}) m",
                    f"inside the terrain x [{surface.x_min:.3f}, {surface.x_max:.3f}], "
                    f"y [{surface.y_min:.3f}, {surface.y_max:.3f}] m",
                    "build the terrain with bounds that cover the footholds",
                )
            )
        found = nearest_jump(terrain, px, py, required, ramp or DEFAULT_CELL)
        if found is not None:
            distance, jump, qx, qy = found
            shape = ", rasterised as a one-cell ramp" if ramp else ""
            rule = (
                f"half the sole length + a cell = {sole_half_length:.3f} + {ramp:.3f} = "
                if ramp
                else "half the sole length "
            )
            raise RiserTooClose(
                describe(
                    f"{where} ({foothold.foot.value} foot at ({px:.3f}, {py:.3f}) m): distance to the riser at "
                    f"({qx:.3f}, {qy:.3f}) m (a {jump:.3f} m height jump{shape})",
                    f"{distance:.4f} m",
                    f">= {rule}{required:.3f} m",
                    "move the foothold away from the board edge or lengthen the board",
                ),
                step=foothold.step,
                foothold=k,
                distance=distance,
                required=required,
            )


def _foothold_name(plan: Plan, k: int) -> str:
    foothold = plan.footholds[k]
    if foothold.step is not None:
        return f"step {foothold.step}"
    return "start stance foothold" if k == 0 else "stop stance foothold"
