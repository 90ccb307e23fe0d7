"""One frozen description of a biped, read from its compiled MJCF: the only place footplace learns
a robot's facts (element ids, the sole rectangle and its toe and heel edges, leg segment lengths,
joint ranges, torque limits, masses).

The description is checked against the naming contract (:mod:`models.contract`, written out in
``models/README.md``) when it is built; ``sim/`` and ``controllers/`` take everything they need
about the robot from it and spell no element name of their own.

Corner points ``c_i`` of a sole are the lowest points of its corner spheres in the sole-site frame:
``c_i = R_s^T (p_geom,i - r_i z_s - p_s)`` at ``qpos0``; they must lie in the site's contact plane
(z = 0) and span an axis-aligned rectangle, front corners ahead (+x) and left corners at +y.
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import TypeVar

import mujoco
import numpy as np
from numpy.typing import NDArray

from models import contract
from models.contract import CORNERS, FREE_DOFS, HEEL_CORNERS, SAGITTAL_JOINTS, TOE_CORNERS
from models.errors import ContractError, RobotFileError, describe
from models.lookup import lookup, names
from planner.side import Side

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_MODELS = Path(__file__).resolve().parent
DEFAULT_ROBOT = _MODELS / "biped"  # the 70 kg, 1.83 m biped
PLANE_TOLERANCE = 1e-6  # [m] corner points must lie this close to the sole site's plane
RECTANGLE_TOLERANCE = 1e-6  # [m] ... and to the corners of an axis-aligned rectangle
_LIMITED_TYPES = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
AT_LIMIT = 5e-3  # [rad] or [m]: a joint this close to a range end is reported as at its limit


def joints_at_limits(model: mujoco.MjModel, qpos: NDArray[np.floating], within: float = AT_LIMIT) -> list[str]:
    """``"name = value (range [lo, hi])"`` of every limited hinge or slide joint of ``model``
    within ``within`` of a range end in configuration ``qpos`` (``model`` may be a copy with
    tighter ranges, as the IK's).
    """
    out = []
    for j in range(model.njnt):
        if not model.jnt_limited[j] or int(model.jnt_type[j]) not in _LIMITED_TYPES:
            continue
        lo, hi = model.jnt_range[j]
        v = float(qpos[model.jnt_qposadr[j]])
        if v <= lo + within or v >= hi - within:
            out.append(f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)} = {v:.3f} (range [{lo:g}, {hi:g}])")
    return out


_Scalar = TypeVar("_Scalar", bound=np.generic)


def _frozen(a: NDArray[_Scalar]) -> NDArray[_Scalar]:
    out = np.array(a)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class SoleGeometry:
    """A rigid sole's contact rectangle, in its site frame (x forward, z the sole normal), in [m].

    Attributes:
        corners: (4, 3) the corner points c_i in ``contract.CORNERS`` order (z = 0).
        toe: (2, 3) the toe edge (front-left, front-right corners).
        heel: (2, 3) the heel edge (back-left, back-right corners).
        length, width: the rectangle's extent along x and y.
        centre: (2,) the rectangle's centre (0 when the site is centred on the sole).
        sphere_radius: radius of the corner spheres.
        reach: farthest extent of the spheres from the site along x (centre distance plus radius):
            how close a riser may come (0.1325 m for ``models/biped``).
    """

    corners: FloatArray
    toe: FloatArray
    heel: FloatArray
    length: float
    width: float
    centre: FloatArray
    sphere_radius: float
    reach: float


@dataclass(frozen=True)
class FootDescription:
    """One foot.

    Attributes:
        side: which foot.
        body: the body carrying the sole site and its corner spheres.
        site: the sole-centre site ``{side}_sole``.
        geoms: the corner spheres, in ``contract.CORNERS`` order.
        sole: the sole's rectangle and edges.
        leg_dofs: the non-free dofs on the chain from the root to this foot, ascending.
    """

    side: Side
    body: int
    site: int
    geoms: tuple[int, ...]
    sole: SoleGeometry
    leg_dofs: IntArray


@dataclass(frozen=True)
class LegGeometry:
    """The sagittal chain of one leg at ``qpos0``, from its joint centres, in [m].

    Attributes:
        thigh: hip-pitch to knee joint centre.
        shank: knee to ankle-pitch joint centre.
        ankle_height: ankle-pitch joint centre above the sole plane.
        hip: (3,) the hip-pitch joint centre relative to the root body's origin (pelvis frame).
        ankle_forward: ankle-pitch joint centre ahead of the sole centre along the sole's x
            (< 0: behind it).
        masses: (3,) the thigh's, shank's and foot's mass, in [kg]: the bodies from the
            hip-pitch joint's to the knee's, from the knee's to the ankle-pitch joint's, and the
            ankle-pitch joint's subtree.
        thigh_com: the thigh's CoM along the hip-to-knee line, from the hip, in [m].
        shank_com: the shank's CoM along the knee-to-ankle line, from the knee, in [m].
        foot_com: (2,) the foot's CoM from the ankle-pitch joint centre along the sole's x and
            z axes, in [m].
    """

    thigh: float
    shank: float
    ankle_height: float
    hip: FloatArray
    ankle_forward: float
    masses: FloatArray
    thigh_com: float
    shank_com: float
    foot_com: FloatArray

    @property
    def length(self) -> float:
        """Hip joint centre to the sole plane with a straight leg, in [m]."""
        return self.thigh + self.shank + self.ankle_height


@dataclass(frozen=True)
class ActuatorDescription:
    """The motors, in actuator order, and the joints they drive.

    Attributes:
        names: actuator names.
        joints: (nu,) joint ids.
        qpos: (nu,) qpos address of each actuator's joint.
        dof: (nu,) dof address of each actuator's joint.
        gear: (nu,) gear (dof torque = gear * ctrl).
        ctrl_range: (nu, 2) control limits, in actuator units (N m for gear 1).
        tau_min, tau_max: (nv - 6,) torque limits per joint dof, in dof order, in [N m].
    """

    names: tuple[str, ...]
    joints: IntArray
    qpos: IntArray
    dof: IntArray
    gear: FloatArray
    ctrl_range: FloatArray
    tau_min: FloatArray
    tau_max: FloatArray


@dataclass(frozen=True, eq=False)
class RobotDescription:
    """Everything footplace knows of a biped, read from one compiled model (module docstring).

    Ids index the model the description was built from (a scene that adds geoms to ``worldbody``
    keeps the robot's body and joint ids, but describe the compiled scene itself to be sure).

    Attributes:
        name: the robot's folder name (``biped``), or the MJCF model name without a path.
        path: the MJCF file it was read from, or ``None``.
        nq, nv, nu: sizes of qpos, qvel and ctrl.
        root_body, root_qpos, root_dof: the floating base ``pelvis`` (body 1) and its free joint's
            qpos and dof addresses.
        torso_body: the ``torso`` body.
        feet: per side, its foot.
        legs: per side, its sagittal segment lengths.
        knee_joints: per side, the knee joint id.
        actuators: the motors and torque limits.
        joint_names: (nv - 6,) names of the joint of each non-free dof, in dof order.
        joint_qpos: (nv - 6,) qpos address of each non-free dof's joint (hinges and slides).
        joint_range: (nv - 6, 2) range of each non-free dof's joint (``(-inf, inf)`` when
            unlimited), in [rad] or [m].
        stand_key: id of the ``stand`` keyframe.
        stand_qpos, stand_ctrl: its qpos and ctrl (static joint torques), read-only.
        total_mass: in [kg].
        gravity: (3,) in [m/s^2].
        timestep: the model's physics timestep, in [s].
        straight_com_height: CoM height above the soles at ``qpos0`` (straight legs), in [m].
        stand_com_offset: (3,) the CoM minus the midpoint of the hip-pitch joint centres at the
            ``stand`` keyframe, in the root body's frame, in [m] (walking postures are near it).
        upper_com_offset: (3,) the CoM of everything but the legs (from the hip-pitch joints'
            bodies down) minus the hip-pitch joint centres' midpoint, root frame, in [m].
    """

    name: str
    path: Path | None
    nq: int
    nv: int
    nu: int
    root_body: int
    root_qpos: int
    root_dof: int
    torso_body: int
    feet: Mapping[Side, FootDescription]
    legs: Mapping[Side, LegGeometry]
    knee_joints: Mapping[Side, int]
    actuators: ActuatorDescription
    joint_names: tuple[str, ...]
    joint_qpos: IntArray
    joint_range: FloatArray
    stand_key: int
    stand_qpos: FloatArray
    stand_ctrl: FloatArray
    total_mass: float
    gravity: FloatArray
    timestep: float
    straight_com_height: float
    stand_com_offset: FloatArray
    upper_com_offset: FloatArray

    @property
    def weight(self) -> float:
        """Weight m g, in [N]."""
        return self.total_mass * float(np.linalg.norm(self.gravity))

    @property
    def leg_length(self) -> float:
        """The shorter leg's hip-to-sole length with a straight knee, in [m]."""
        return min(leg.length for leg in self.legs.values())

    def torque_to_ctrl(self, tau_joints: FloatArray) -> FloatArray:
        """Map joint torques (dof order, ``nv - 6``) to ``ctrl`` (actuator order): u = tau / gear."""
        a = self.actuators
        return tau_joints[a.dof - FREE_DOFS] / a.gear

    def summary(self) -> str:
        """One line of the robot's size, for messages."""
        leg = self.legs[Side.LEFT]
        sole = self.feet[Side.LEFT].sole
        return (
            f"{self.name}: {self.total_mass:.1f} kg, legs {leg.length:.3f} m hip to sole, "
            f"CoM {self.straight_com_height:.3f} m with straight legs, sole {sole.length:.3f} x {sole.width:.3f} m"
        )


def robot_scene(path: str | os.PathLike[str] = DEFAULT_ROBOT) -> Path:
    """The scene file of a robot given as its folder (``folder/scene.xml``) or as an MJCF file.

    Raises:
        RobotFileError: the path does not exist, or a folder has no ``scene.xml``.
    """
    p = Path(path)
    if p.is_dir():
        scene = p / contract.SCENE_FILE
        if not scene.is_file():
            raise RobotFileError(
                describe(
                    "robot folder",
                    str(p.resolve()),
                    f"a folder holding {contract.SCENE_FILE}",
                    "pass a robot folder such as models/biped, or its scene XML (models/README.md)",
                )
            )
        return scene
    if not p.is_file():
        raise RobotFileError(
            describe(
                "robot path",
                str(p.resolve()),
                "an existing robot folder or MJCF file",
                f"working directory {Path.cwd()}",
            )
        )
    return p


def load_spec(path: str | os.PathLike[str] = DEFAULT_ROBOT) -> mujoco.MjSpec:
    """The robot's scene as an :class:`mujoco.MjSpec` (see :func:`robot_scene`).

    Raises:
        RobotFileError: a bad path or an MJCF file MuJoCo refuses.
    """
    scene = robot_scene(path)
    try:
        return mujoco.MjSpec.from_file(str(scene))
    except ValueError as e:
        raise RobotFileError(describe("robot MJCF", str(scene), "a valid MJCF file", str(e))) from e


def robot_digest(path: str | os.PathLike[str] = DEFAULT_ROBOT) -> str:
    """SHA-256 of the robot scene as MuJoCo reads it (``MjSpec.to_xml``, includes resolved): runs
    with the same digest simulate the same robot.
    """
    return hashlib.sha256(load_spec(path).to_xml().encode()).hexdigest()


def load_robot(path: str | os.PathLike[str] = DEFAULT_ROBOT) -> RobotDescription:
    """Compile a robot's scene and describe it (checks the naming contract).

    Raises:
        RobotFileError: a bad path or a file that does not compile.
        ContractError: the model breaks the naming contract.
    """
    scene = robot_scene(path)
    spec = load_spec(scene)
    try:
        model = spec.compile()
    except ValueError as e:
        raise RobotFileError(describe("robot MJCF", str(scene), "a model that compiles", str(e))) from e
    return describe_robot(model, path=scene)


def _check_root(model: mujoco.MjModel) -> tuple[int, int, int]:
    root = 1
    first = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, root) if model.nbody > root else None
    joint = int(model.body_jntadr[root]) if first is not None else -1
    free = (
        first == contract.ROOT_BODY
        and model.body_jntnum[root] == 1
        and int(model.jnt_type[joint]) == int(mujoco.mjtJoint.mjJNT_FREE)
    )
    if not free:
        raise ContractError(
            describe(
                "body 1",
                repr(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, 1)) if model.nbody > 1 else "missing",
                f"the robot's free-floating {contract.ROOT_BODY!r}",
                "mink's ComTask reads subtree_com[1]: no body may come before the robot; add terrain after it",
            )
        )
    if model.nv <= FREE_DOFS:
        raise ContractError(describe("model nv", model.nv, f"> {FREE_DOFS}: a floating base plus joints"))
    robot = [b for b in range(1, model.nbody) if int(model.body_rootid[b]) == root]
    if len(robot) != model.nbody - 1 and any(model.body_jntnum[b] for b in range(1, model.nbody) if b not in robot):
        raise ContractError(describe("bodies outside the robot", "moving bodies", "none", "one robot per model"))
    return root, int(model.jnt_qposadr[joint]), int(model.jnt_dofadr[joint])


