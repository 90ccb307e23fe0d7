r"""Offline whole-body inverse kinematics (mink): the plan as joint trajectories.

For every plan sample t_k (the plan's own grid, 1 kHz by default) the IK finds q_k with

* CoM: ``c(q_k) = plan.trajectory.com[k]`` (mink ``ComTask``; body 1 must be the pelvis);
* both sole sites: ``T_sole,s(q_k) = (plan.trajectory.feet[s].quat[k], .position[k])``
  (mink ``FrameTask`` on the ``{side}_sole`` sites); a *swinging* sole's orientation has a low
  weight (``IKConfig.swing_orientation_cost``), so where a joint limit binds (the trailing
  ankle's dorsiflexion when a flat foot lifts vertically far behind the body) the sole pitches
  toe-down instead of the CoM or the sole position giving way: a small toe-off;
* torso upright: ``R_torso(q_k) = R_z(psi_k)``, psi_k the mean heading of the two feet (the
  x axes of the soles projected on the ground);
* joint limits (mink ``ConfigurationLimit``) on a copy of the model whose knees may not
  straighten beyond ``IKConfig.min_knee_flexion`` (a differential IK stalls at the straight-knee
  singularity and then snaps at 50 rad/s),

i.e. 3 + 12 + 3 = 18 = nv task rows, a square problem; a tiny posture task towards the
``stand`` keyframe only regularises singular configurations. Each sample is solved by a few
damped Gauss-Newton iterations (``mink.solve_ik`` + ``integrate_inplace``, dt = the sample
period) warm-started from q_{k-1}, so q(t) is continuous. Velocities and accelerations are
central differences on the configuration manifold (``mj_differentiatePos``), smoothed by a
zero-phase Gaussian filter G_sigma (sigma = ``IKConfig.smoothing_time``):

.. math::

    \dot q_{k+1/2} = (q_{k+1} \ominus q_k) / \Delta t, \quad
    \dot q = G_\sigma * \tfrac12 (\dot q_{k-1/2} + \dot q_{k+1/2}), \quad
    \ddot q = \tfrac{d}{dt} \dot q \ \text{(central differences)}

(edges held). The filter removes the kinks a joint limit puts into q(t) (the limit engages
within one sample; unfiltered, q̈ spikes to 10^4 rad/s^2); q itself is the unfiltered IK
solution. For the free joint the angular part is in the pelvis frame, as ``qvel`` is.

Reachability: after solving, every sample's residuals (CoM distance, sole position distance,
stance sole, swing sole and torso rotation angles) must stay below the :class:`IKConfig`
limits; the first sample that does not raises :class:`~controllers.errors.UnreachablePlan`
naming the step, the time, the residual, the joints at their limits and a hint.

Cost: about 0.55-0.65 s of IK per second of plan on this 2-core machine (1 kHz, up to 4
iterations per sample; most samples converge in 2).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import mink
import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d

from controllers.errors import InvalidPlan, ModelMismatch, NonFiniteValue, UnreachablePlan
from controllers.phases import step_at
from models import contract
from models.robot import RobotDescription, describe_robot, joints_at_limits
from models.stance import solve_stance
from planner.plan import Plan, frozen
from planner.rotations import matrix_from_quat
from planner.side import Side

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class IKConfig:
    """Settings of the offline IK.

    Attributes:
        solver: qpsolvers backend for mink (``"daqp"``: dense, exact, ~0.1 ms per iteration).
        com_cost: weight of the CoM task, in [1/m].
        foot_position_cost: weight of the sole position tasks, in [1/m].
        foot_orientation_cost: weight of a stance sole's orientation task, in [1/rad].
        swing_orientation_cost: weight of a swinging sole's orientation task, in [1/rad]. Low:
            a swing sole may pitch away from the plan's (terrain-parallel) orientation when a
            joint limit binds, e.g. the trailing ankle's dorsiflexion limit when a flat foot
            lifts vertically far behind the body (a small toe-off).
        torso_orientation_cost: weight of the upright-torso task, in [1/rad].
        posture_cost: weight of the posture regulariser towards ``stand``, in [1/rad]; keep it
            tiny, the other tasks already fix all 18 dofs.
        lm_damping: mink's per-task Levenberg-Marquardt damping (scales with the squared error,
            so it vanishes at convergence), dimensionless.
        damping: global damping of the IK QP, in [1/rad^2]-ish units; regularises singularities.
        max_iterations: Gauss-Newton iterations per sample (warm-started from the previous one).
        convergence_tolerance: stop iterating a sample when every residual is below, m or rad.
        min_knee_flexion: least knee flexion the IK may use, in [rad] (a tighter lower knee limit
            than the model's): keeps the legs off the straight-knee singularity, where a
            differential IK stalls and then snaps (50 rad/s spikes).
        smoothing_time: sigma of the Gaussian filter applied to q̇ before differentiating it, in [s].
        max_com_error: reachability limit on the CoM residual, in [m].
        max_foot_position_error: reachability limit on the sole position residuals, in [m].
        max_foot_orientation_error: reachability limit on a stance sole's rotation residual, in [rad].
        max_swing_orientation_error: reachability limit on a swinging sole's rotation residual, in [rad].
        max_torso_orientation_error: reachability limit on the torso rotation residual, in [rad].
    """

    solver: str = "daqp"
    com_cost: float = 10.0
    foot_position_cost: float = 10.0
    foot_orientation_cost: float = 10.0
    swing_orientation_cost: float = 0.05
    torso_orientation_cost: float = 5.0
    posture_cost: float = 1e-6
    lm_damping: float = 1e-3
    damping: float = 1e-10
    max_iterations: int = 4
    convergence_tolerance: float = 1e-9
    min_knee_flexion: float = 0.15
    smoothing_time: float = 0.01
    max_com_error: float = 1e-3
    max_foot_position_error: float = 1e-3
    max_foot_orientation_error: float = 5e-3
    max_swing_orientation_error: float = 0.3
    max_torso_orientation_error: float = 5e-3

    def __post_init__(self) -> None:
        for name in (
            "com_cost",
            "foot_position_cost",
            "foot_orientation_cost",
            "torso_orientation_cost",
            "max_com_error",
            "max_foot_position_error",
            "max_foot_orientation_error",
            "max_swing_orientation_error",
            "swing_orientation_cost",
            "max_torso_orientation_error",
            "convergence_tolerance",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"IKConfig.{name} must be a finite number > 0, got {value!r}")
        if self.max_iterations < 1:
            raise ValueError(f"IKConfig.max_iterations must be >= 1, got {self.max_iterations!r}")


@dataclass(frozen=True)
class IKResiduals:
    """Per-sample residuals of the solved IK (all shape (N,)).

    Attributes:
        com: ‖c(q) - c_ref‖, in [m].
        foot_position: per side ‖p_sole(q) - p_ref‖, in [m].
        foot_orientation: per side the angle of R_refᵀ R_sole(q), in [rad].
        torso_orientation: the angle of R_refᵀ R_torso(q), in [rad].
    """

    com: FloatArray
    foot_position: Mapping[Side, FloatArray]
    foot_orientation: Mapping[Side, FloatArray]
    torso_orientation: FloatArray

    def worst(self) -> dict[str, float]:
        """The maximum of every residual, keyed like the :class:`UnreachablePlan` quantity."""
        out = {"com": float(self.com.max()), "torso orientation": float(self.torso_orientation.max())}
        for side in Side:
            out[f"{side.value} foot position"] = float(self.foot_position[side].max())
            out[f"{side.value} foot orientation"] = float(self.foot_orientation[side].max())
        return out


@dataclass(frozen=True)
class JointTrajectory:
    """The plan as a joint trajectory, sampled on the plan's grid.

    Attributes:
        t: (N,) sample times, plan time, in [s].
        q: (N, nq) configurations (free joint position in [m], quaternion (w, x, y, z), joints in [rad]).
        qd: (N, nv) velocities (free joint: world linear [m/s], pelvis-frame angular [rad/s]).
        qdd: (N, nv) accelerations, same frames, in [m/s^2] and [rad/s^2].
        residuals: per-sample IK residuals.
        sole_quat: per side (N, 4) the sole orientation the IK reached (w, x, y, z); equals the
            plan's in stance, may pitch away from it in swing (see ``IKConfig.swing_orientation_cost``).
        iterations: (N,) Gauss-Newton iterations spent per sample.
        solve_time: wall time of :func:`solve_plan`, in [s].
    """

    t: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    residuals: IKResiduals
    sole_quat: Mapping[Side, FloatArray]
    iterations: NDArray[np.int_]
    solve_time: float

    @property
    def dt(self) -> float:
        """Sample period, in [s]."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    def index(self, t: float) -> int:
        """Index of the sample nearest to ``t``, clamped to the trajectory."""
        if len(self.t) < 2:  # noqa: PLR2004
            return 0
        return int(min(max(round((t - float(self.t[0])) / self.dt), 0), len(self.t) - 1))


class _Tasks:
    """mink tasks built once; targets updated per sample."""

    def __init__(self, model: mujoco.MjModel, config: IKConfig, q_posture: FloatArray):
        self.config = config
        self.feet = {
            side: mink.FrameTask(
                contract.sole_site(side),
                "site",
                position_cost=config.foot_position_cost,
                orientation_cost=config.foot_orientation_cost,
                lm_damping=config.lm_damping,
            )
            for side in Side
        }
        self.com = mink.ComTask(cost=config.com_cost)
        self.torso = mink.FrameTask(
            contract.TORSO_BODY,
            "body",
            position_cost=0.0,
            orientation_cost=config.torso_orientation_cost,
            lm_damping=config.lm_damping,
        )
        self.posture = mink.PostureTask(model, cost=config.posture_cost)
        self.posture.set_target(q_posture)
        self.all = [*self.feet.values(), self.com, self.torso, self.posture]
        self.limits = [mink.ConfigurationLimit(model)]


@dataclass(frozen=True)
class _Target:
    com: FloatArray
    foot_position: Mapping[Side, FloatArray]
    foot_rotation: Mapping[Side, FloatArray]
    torso_rotation: FloatArray
    stance: Mapping[Side, bool]


@dataclass(frozen=True)
class _Residual:
    com: float
    position: Mapping[Side, float]
    rotation: Mapping[Side, float]
    torso: float

    def largest(self) -> float:
        return max(self.com, self.torso, *self.position.values(), *self.rotation.values())


def _heading(r: FloatArray) -> float:
    """Yaw of a frame's x axis projected on the ground, in [rad]."""
    return math.atan2(float(r[1, 0]), float(r[0, 0]))


def upright(rotations: list[FloatArray]) -> FloatArray:
    """R_z(psi) with psi the circular mean heading of ``rotations`` (foot frames)."""
    psi = [_heading(r) for r in rotations]
    mean = math.atan2(sum(math.sin(p) for p in psi), sum(math.cos(p) for p in psi))
    c, s = math.cos(mean), math.sin(mean)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rotation_angle(r_ref: FloatArray, r: FloatArray) -> float:
    return float(np.arccos(np.clip((np.trace(r_ref.T @ r) - 1.0) / 2.0, -1.0, 1.0)))


def _set_targets(tasks: _Tasks, target: _Target, where: str) -> None:
    values = [target.com, target.torso_rotation, *target.foot_position.values(), *target.foot_rotation.values()]
    if not all(np.all(np.isfinite(v)) for v in values):
        raise NonFiniteValue(
            f"IK target at {where} is not finite: com={target.com}, feet={dict(target.foot_position)}; "
            "hint: the plan's trajectory contains NaN/inf samples"
        )
    tasks.com.set_target(target.com)
    tasks.torso.set_target(
        mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(target.torso_rotation), np.zeros(3))
    )
    for side, task in tasks.feet.items():
        rot = mink.SO3.from_matrix(target.foot_rotation[side])
        task.set_target(mink.SE3.from_rotation_and_translation(rot, target.foot_position[side]))
        cost = tasks.config.foot_orientation_cost if target.stance[side] else tasks.config.swing_orientation_cost
        task.set_orientation_cost(cost)


