"""A free rigid sole dropped on a heightfield: the measurement behind the default cell size and
the slip threshold.

The probe copies a robot's left sole (:class:`models.SoleGeometry`): four spheres (radius and
contact parameters of the robot's ``left_sole_front_left``) at the corners of the same rectangle, a
``left_sole`` site at the sole centre on the contact plane, and the names of the robot's left foot,
so that :func:`models.describe_foot` and :class:`sim.measure.Meter` work on it unchanged. Options (timestep,
integrator, cone, impratio) are the biped's.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from models import contract
from models.robot import DEFAULT_ROBOT, describe_foot, describe_robot, load_spec
from planner.side import Side
from sim.errors import SceneError, describe
from sim.scene import add_terrain
from sim.terrain import Heightfield

if TYPE_CHECKING:
    from planner.terrain import Terrain

PROBE_MASS = 35.0  # [kg] half the biped's mass: one foot of a standing robot
PROBE_THICKNESS = 0.07  # [m] of the box whose inertia the probe gets (the foot's height)
DEFAULT_DROP = 0.02  # [m] initial gap between the sole and the terrain, along the normal
DEFAULT_DURATION = 1.5  # [s] simulated after the release
CREEP_WINDOW = 0.5  # [s] the creep speed is the mean tangential speed over the last this much


@dataclass(frozen=True)
class DropResult:
    """What a sole drop measured.

    Attributes:
        settle_error: sole-centre height above the planner's terrain at its final (x, y), along
            the terrain normal, in [m]; negative is penetration.
        tilt_error: angle between the sole normal and the terrain normal at the end, in [rad].
        max_contacts: most contacts seen at once between the sole and the terrain.
        creep_speed: mean tangential speed of the sole over the last ``CREEP_WINDOW``, in [m/s].
        step_time: mean wall time of one ``mj_step``, in [s].
    """

    settle_error: float
    tilt_error: float
    max_contacts: int
    creep_speed: float
    step_time: float


def probe_spec(robot: str | os.PathLike[str] = DEFAULT_ROBOT, mass: float = PROBE_MASS) -> mujoco.MjSpec:
    """A spec with the robot's left sole free as body 1 (no terrain yet) and the robot's options."""
    robot_spec = load_spec(robot)
    try:
        robot_model = robot_spec.compile()
    except ValueError as e:
        raise SceneError(describe("robot MJCF", str(robot), "a model that compiles", str(e))) from e
    sole = describe_robot(robot_model).feet[Side.LEFT].sole
    ref = robot_spec.geom(contract.corner_geom(Side.LEFT, contract.CORNERS[0]))

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    for name in ("timestep", "integrator", "cone", "impratio", "gravity"):
        setattr(spec.option, name, getattr(robot_model.opt, name))
    body = spec.worldbody.add_body(name=f"{Side.LEFT.value}_foot")
    body.add_freejoint(name="probe")
    for corner, point in zip(contract.CORNERS, sole.corners, strict=True):
        body.add_geom(
            name=contract.corner_geom(Side.LEFT, corner),
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[sole.sphere_radius, 0, 0],
            pos=[float(point[0]), float(point[1]), sole.sphere_radius],
            solref=list(ref.solref),
            solimp=list(ref.solimp),
            friction=list(ref.friction),
            condim=ref.condim,
            mass=0.0,
        )
    body.add_site(name=contract.sole_site(Side.LEFT))
    sx, sy, sz = sole.length, sole.width, PROBE_THICKNESS
    body.mass = mass
    body.ipos = [0.0, 0.0, sz / 2]
    body.inertia = [mass * (sy**2 + sz**2) / 12, mass * (sx**2 + sz**2) / 12, mass * (sx**2 + sy**2) / 12]
    body.explicitinertial = True
    return spec


def drop_sole(
    heightfield: Heightfield,
    terrain: Terrain,
    friction: float,
    position: ArrayLike,
    quat: ArrayLike,
    *,
    drop: float = DEFAULT_DROP,
    duration: float = DEFAULT_DURATION,
    robot: str | os.PathLike[str] = DEFAULT_ROBOT,
) -> DropResult:
    """Drop the probe with its sole centre ``drop`` above ``position`` (on the terrain) along the
    sole normal, orientation ``quat``, and let it settle for ``duration``.

    Args:
        heightfield: the rasterised terrain.
        terrain: the planner's terrain function (the reference surface).
        friction: terrain friction coefficient.
        position: foothold on the terrain, in [m].
        quat: sole orientation (w, x, y, z).
        drop: initial gap, in [m].
        duration: simulated time, in [s].
        robot: the robot (folder or MJCF file) whose left sole is copied.

    Returns:
        The settle error, tilt, contact count and creep.
    """
    spec = probe_spec(robot)
    add_terrain(spec, heightfield, friction)
    model = spec.compile()
    data = mujoco.MjData(model)
    foot = describe_foot(model, Side.LEFT)
    q = np.asarray(quat, dtype=float)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, q / np.linalg.norm(q))
    normal = rot.reshape(3, 3)[:, 2]
    data.qpos[0:3] = np.asarray(position, dtype=float) + drop * normal
    data.qpos[3:7] = q / np.linalg.norm(q)
    mujoco.mj_forward(model, data)
    n_steps = round(duration / model.opt.timestep)
    window = round(CREEP_WINDOW / model.opt.timestep)
    max_contacts, speeds = 0, []
    start = time.perf_counter()
    for k in range(n_steps):
        mujoco.mj_step(model, data)
        max_contacts = max(max_contacts, data.ncon)
        if k >= n_steps - window:
            v = data.qvel[0:3]
            speeds.append(float(np.linalg.norm(v - (v @ normal) * normal)))
    step_time = (time.perf_counter() - start) / n_steps
    mujoco.mj_kinematics(model, data)
    sole = data.site_xpos[foot.site]
    sole_z = data.site_xmat[foot.site].reshape(3, 3)[:, 2]
    surface = terrain.height_at(float(sole[0]), float(sole[1]))
    n_terrain = terrain.normal(float(sole[0]), float(sole[1]))
    settle = float((sole[2] - surface) * n_terrain[2])
    tilt = float(math.acos(min(1.0, float(sole_z @ n_terrain))))
    return DropResult(settle, tilt, max_contacts, float(np.mean(speeds)), step_time)