def _chain_dofs(model: mujoco.MjModel, body: int) -> IntArray:
    """Non-free dofs on the kinematic chain from the root to ``body``, ascending."""
    dofs: list[int] = []
    b = body
    while b > 0:
        start, count = int(model.body_dofadr[b]), int(model.body_dofnum[b])
        dofs.extend(range(start, start + count))
        b = int(model.body_parentid[b])
    return np.array(sorted(d for d in dofs if d >= FREE_DOFS), dtype=np.int64)


def _sole(
    model: mujoco.MjModel, data: mujoco.MjData, side: Side, site: int
) -> tuple[int, tuple[int, ...], SoleGeometry]:
    body = int(model.site_bodyid[site])
    geoms = tuple(lookup(model, mujoco.mjtObj.mjOBJ_GEOM, contract.corner_geom(side, c)) for c in CORNERS)
    r_s = data.site_xmat[site].reshape(3, 3)
    p_s = data.site_xpos[site]
    points, radii = [], []
    for g in geoms:
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        if int(model.geom_bodyid[g]) != body:
            raise ContractError(
                describe(
                    f"body of geom {name!r}",
                    repr(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))),
                    f"the body of site {contract.sole_site(side)!r}",
                )
            )
        if int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_SPHERE):
            raise ContractError(describe(f"type of geom {name!r}", mujoco.mjtGeom(model.geom_type[g]).name, "a sphere"))
        radius = float(model.geom_size[g, 0])
        lowest = data.geom_xpos[g] - radius * r_s[:, 2]
        points.append(r_s.T @ (lowest - p_s))
        radii.append(radius)
    c = np.array(points)
    off_plane = float(np.max(np.abs(c[:, 2])))
    if off_plane > PLANE_TOLERANCE:
        raise ContractError(
            describe(
                f"{side.value} sole corner points' distance from the plane of site {contract.sole_site(side)!r}",
                f"{off_plane:.3g} m",
                f"< {PLANE_TOLERANCE:g} m",
                "the site must sit on the contact plane, at the bottom of the corner spheres",
            )
        )
    c[:, 2] = 0.0
    i = {name: k for k, name in enumerate(CORNERS)}
    front, back = c[[i["front_left"], i["front_right"]]], c[[i["back_left"], i["back_right"]]]
    left, right = c[[i["front_left"], i["back_left"]]], c[[i["front_right"], i["back_right"]]]
    rectangle = (
        np.ptp(front[:, 0]) < RECTANGLE_TOLERANCE
        and np.ptp(back[:, 0]) < RECTANGLE_TOLERANCE
        and np.ptp(left[:, 1]) < RECTANGLE_TOLERANCE
        and np.ptp(right[:, 1]) < RECTANGLE_TOLERANCE
        and front[0, 0] > back[0, 0]
        and left[0, 1] > right[0, 1]
    )
    if not rectangle:
        raise ContractError(
            describe(
                f"{side.value} sole corner points (site frame)",
                np.round(c[:, :2], 4).tolist(),
                "an axis-aligned rectangle, front corners at +x, left corners at +y",
                f"corner order {', '.join(CORNERS)}",
            )
        )
    sole = SoleGeometry(
        corners=_frozen(c),
        toe=_frozen(c[[i[k] for k in TOE_CORNERS]]),
        heel=_frozen(c[[i[k] for k in HEEL_CORNERS]]),
        length=float(front[0, 0] - back[0, 0]),
        width=float(left[0, 1] - right[0, 1]),
        centre=_frozen(c[:, :2].mean(axis=0)),
        sphere_radius=max(radii),
        reach=max(abs(float(p[0])) + r for p, r in zip(c, radii, strict=True)),
    )
    return body, geoms, sole