def _residuals(cfg: mink.Configuration, robot: RobotDescription, target: _Target) -> _Residual:
    d = cfg.data
    sites = {s: robot.feet[s].site for s in Side}
    return _Residual(
        com=float(np.linalg.norm(d.subtree_com[robot.root_body] - target.com)),
        position={s: float(np.linalg.norm(d.site_xpos[sites[s]] - target.foot_position[s])) for s in Side},
        rotation={s: _rotation_angle(target.foot_rotation[s], d.site_xmat[sites[s]].reshape(3, 3)) for s in Side},
        torso=_rotation_angle(target.torso_rotation, d.xmat[robot.torso_body].reshape(3, 3)),
    )


def _iterate(
    cfg: mink.Configuration,
    tasks: _Tasks,
    robot: RobotDescription,
    target: _Target,
    config: IKConfig,
    dt: float,
    iterations: int,
    where: str,
) -> tuple[int, _Residual]:
    res = _residuals(cfg, robot, target)
    for it in range(iterations):
        if res.largest() < config.convergence_tolerance:
            return it, res
        v = mink.solve_ik(cfg, tasks.all, dt, config.solver, damping=config.damping, limits=tasks.limits)
        if not np.all(np.isfinite(v)):
            raise NonFiniteValue(
                f"IK produced a non-finite velocity at {where}: {v}; hint: check the model and the IK damping"
            )
        cfg.integrate_inplace(v, dt)
        res = _residuals(cfg, robot, target)
    return iterations, res


