"""Compose the biped and a plan's terrain into one MuJoCo model, standing in the plan's start stance.

``build_scene`` loads a robot's ``scene.xml`` (``models/biped`` by default; any robot that follows
the naming contract of ``models/README.md``) with :class:`mujoco.MjSpec`, replaces its ``floor``
plane by the plan's terrain, describes the robot (:func:`models.describe_robot`), solves the start
pose with :func:`models.solve_stance` and checks that the robot touches the terrain without
penetrating it and that the terrain's friction is the effective one.

The terrain is, by default, exact: one convex prism per board (its top the board's plane, its
sides vertical) and flat prisms of ground around them (:func:`sim.terrain.solids`), geoms
``terrain_board_{k}`` / ``terrain_ground_{k}``. A heightfield (geom ``terrain``,
:func:`sim.terrain.rasterize`) is used when the terrain carries noise the planner does not know
about, or when asked for. The heightfield is not used for planar terrain because its contacts are
not: MuJoCo collides a sphere with each triangular prism of the grid, and a sole sphere whose
lowest point lies within about 0.8 mm of a triangle edge (sqrt(2 r d) for r = 12.5 mm and the
25 um rest penetration d) gets a second contact from the neighbouring prism with its normal tilted
by up to 3.6 deg. Measured (10-step walks, models/biped): on the 10 deg ``slope`` at
``double_support_fraction`` 0.5 the friction margin p05 was 0.30 / 0.20 / 0.25 / 0.12 at step
widths 0.20 / 0.21 / 0.225 / 0.24 m on the heightfield (a slip event at 0.24 m) and 0.25-0.27 on
the prisms; ``models/biped_160`` on ``convex`` 0.10 on the heightfield, 0.19 on the prisms.

Every terrain geom copies the floor's contact parameters (``solref``, ``solimp``, ``condim``,
material) and takes ``priority=1`` with friction ``(plan.terrain.friction, 0.02, 0.001)``: with a
higher priority than the soles its friction is used as is (no element-wise max with the soles'
1.0), which is what friction experiments need. The terrain lives in ``worldbody`` (no body), so
the robot stays body 1, as mink's ``ComTask`` requires.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from models import contract
from models.lookup import lookup
from models.robot import DEFAULT_ROBOT, RobotDescription, describe_robot, load_spec, robot_scene
from models.stance import StanceConfig, StanceResult, solve_stance
from planner.side import Side
from sim.errors import SceneError, describe
from sim.terrain import (
    DEFAULT_CELL,
    Heightfield,
    HeightNoise,
    TerrainSolids,
    check_footholds,
    plan_bounds,
    rasterize,
    solids,
)

if TYPE_CHECKING:
    from planner.plan import Plan, Quat, Vec3
    from planner.terrain import Terrain

FloatArray = NDArray[np.float64]

TERRAIN_GEOM = "terrain"  # the heightfield geom (and asset) that replaces the scene's floor
TERRAIN_RGBA = ((0.55, 0.57, 0.60, 1.0), (0.45, 0.47, 0.50, 1.0))  # boards, alternating
GROUND_RGBA = (0.30, 0.34, 0.38, 1.0)
TERRAIN_PRIORITY = 1  # above the soles' 0: the terrain's friction and solref govern its contacts
TORSIONAL_FRICTION = 0.02  # [m] MuJoCo's second friction coefficient (inactive with condim 3)
ROLLING_FRICTION = 0.001  # [m] the third (inactive with condim 3)
MAX_PENETRATION = 1e-3  # [m] deepest contact accepted in the initial state
REST_PENETRATION = 2.5e-5  # [m] the biped's measured sink under its own weight; the start pose is
# lowered by it so that every sole contact exists at t = 0 (a sphere exactly touching the terrain
# may or may not produce a contact, and a foot without one falls for a step and lands at 20 mm/s)
FRICTION_MATCH = 1e-12  # relative tolerance of the effective-friction check
STATE = mujoco.mjtState.mjSTATE_INTEGRATION


@dataclass(frozen=True, eq=False)
class Scene:
    """A composed model, its data in the start stance, and what it was built from.

    Attributes:
        spec: the MjSpec it was compiled from (keep it to recompile after edits).
        model: the compiled model (timestep, integrator and contact options from the robot file).
        data: the simulation state; :meth:`reset` restores the initial state.
        plan: the plan whose terrain and start stance were used.
        heightfield: the terrain as rasterised, or ``None`` for exact solids.
        solids: the terrain as exact solids, or ``None`` for a heightfield.
        robot: the robot's description, with the ids of this compiled model.
        terrain_geoms: the terrain's geoms (the heightfield's one, or every prism's).
        hfield: the terrain's heightfield asset, or -1.
        initial_state: ``mj_getState(mjSTATE_INTEGRATION)`` of the start stance, read-only.
        pose: the IK result of the start pose, or ``None`` when ``qpos`` was given.
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    plan: Plan
    heightfield: Heightfield | None
    solids: TerrainSolids | None
    robot: RobotDescription
    terrain_geoms: tuple[int, ...]
    hfield: int
    initial_state: FloatArray
    pose: StanceResult | None

    def reset(self) -> None:
        """Put ``data`` back in the initial state (time 0, start pose, zero velocity and ctrl)."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_setState(self.model, self.data, self.initial_state, STATE)
        mujoco.mj_forward(self.model, self.data)

    @property
    def mass(self) -> float:
        """Total mass of the robot, in [kg]."""
        return self.robot.total_mass

    @property
    def weight(self) -> float:
        """The robot's weight, in [N]."""
        return self.robot.weight