def describe_foot(model: mujoco.MjModel, side: Side, data: mujoco.MjData | None = None) -> FootDescription:
    """One foot of any model holding its site and corner spheres (a whole robot or a lone sole).

    Raises:
        NameNotFound, ContractError: see the naming contract.
    """
    if data is None:
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
    site = lookup(model, mujoco.mjtObj.mjOBJ_SITE, contract.sole_site(side))
    body, geoms, sole = _sole(model, data, side, site)
    return FootDescription(side, body, site, geoms, sole, _frozen(_chain_dofs(model, body)))


def _leg(model: mujoco.MjModel, data: mujoco.MjData, side: Side, foot: FootDescription, root: int) -> LegGeometry:
    joints = [lookup(model, mujoco.mjtObj.mjOBJ_JOINT, contract.leg_joint(side, j)) for j in SAGITTAL_JOINTS]
    for j in joints:
        if int(model.jnt_type[j]) != int(mujoco.mjtJoint.mjJNT_HINGE):
            raise ContractError(describe(f"joint {model.joint(j).name!r}", "not a hinge", "a hinge"))
        if int(model.jnt_dofadr[j]) not in foot.leg_dofs.tolist():
            raise ContractError(
                describe(
                    f"joint {model.joint(j).name!r}", "off the chain to the foot", f"a joint of the {side.value} leg"
                )
            )
    hip, knee, ankle = (data.xanchor[j] for j in joints)
    normal = data.site_xmat[foot.site].reshape(3, 3)[:, 2]
    r_root = data.xmat[root].reshape(3, 3)
    bodies = [int(model.jnt_bodyid[j]) for j in joints]
    sub_mass = [float(model.body_subtreemass[b]) for b in bodies]
    sub_moment = [m * data.subtree_com[b] for m, b in zip(sub_mass, bodies, strict=True)]
    masses = np.array([sub_mass[0] - sub_mass[1], sub_mass[1] - sub_mass[2], sub_mass[2]])
    if np.any(masses <= 0.0):
        raise ContractError(
            describe(f"{side.value} leg's segment masses", masses.tolist(), "> 0 kg each", "thigh, shank, foot")
        )
    com_thigh = (sub_moment[0] - sub_moment[1]) / masses[0]
    com_shank = (sub_moment[1] - sub_moment[2]) / masses[1]
    sole = data.site_xmat[foot.site].reshape(3, 3)
    foot_com = sole.T @ (data.subtree_com[bodies[2]] - ankle)
    return LegGeometry(
        thigh=float(np.linalg.norm(knee - hip)),
        shank=float(np.linalg.norm(ankle - knee)),
        ankle_height=float((ankle - data.site_xpos[foot.site]) @ normal),
        hip=_frozen(r_root.T @ (hip - data.xpos[root])),
        ankle_forward=float((ankle - data.site_xpos[foot.site]) @ data.site_xmat[foot.site].reshape(3, 3)[:, 0]),
        masses=_frozen(masses),
        thigh_com=float((com_thigh - hip) @ (knee - hip) / np.linalg.norm(knee - hip)),
        shank_com=float((com_shank - knee) @ (ankle - knee) / np.linalg.norm(ankle - knee)),
        foot_com=_frozen(np.array([foot_com[0], foot_com[2]])),
    )


