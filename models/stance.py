"""The one stance solver of footplace: a whole-body pose by inverse kinematics (mink) with the CoM
and both soles where asked and the torso upright.

The solve iterates mink's differential IK as a damped Gauss-Newton method (unit time step, unit
task gains): sole frame tasks (the ``{side}_sole`` sites, position and orientation) as equality
constraints, a CoM task, an orientation task on the ``torso`` body, a posture regularisation
towards the ``stand`` keyframe and the joint limits (``ConfigurationLimit``). The posture weight is
lowered as the pose converges, so the regularisation picks the redundant posture without biasing
the targets.

``sim.build_scene`` places the robot in the plan's start stance with it, and ``controllers.ik``
starts from it when no start configuration is given. mink's ``ComTask`` reads
``data.subtree_com[1]``: the robot must be body 1 of the model (checked by
:func:`models.robot.describe_robot`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import mink
import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from models import contract
from models.errors import InvalidTarget, StanceError, StanceUnreachable, describe
from models.robot import RobotDescription, describe_robot, joints_at_limits
from planner.side import Side

FloatArray = NDArray[np.float64]

SOLVER = "daqp"  # mink's QP backend (required positional argument of solve_ik)
SOLE_COST = 10.0  # sole task weight relative to the CoM and torso tasks (1)
FALLBACK_COST = 1e3  # sole weight when the soles cannot be equality constraints for a step


@dataclass(frozen=True)
class StanceConfig:
    """Settings of :func:`solve_stance`.

    Attributes:
        position_tolerance: largest accepted sole position error, in [m].
        orientation_tolerance: largest accepted sole and torso orientation error, in [rad].
        com_tolerance: largest accepted CoM error, in [m]. Raise it to accept the nearest
            reachable CoM when the target is out of reach (the soles have priority).
        converged: errors below which iterating stops, in [m] and [rad].
        max_iterations: Gauss-Newton iterations before giving up.
        damping: mink's Levenberg-Marquardt damping on every dof (its default 1e-12 is too small
            for a floating base).
        posture_cost: initial weight of the posture task (per dof, relative to unit task costs);
            it is divided by ``posture_decay`` every iteration down to ``posture_cost_min``.
    """

    position_tolerance: float = 1e-3
    orientation_tolerance: float = 1e-3
    com_tolerance: float = 1e-3
    converged: float = 1e-7
    max_iterations: int = 200
    damping: float = 1e-3
    posture_cost: float = 1e-1
    posture_decay: float = 2.0
    posture_cost_min: float = 1e-5


@dataclass(frozen=True)
class FrameError:
    """Distance of a frame from its target: position in [m], orientation angle in [rad]."""

    position: float
    orientation: float


@dataclass(frozen=True)
class StanceResult:
    """A solved pose.

    Attributes:
        qpos: the configuration (nq,), read-only.
        com_error: distance of the CoM from its target, in [m].
        foot_errors: per foot, the sole site's error.
        torso_error: angle of the torso from its target orientation, in [rad].
        iterations: Gauss-Newton iterations used.
    """

    qpos: FloatArray
    com_error: float
    foot_errors: Mapping[Side, FrameError]
    torso_error: float
    iterations: int


def solve_stance(
    model: mujoco.MjModel,
    com: ArrayLike,
    feet: Mapping[Side, tuple[ArrayLike, ArrayLike]],
    torso_quat: ArrayLike = (1.0, 0.0, 0.0, 0.0),
    q_init: ArrayLike | None = None,
    config: StanceConfig | None = None,
    robot: RobotDescription | None = None,
) -> StanceResult:
    """Solve for a pose with the CoM at ``com`` and each sole site at its ``(position, quat)``.

    Args:
        model: a robot model or a scene holding it (naming contract: ``models/README.md``).
        com: CoM target in the world, in [m].
        feet: per foot, the sole site's position [m] and orientation (w, x, y, z).
        torso_quat: torso orientation target (w, x, y, z); upright by default.
        q_init: starting configuration; default: ``stand`` moved over the feet.
        config: tolerances and solver settings.
        robot: the model's description (built from ``model`` when not given).

    Returns:
        The pose and its residual errors.

    Raises:
        InvalidTarget: for a non-finite or malformed target, or a key that is not a Side.
        NameNotFound, ContractError: the model breaks the naming contract.
        StanceUnreachable: when the errors stay above tolerance; carries the best pose.
    """
    cfg = config or StanceConfig()
    robot = robot if robot is not None else describe_robot(model)
    com_target = _vector("com", com, 3)
    targets = {}
    for side, (p, q) in feet.items():
        if not isinstance(side, Side):
            raise InvalidTarget(describe("feet key", repr(side), "a planner.side.Side"))
        targets[side] = (_vector(f"{side.value} sole position", p, 3), _quat(f"{side.value} sole quat", q))
    if not targets:
        raise InvalidTarget(describe("feet", "no targets", "a pose per Side"))
    torso_target = _quat("torso_quat", torso_quat)
    site_ids = {side: robot.feet[side].site for side in targets}
    torso_id, root = robot.torso_body, robot.root_body
    q_stand = np.array(robot.stand_qpos)
    q0 = (
        _initial_guess(model, root, q_stand, com_target, targets, site_ids)
        if q_init is None
        else _vector("q_init", q_init, model.nq)
    )

    configuration = mink.Configuration(model, q0)
    soles, heavy = _sole_tasks(targets, SOLE_COST), _sole_tasks(targets, FALLBACK_COST)
    com_task = mink.ComTask(cost=1.0)
    com_task.set_target(com_target)
    torso_task = mink.FrameTask(contract.TORSO_BODY, "body", position_cost=0.0, orientation_cost=1.0)
    torso_task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(torso_target), np.zeros(3)))
    posture = mink.PostureTask(model, cost=cfg.posture_cost)
    posture.set_target(q_stand)
    limits: list[mink.Limit] = [mink.ConfigurationLimit(model)]

    def errors() -> tuple[float, dict[Side, tuple[float, float]], float]:
        return _errors(configuration.data, root, com_target, targets, site_ids, torso_id, torso_target)

    posture_cost, iterations = cfg.posture_cost, 0
    best = (_score(errors()), configuration.q.copy())
    while iterations < cfg.max_iterations:
        score = _score(errors())
        if score < best[0]:
            best = (score, configuration.q.copy())
        if max(score) < cfg.converged:
            break
        velocity = _ik_step(configuration, [com_task, torso_task, posture], soles, heavy, limits, cfg.damping)
        if not np.all(np.isfinite(velocity)):
            raise StanceError(describe("IK velocity", "non-finite values", "finite", "check the targets and the model"))
        configuration.integrate_inplace(velocity, 1.0)
        iterations += 1
        posture_cost = max(posture_cost / cfg.posture_decay, cfg.posture_cost_min)
        posture.set_cost(posture_cost)
    if _score(errors()) > best[0]:
        configuration.update(best[1])
    qpos = configuration.q.copy()
    qpos.setflags(write=False)
    com_error, foot, torso_error = errors()
    foot_errors = MappingProxyType({side: FrameError(p, o) for side, (p, o) in foot.items()})
    result = StanceResult(qpos, com_error, foot_errors, torso_error, iterations)
    _check_tolerances(model, result, cfg, com_target, robot)
    return result


def _check_tolerances(
    model: mujoco.MjModel, result: StanceResult, cfg: StanceConfig, com_target: FloatArray, robot: RobotDescription
) -> None:
    """Raise :class:`StanceUnreachable` when ``result`` misses a tolerance of ``cfg``."""
    feet = result.foot_errors
    bad_position = max(e.position for e in feet.values())
    bad_orientation = max(result.torso_error, *(e.orientation for e in feet.values()))
    if (
        bad_position <= cfg.position_tolerance
        and bad_orientation <= cfg.orientation_tolerance
        and result.com_error <= cfg.com_tolerance
    ):
        return
    feet_text = ", ".join(
        f"{s.value} sole {e.position * 1e3:.2f} mm / {e.orientation:.2e} rad" for s, e in feet.items()
    )
    at_limits = joints_at_limits(model, result.qpos)
    limits = f"; at their limits: {', '.join(at_limits)}" if at_limits else ""
    raise StanceUnreachable(
        describe(
            f"pose after {result.iterations} IK iterations: CoM error {result.com_error * 1e3:.2f} mm, {feet_text}, "
            f"torso {result.torso_error:.2e} rad{limits}",
            f"CoM {result.com_error:.2e} m, soles {bad_position:.2e} m, orientations {bad_orientation:.2e} rad",
            f"CoM <= {cfg.com_tolerance:g} m, soles <= {cfg.position_tolerance:g} m, "
            f"orientations <= {cfg.orientation_tolerance:g} rad",
            "the CoM or a foot may be out of the legs' reach or past a joint limit; "
            f"CoM target {com_target.round(4).tolist()}; {robot.summary()}",
        ),
        qpos=result.qpos,
        com_error=result.com_error,
        foot_errors=feet,
        joints=tuple(j.split(" = ")[0] for j in at_limits),
    )


def _sole_tasks(targets: Mapping[Side, tuple[FloatArray, FloatArray]], cost: float) -> list[mink.Task]:
    tasks: list[mink.Task] = []
    for side, (p, q) in targets.items():
        task = mink.FrameTask(contract.sole_site(side), "site", position_cost=cost, orientation_cost=cost)
        task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3(q), p))
        tasks.append(task)
    return tasks


def _score(errors: tuple[float, dict[Side, tuple[float, float]], float]) -> tuple[float, float]:
    """Soles first, then CoM and torso: (worst sole error, worst other error), compared in order."""
    com_error, feet, torso_error = errors
    return max(e for pair in feet.values() for e in pair), max(com_error, torso_error)


def _ik_step(
    configuration: mink.Configuration,
    soft: list[mink.Task],
    hard: list[mink.Task],
    heavy: list[mink.Task],
    limits: list[mink.Limit],
    damping: float,
) -> FloatArray:
    """One Gauss-Newton step with the soles as equality constraints (so an unreachable CoM never
    pulls them off their footholds); where the linearised constraints clash with the joint limits
    the soles join the objective for that step instead, with ``FALLBACK_COST``.
    """
    try:
        v = mink.solve_ik(configuration, soft, 1.0, SOLVER, damping=damping, limits=limits, constraints=hard)
    except mink.NoSolutionFound:
        v = mink.solve_ik(configuration, [*heavy, *soft], 1.0, SOLVER, damping=damping, limits=limits)
    return np.asarray(v, dtype=float)


def _errors(
    data: mujoco.MjData,
    root: int,
    com: FloatArray,
    targets: Mapping[Side, tuple[FloatArray, FloatArray]],
    site_ids: Mapping[Side, int],
    torso_id: int,
    torso_quat: FloatArray,
) -> tuple[float, dict[Side, tuple[float, float]], float]:
    com_error = float(np.linalg.norm(data.subtree_com[root] - com))
    feet = {}
    for side, (p, q) in targets.items():
        sid = site_ids[side]
        feet[side] = (float(np.linalg.norm(data.site_xpos[sid] - p)), _angle(data.site_xmat[sid], q))
    return com_error, feet, _angle(data.xmat[torso_id], torso_quat)


def _angle(xmat: FloatArray, quat: FloatArray) -> float:
    """Rotation angle between a frame (3x3 flattened) and a target orientation, in [rad]."""
    target = np.zeros(9)
    mujoco.mju_quat2Mat(target, quat)
    relative = target.reshape(3, 3).T @ np.asarray(xmat).reshape(3, 3)
    return float(math.acos(min(1.0, max(-1.0, (np.trace(relative) - 1.0) / 2.0))))


def _initial_guess(
    model: mujoco.MjModel,
    root: int,
    q_stand: FloatArray,
    com: FloatArray,
    targets: Mapping[Side, tuple[FloatArray, FloatArray]],
    site_ids: Mapping[Side, int],
) -> FloatArray:
    """``stand`` translated so that its sole midpoint and CoM height match the targets."""
    data = mujoco.MjData(model)
    data.qpos[:] = q_stand
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    feet_now = np.mean([data.site_xpos[site_ids[s]] for s in targets], axis=0)
    feet_goal = np.mean([p for p, _ in targets.values()], axis=0)
    q = q_stand.copy()
    q[0:2] += feet_goal[:2] - feet_now[:2]
    q[2] += com[2] - data.subtree_com[root][2]
    return q


def _vector(name: str, value: ArrayLike, n: int) -> FloatArray:
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidTarget(describe(name, repr(value), f"{n} numbers")) from None
    if a.shape != (n,):
        raise InvalidTarget(describe(f"{name} shape", a.shape, f"({n},)"))
    if not np.all(np.isfinite(a)):
        raise InvalidTarget(describe(name, a.tolist(), "finite values", "a NaN or Inf reached the IK target"))
    return a


def _quat(name: str, value: ArrayLike) -> FloatArray:
    q = _vector(name, value, 4)
    norm = float(np.linalg.norm(q))
    if norm < 1e-9:  # noqa: PLR2004
        raise InvalidTarget(describe(f"{name} norm", norm, "a unit quaternion (w, x, y, z)"))
    return q / norm