def build_scene(
    plan: Plan,
    *,
    robot: str | os.PathLike[str] = DEFAULT_ROBOT,
    cell: float | None = None,
    noise: HeightNoise | None = None,
    rng: np.random.Generator | None = None,
    qpos: ArrayLike | None = None,
    pose: StanceConfig | None = None,
    check_risers: bool = True,
    heightfield: bool | None = None,
) -> Scene:
    """Compose the robot and the plan's terrain, with the robot in the plan's start stance.

    The start foot stands on ``plan.start.position``/``quat``, the other foot on
    ``plan.footholds[1]`` and the CoM is at ``plan.start.com_rest`` with the torso upright (unless
    ``qpos`` is given); both soles then rest on the terrain with zero velocity and zero ctrl, sunk
    by ``REST_PENETRATION`` so that every sole contact exists at t = 0. With ``noise`` the robot is
    then moved vertically until its deepest sole sphere is at that depth (the planner did not know
    the noise, so some corners may hover).

    Args:
        plan: a complete plan (its terrain, start stance and footholds are used).
        robot: the robot: its folder (``models/biped``, whose ``scene.xml`` is used and its
            ``floor`` replaced) or an MJCF file (a scene, or the robot file alone).
        cell: heightfield spacing, in [m]; default ``sim.terrain.DEFAULT_CELL``.
        noise: optional height noise unknown to the planner (needs ``rng``; implies a heightfield).
        rng: generator for the noise.
        qpos: initial configuration instead of the IK start pose.
        pose: IK tolerances (e.g. a looser ``com_tolerance`` to accept the nearest reachable CoM).
        check_risers: refuse footholds closer to a riser than the sole reaches (plus a cell on a
            heightfield).
        heightfield: rasterise the terrain even without noise (default: only with noise).

    Returns:
        The scene, at its initial state.

    Raises:
        SceneError: partial plan, penetration or a friction mismatch.
        RobotFileError: a missing or invalid robot file.
        TerrainError, RiserTooClose: from rasterising or checking the footholds.
        StanceUnreachable: when the robot cannot take the start stance.
        NameNotFound, ContractError: when the robot breaks the naming contract.
    """
    com_rest, feet = _start_targets(plan)
    path = robot_scene(robot)
    spec = load_spec(path)
    sole_reach = _sole_reach(spec, path)
    bounds = plan_bounds(plan, sole_reach)
    use_hfield = noise is not None if heightfield is None else heightfield or noise is not None
    surface: Heightfield | TerrainSolids
    if use_hfield:
        surface = rasterize(plan.terrain, DEFAULT_CELL if cell is None else cell, noise=noise, rng=rng, bounds=bounds)
    else:
        surface = solids(plan.terrain, bounds=bounds)
    if check_risers:
        check_footholds(plan, surface, sole_reach)
    names = add_terrain(spec, surface, plan.terrain.friction)
    model = _compile(spec, path)
    data = mujoco.MjData(model)
    description = describe_robot(model, path=path)
    terrain_geoms = tuple(lookup(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names)
    hfield = int(model.geom_dataid[terrain_geoms[0]]) if use_hfield else -1

    result: StanceResult | None = None
    if qpos is None:
        result = solve_stance(model, com_rest, feet, config=pose, robot=description)
        q = np.array(result.qpos)
        q[description.root_qpos + 2] -= REST_PENETRATION
    else:
        q = np.array(qpos, dtype=float).reshape(-1)
        if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
            raise SceneError(describe("qpos", f"shape {q.shape}", f"{model.nq} finite numbers"))
    mujoco.mj_resetData(model, data)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    if noise is not None and qpos is None:
        _lift_onto(model, data, description, terrain_geoms[0])
    _check_contacts(model, data, description, terrain_geoms, plan.terrain, all_soles=noise is None and qpos is None)
    state = np.zeros(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, data, state, STATE)
    state.setflags(write=False)
    hf = surface if isinstance(surface, Heightfield) else None
    exact = surface if isinstance(surface, TerrainSolids) else None
    return Scene(spec, model, data, plan, hf, exact, description, terrain_geoms, hfield, state, result)


def add_terrain(
    spec: mujoco.MjSpec, surface: Heightfield | TerrainSolids, friction: float, name: str = TERRAIN_GEOM
) -> list[str]:
    """Add the terrain to ``spec`` in ``worldbody``, replacing the ``floor`` plane when there is one
    (its contact parameters and material are kept; without a floor the robot's sole parameters are
    copied, without either MuJoCo's defaults apply): a heightfield as hfield asset and geom
    ``name``, exact solids as one mesh and geom per prism.

    Args:
        spec: the spec to edit in place.
        surface: the rasterised terrain, or its exact solids.
        friction: sliding friction coefficient of the terrain.
        name: name of the hfield asset and of its geom.

    Returns:
        The names of the terrain geoms added.
    """
    if not (math.isfinite(friction) and friction > 0):
        raise SceneError(describe("terrain friction", friction, "a finite number > 0", "set it in the gait spec"))
    floor = spec.geom(contract.FLOOR_GEOM)
    like = floor if floor is not None else spec.geom(contract.corner_geom(Side.LEFT, contract.CORNERS[0]))
    contact: dict[str, Any] = {}
    if like is not None:  # otherwise MuJoCo's defaults
        contact = {"solref": list(like.solref), "solimp": list(like.solimp), "condim": int(like.condim)}
    material = floor.material if floor is not None else ""
    if floor is not None:
        spec.delete(floor)
    surface_kw: dict[str, Any] = {
        "priority": TERRAIN_PRIORITY,
        "friction": [friction, TORSIONAL_FRICTION, ROLLING_FRICTION],
        **contact,
    }
    if isinstance(surface, TerrainSolids):
        for prism in surface.prisms:
            spec.add_mesh(name=prism.name, uservert=prism.vertices())
            rgba = TERRAIN_RGBA[prism.board % 2] if prism.board is not None else GROUND_RGBA
            spec.worldbody.add_geom(
                name=prism.name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=prism.name, rgba=list(rgba), **surface_kw
            )
        return [p.name for p in surface.prisms]
    spec.add_hfield(
        name=name,
        size=list(surface.size),
        nrow=surface.nrow,
        ncol=surface.ncol,
        userdata=surface.userdata,
    )
    geom = spec.worldbody.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=name, pos=list(surface.geom_pos), **surface_kw
    )
    if material:
        geom.material = material
    return [name]