def _actuators(model: mujoco.MjModel) -> ActuatorDescription:
    joints = np.array(model.actuator_trnid[:, 0], dtype=np.int64)
    for i in range(model.nu):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or str(i)
        if int(model.actuator_trntype[i]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            raise ContractError(describe(f"transmission of actuator {name!r}", "not a joint", "a joint motor"))
        if not model.actuator_ctrllimited[i]:
            raise ContractError(
                describe(
                    f"actuator {name!r}", "no ctrlrange", "a ctrlrange", "the controllers read torque limits from it"
                )
            )
    dof = np.array(model.jnt_dofadr[joints], dtype=np.int64)
    if sorted(dof.tolist()) != list(range(FREE_DOFS, model.nv)):
        raise ContractError(
            describe(
                "dofs driven by the actuators",
                sorted(dof.tolist()),
                f"each of dofs {FREE_DOFS}..{model.nv - 1} exactly once",
                "a fully actuated floating-base robot: one motor per joint",
            )
        )
    gear = model.actuator_gear[:, 0].astype(float)
    ctrl = model.actuator_ctrlrange.astype(float)
    lo, hi = np.minimum(gear * ctrl[:, 0], gear * ctrl[:, 1]), np.maximum(gear * ctrl[:, 0], gear * ctrl[:, 1])
    tau_min, tau_max = np.empty(model.nv - FREE_DOFS), np.empty(model.nv - FREE_DOFS)
    tau_min[dof - FREE_DOFS], tau_max[dof - FREE_DOFS] = lo, hi
    return ActuatorDescription(
        names=tuple(names(model, mujoco.mjtObj.mjOBJ_ACTUATOR)),
        joints=_frozen(joints),
        qpos=_frozen(np.array(model.jnt_qposadr[joints], dtype=np.int64)),
        dof=_frozen(dof),
        gear=_frozen(gear),
        ctrl_range=_frozen(ctrl),
        tau_min=_frozen(tau_min),
        tau_max=_frozen(tau_max),
    )


def _model_name(model: mujoco.MjModel) -> str:
    """The MJCF ``<mujoco model=...>`` name (the first entry of MuJoCo's name buffer)."""
    raw = bytes(model.names)
    return raw[: raw.find(b"\0")].decode() if raw else ""


def describe_robot(model: mujoco.MjModel, path: str | os.PathLike[str] | None = None) -> RobotDescription:
    """Describe a compiled robot (or a scene holding it), checking the naming contract.

    Raises:
        NameNotFound: a required element is missing (the valid names are listed).
        ContractError: an element is misplaced or the robot is not fully actuated.
    """
    root, root_qpos, root_dof = _check_root(model)
    torso = lookup(model, mujoco.mjtObj.mjOBJ_BODY, contract.TORSO_BODY)
    stand = lookup(model, mujoco.mjtObj.mjOBJ_KEY, contract.STAND_KEY)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    feet = {side: describe_foot(model, side, data) for side in Side}
    legs = {side: _leg(model, data, side, feet[side], root) for side in Side}
    knees = {side: lookup(model, mujoco.mjtObj.mjOBJ_JOINT, contract.leg_joint(side, "knee")) for side in Side}
    actuators = _actuators(model)
    dof_joint = model.dof_jntid[FREE_DOFS:]
    joint_range = np.where(
        model.jnt_limited[dof_joint][:, None].astype(bool), model.jnt_range[dof_joint], [-math.inf, math.inf]
    )
    sole_z = float(np.mean([data.site_xpos[f.site][2] for f in feet.values()]))
    return RobotDescription(
        name=Path(path).parent.name if path is not None else _model_name(model),
        path=Path(path) if path is not None else None,
        nq=model.nq,
        nv=model.nv,
        nu=model.nu,
        root_body=root,
        root_qpos=root_qpos,
        root_dof=root_dof,
        torso_body=torso,
        feet=MappingProxyType(feet),
        legs=MappingProxyType(legs),
        knee_joints=MappingProxyType(knees),
        actuators=actuators,
        joint_names=tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, int(j)) or "" for j in dof_joint),
        joint_qpos=_frozen(np.array(model.jnt_qposadr[dof_joint], dtype=np.int64)),
        joint_range=_frozen(joint_range.astype(float)),
        stand_key=stand,
        stand_qpos=_frozen(model.key_qpos[stand]),
        stand_ctrl=_frozen(model.key_ctrl[stand]),
        total_mass=float(model.body_subtreemass[root]),
        gravity=_frozen(model.opt.gravity.astype(float)),
        timestep=float(model.opt.timestep),
        straight_com_height=float(data.subtree_com[root][2]) - sole_z,
        stand_com_offset=_stand_com_offset(model, stand, root, legs),
        upper_com_offset=_upper_com_offset(model, data, root, legs),
    )