def _ik_model(model: mujoco.MjModel, robot: RobotDescription, config: IKConfig) -> mujoco.MjModel:
    """A copy of ``model`` whose knee ranges start at ``config.min_knee_flexion``."""
    out = copy.deepcopy(model)
    for j in robot.knee_joints.values():
        out.jnt_range[j, 0] = max(float(out.jnt_range[j, 0]), config.min_knee_flexion)
    return out


def _check_plan(plan: Plan) -> None:
    if not plan.complete or plan.trajectory is None or plan.start is None or len(plan.footholds) < 2:  # noqa: PLR2004
        raise InvalidPlan(
            f"plan {plan.spec.name!r} is not walkable: complete={plan.complete}, failure={plan.failure!r}, "
            f"trajectory={'present' if plan.trajectory is not None else 'missing'}; hint: fix the planner error first"
        )


_HIGH_SHARE = 0.5  # a CoM residual mostly "below the target" means legs too short


def _unreachable(
    plan: Plan,
    robot: RobotDescription,
    t: float,
    quantity: str,
    value: float,
    limit: float,
    at_limits: list[str],
    com_low: float,
) -> UnreachablePlan:
    step, phase = step_at(plan, t)
    where = "the start stance" if step is None and t <= plan.duration / 2 else f"step {step}"
    legs = f"legs {robot.leg_length:.3f} m hip to sole, CoM {robot.straight_com_height:.3f} m with straight legs"
    if com_low > _HIGH_SHARE * value:
        hint = (
            f"the CoM stays {com_low:.3f} m below its target: the legs ({legs}) are too short for it: "
            "lower com_height or shorten step_length"
        )
    elif at_limits:
        hint = (
            "the pose needs a joint beyond its range (a deep crouch bends the trailing ankle past its "
            "dorsiflexion limit): raise com_height towards the standing CoM height or shorten step_length"
        )
    else:
        hint = f"the CoM and feet targets are inconsistent with the leg geometry ({legs})"
    extra = f" with {', '.join(at_limits)} at its limit" if at_limits else ""
    return UnreachablePlan(
        f"plan {plan.spec.name!r} is unreachable at t = {t:.3f} s ({where}; {phase}): IK {quantity} residual "
        f"{value:.4g} exceeds {limit:.4g}{extra}; hint: {hint}",
        step=step,
        time=t,
        quantity=quantity,
        value=value,
        limit=limit,
        joints=tuple(j.split(" = ")[0] for j in at_limits),
    )