def _start_targets(plan: Plan) -> tuple[Vec3, Mapping[Side, tuple[Vec3, Quat]]]:
    try:
        return plan.start_targets()
    except ValueError as exc:
        raise SceneError(
            describe("plan", str(exc), "a complete plan with a start stance", "fix the planning error")
        ) from None


def _compile(spec: mujoco.MjSpec, path: os.PathLike[str]) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as e:
        raise SceneError(describe("scene compile", str(path), "a model that compiles", str(e))) from e


def _sole_reach(spec: mujoco.MjSpec, path: os.PathLike[str]) -> float:
    """How far a sole's spheres reach from its site along x (the robot description's
    ``SoleGeometry.reach``, the longer of the two feet), in [m] (0.1325 m for ``models/biped``).
    """
    robot = describe_robot(_compile(spec, path), path=path)
    return max(foot.sole.reach for foot in robot.feet.values())


LIFT_RING = 8  # rays per ring under a sole sphere when measuring its clearance
LIFT_RINGS = (0.5, 1.0)  # ring radii, in sphere radii (plus one ray under the centre)


def sphere_clearance(model: mujoco.MjModel, data: mujoco.MjData, geom: int, terrain_geom: int) -> float:
    """Distance from a sphere geom's surface down to the terrain heightfield, in [m] (negative:
    the sphere is buried that deep).

    Rays are cast straight down onto the heightfield alone (``mj_rayHfield``) from above the
    terrain's highest point, under the centre and on rings under the sphere; a point of the sphere
    at horizontal offset rho from its centre is sqrt(r^2 - rho^2) below the centre, so the
    clearance is the least (sphere point height - terrain height). Casting from the sphere's centre
    instead misses a centre that is already below a raised (noisy) terrain: the ray then leaves
    through the heightfield's base.
    """
    radius = float(model.geom_size[geom, 0])
    centre = data.geom_xpos[geom]
    hfield = int(model.geom_dataid[terrain_geom])
    top = float(data.geom_xpos[terrain_geom][2] + model.hfield_size[hfield][2]) + 1.0
    down = np.array([0.0, 0.0, -1.0])
    best = math.inf
    offsets = [(0.0, 0.0)] + [
        (rho * math.cos(a), rho * math.sin(a))
        for rho in LIFT_RINGS
        for a in np.linspace(0.0, 2.0 * math.pi, LIFT_RING, endpoint=False)
    ]
    for u, v in offsets:
        origin = np.array([centre[0] + u * radius, centre[1] + v * radius, top])
        dist = mujoco.mj_rayHfield(model, data, terrain_geom, origin, down)
        if dist < 0:
            continue
        ground = top - dist
        point = centre[2] - radius * math.sqrt(max(1.0 - u * u - v * v, 0.0))
        best = min(best, point - ground)
    return best