def _upper_com_offset(
    model: mujoco.MjModel, data: mujoco.MjData, root: int, legs: Mapping[Side, LegGeometry]
) -> FloatArray:
    """The CoM of all but the legs minus the hip-pitch joint centres' midpoint at ``qpos0``, root
    frame [m] (``data`` holds ``qpos0``'s kinematics and CoMs).
    """
    total = float(model.body_subtreemass[root])
    moment = total * data.subtree_com[root]
    mass = total
    for side in Side:
        b = int(
            model.jnt_bodyid[lookup(model, mujoco.mjtObj.mjOBJ_JOINT, contract.leg_joint(side, SAGITTAL_JOINTS[0]))]
        )
        moment = moment - model.body_subtreemass[b] * data.subtree_com[b]
        mass -= float(model.body_subtreemass[b])
    r_root = data.xmat[root].reshape(3, 3)
    hip = np.mean([leg.hip for leg in legs.values()], axis=0)
    return _frozen(r_root.T @ (moment / mass - data.xpos[root]) - hip)


def _stand_com_offset(model: mujoco.MjModel, stand: int, root: int, legs: Mapping[Side, LegGeometry]) -> FloatArray:
    """CoM minus the hip-pitch joint centres' midpoint at the ``stand`` keyframe, root frame [m]."""
    data = mujoco.MjData(model)
    data.qpos[:] = model.key_qpos[stand]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    r_root = data.xmat[root].reshape(3, 3)
    hip = np.mean([leg.hip for leg in legs.values()], axis=0)  # root frame (the hips are fixed on the root)
    return _frozen(r_root.T @ (data.subtree_com[root] - data.xpos[root]) - hip)