def _check_reach(
    plan: Plan,
    robot: RobotDescription,
    config: IKConfig,
    t: float,
    res: _Residual,
    cfg: mink.Configuration,
    target: _Target,
) -> None:
    com_low = float(target.com[2] - cfg.data.subtree_com[robot.root_body][2])
    checks = [
        ("com", res.com, config.max_com_error),
        ("torso orientation", res.torso, config.max_torso_orientation_error),
    ]
    for side in Side:
        rot_limit = config.max_foot_orientation_error if target.stance[side] else config.max_swing_orientation_error
        checks.append((f"{side.value} foot position", res.position[side], config.max_foot_position_error))
        checks.append((f"{side.value} foot orientation", res.rotation[side], rot_limit))
    for quantity, value, limit in checks:
        if value > limit:
            raise _unreachable(plan, robot, t, quantity, value, limit, joints_at_limits(cfg.model, cfg.q), com_low)


def _sample_target(plan: Plan, k: int) -> _Target:
    tr = plan.trajectory
    assert tr is not None  # narrowed by _check_plan
    rot = {s: matrix_from_quat(tr.feet[s].quat[k]) for s in Side}
    return _Target(
        com=np.asarray(tr.com[k], dtype=float),
        foot_position={s: np.asarray(tr.feet[s].position[k], dtype=float) for s in Side},
        foot_rotation=rot,
        torso_rotation=upright(list(rot.values())),
        stance={s: bool(tr.feet[s].contact[k]) for s in Side},
    )