LIFT_ITERATIONS = 5  # corrections of the lift from MuJoCo's own contact depths
LIFT_TOLERANCE = 1e-7  # [m] the deepest sole contact within this of the rest penetration


def _lift_onto(model: mujoco.MjModel, data: mujoco.MjData, robot: RobotDescription, terrain_geom: int) -> None:
    """Move the robot vertically so that its deepest sole contact sinks by the rest penetration:
    the noise, unknown to the planner, moved the terrain under the soles.

    The rays of :func:`sphere_clearance` sample the terrain under each sphere, so they cannot
    overestimate the sinking; the lift is then corrected from the deepest penetration MuJoCo finds
    (along its contact normal, so divided by the normal's vertical part), a few times.
    """
    soles = {g for foot in robot.feet.values() for g in foot.geoms}
    clearance = [sphere_clearance(model, data, g, terrain_geom) for g in soles]
    finite = [c for c in clearance if math.isfinite(c)]
    if not finite:
        return
    z = robot.root_qpos + 2
    data.qpos[z] -= min(finite) + REST_PENETRATION
    mujoco.mj_forward(model, data)
    for _ in range(LIFT_ITERATIONS):
        deepest, normal_z = 0.0, 1.0
        for i in range(data.ncon):
            con = data.contact[i]
            if (int(con.geom[0]) in soles or int(con.geom[1]) in soles) and -con.dist > deepest:
                deepest, normal_z = -float(con.dist), abs(float(con.frame[2]))
        if deepest == 0.0 or abs(deepest - REST_PENETRATION) < LIFT_TOLERANCE:
            return
        data.qpos[z] += (deepest - REST_PENETRATION) / max(normal_z, 0.5)
        mujoco.mj_forward(model, data)


def _check_contacts(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    robot: RobotDescription,
    terrain_geoms: tuple[int, ...],
    terrain: Terrain,
    *,
    all_soles: bool,
) -> None:
    """Terrain priority, penetration, effective friction and (``all_soles``) every sole sphere
    touching the terrain.
    """
    sole_geoms = {g: side for side, foot in robot.feet.items() for g in foot.geoms}
    lowest = min(int(model.geom_priority[t]) for t in terrain_geoms)
    for g in sole_geoms:
        if lowest <= model.geom_priority[g]:
            raise SceneError(
                describe(
                    f"priority of geom {model.geom(g).name!r}",
                    int(model.geom_priority[g]),
                    f"< the terrain's {lowest}",
                    "otherwise MuJoCo mixes frictions by element-wise max",
                )
            )
    terrain_set = set(terrain_geoms)
    for i in range(data.ncon):
        con = data.contact[i]
        g1, g2 = int(con.geom[0]), int(con.geom[1])
        if con.dist < -MAX_PENETRATION:
            raise SceneError(
                describe(
                    f"initial penetration of {model.geom(g1).name!r} and {model.geom(g2).name!r}",
                    f"{-con.dist * 1e3:.2f} mm",
                    f"<= {MAX_PENETRATION * 1e3:.1f} mm",
                    "the start pose intersects the terrain: the footholds' heights or tilts disagree with it",
                )
            )
        on_terrain = g1 in terrain_set or g2 in terrain_set
        if on_terrain and abs(con.friction[0] - terrain.friction) > FRICTION_MATCH * terrain.friction:
            raise SceneError(
                describe(
                    f"effective friction of contact {i} ({model.geom(g1).name!r}, {model.geom(g2).name!r})",
                    float(con.friction[0]),
                    f"the terrain's {terrain.friction}",
                    "the terrain geom must have the highest priority",
                )
            )
    if all_soles:
        touching = {int(g) for i in range(data.ncon) for g in data.contact[i].geom}
        missing = [model.geom(g).name for g in sole_geoms if g not in touching]
        if missing:
            raise SceneError(
                describe(
                    "sole spheres touching the terrain in the start pose",
                    f"none for {missing}",
                    f"all {len(sole_geoms)}",
                    "the footholds' heights or tilts disagree with the terrain",
                )
            )