def _quat_of(xmat: FloatArray) -> FloatArray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(xmat, dtype=float).ravel())
    return q


def differentiate(
    model: mujoco.MjModel, q: FloatArray, dt: float, smoothing_time: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """Velocities and accelerations of a configuration sequence (module docstring).

    Args:
        model: the model ``q`` belongs to.
        q: (N, nq) configurations sampled every ``dt``.
        dt: sample period, in [s].
        smoothing_time: sigma of the Gaussian filter on q̇, in [s] (0: plain central differences).

    Returns:
        (qd, qdd), both (N, nv).
    """
    n = len(q)
    qd = np.zeros((n, model.nv))
    if n < 2:  # noqa: PLR2004
        return qd, np.zeros((n, model.nv))
    half = np.zeros((n - 1, model.nv))
    for k in range(n - 1):
        mujoco.mj_differentiatePos(model, half[k], dt, q[k], q[k + 1])
    qd[1:-1] = 0.5 * (half[:-1] + half[1:])
    qd[0], qd[-1] = half[0], half[-1]
    if smoothing_time > 0:
        qd = gaussian_filter1d(qd, smoothing_time / dt, axis=0, mode="nearest")
    qdd = np.gradient(qd, dt, axis=0)
    return qd, qdd


def _start_configuration(model: mujoco.MjModel, q_start: NDArray[np.floating]) -> FloatArray:
    q = np.array(q_start, dtype=float).reshape(-1)
    if q.shape != (model.nq,):
        raise ModelMismatch(
            f"q_start has {q.size} entries, the model's qpos has {model.nq}; hint: pass scene.data.qpos of this model"
        )
    if not np.all(np.isfinite(q)):
        raise NonFiniteValue(f"q_start is not finite: {q}; hint: pass the scene's initial qpos")
    return q


def solve_plan(
    model: mujoco.MjModel,
    plan: Plan,
    config: IKConfig | None = None,
    q_start: NDArray[np.floating] | None = None,
    robot: RobotDescription | None = None,
) -> JointTrajectory:
    """Joint trajectories (q, q̇, q̈) tracking the whole plan; see the module docstring.

    Args:
        model: the biped (or a scene containing it as body 1 onwards).
        plan: a complete plan with its trajectory.
        config: IK settings.
        q_start: the configuration the robot starts in, e.g. the initial ``qpos`` of the
            :class:`sim.scene.Scene` the plan will be walked in (so the simulation starts in its
            own start state, sole contacts included, and the IK does not solve the start stance
            a second time); the first sample is solved from it. Default: the plan's start stance
            solved by :func:`models.solve_stance`.
        robot: the model's robot description (default: :func:`models.describe_robot` of ``model``).

    Returns:
        The frozen :class:`JointTrajectory` on the plan's time grid.

    Raises:
        InvalidPlan: partial plan or missing trajectory.
        NonFiniteValue: a non-finite target or ``q_start``, or mink returned a non-finite velocity.
        ModelMismatch: ``q_start`` does not have the model's nq entries.
        UnreachablePlan: some sample's residual exceeds its limit (names the step and time).
        models.StanceUnreachable: without ``q_start``, the start stance is out of reach.
    """
    config = config or IKConfig()
    started = time.perf_counter()
    robot = robot if robot is not None else describe_robot(model)
    _check_plan(plan)
    tr = plan.trajectory
    assert tr is not None  # narrowed by _check_plan
    n = len(tr.t)
    if q_start is None:
        com_rest, feet = plan.start_targets()
        q_start = np.array(solve_stance(model, com_rest, feet, robot=robot).qpos)
    else:
        q_start = _start_configuration(model, q_start)
    ik_model = _ik_model(model, robot, config)
    cfg = mink.Configuration(ik_model, q_start)
    tasks = _Tasks(ik_model, config, np.array(robot.stand_qpos))
    q = np.empty((n, model.nq))
    iters = np.zeros(n, dtype=int)
    com = np.empty(n)
    torso = np.empty(n)
    pos = {s: np.empty(n) for s in Side}
    rot = {s: np.empty(n) for s in Side}
    sole_quat = {s: np.empty((n, 4)) for s in Side}
    for k in range(n):
        where = f"t = {tr.t[k]:.3f} s (sample {k})"
        target = _sample_target(plan, k)
        _set_targets(tasks, target, where)
        iters[k], res = _iterate(cfg, tasks, robot, target, config, tr.dt, config.max_iterations, where)
        _check_reach(plan, robot, config, float(tr.t[k]), res, cfg, target)
        q[k] = cfg.q
        com[k], torso[k] = res.com, res.torso
        for s in Side:
            pos[s][k], rot[s][k] = res.position[s], res.rotation[s]
            sole_quat[s][k] = _quat_of(cfg.data.site_xmat[robot.feet[s].site])
    qd, qdd = differentiate(model, q, tr.dt, config.smoothing_time)
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        bad = int(np.argmax(~np.all(np.isfinite(qd), axis=1) | ~np.all(np.isfinite(qdd), axis=1)))
        raise NonFiniteValue(f"IK joint velocity/acceleration not finite at t = {tr.t[bad]:.3f} s (sample {bad})")
    residuals = IKResiduals(
        com=frozen(com),
        foot_position=MappingProxyType({s: frozen(pos[s]) for s in Side}),
        foot_orientation=MappingProxyType({s: frozen(rot[s]) for s in Side}),
        torso_orientation=frozen(torso),
    )
    iters.setflags(write=False)
    return JointTrajectory(
        t=frozen(tr.t),
        q=frozen(q),
        qd=frozen(qd),
        qdd=frozen(qdd),
        residuals=residuals,
        sole_quat=MappingProxyType({s: frozen(sole_quat[s]) for s in Side}),
        iterations=iters,
        solve_time=time.perf_counter() - started,
    )
