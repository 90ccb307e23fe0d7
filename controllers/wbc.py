r"""The whole-body controller: an OSQP inverse-dynamics QP with contact wrenches, every tick.

See :class:`WholeBodyController` for the exact problem. Per tick (``compute(data)``), with the
state at ``data.time`` (plan time): refresh MuJoCo's derived quantities (``mj_forward``, unless
the caller ran ``mj_step1``), update the contact schedule from the sensed contacts, build the QP
from the model's Jacobians, mass matrix and bias forces, solve it (one persistent OSQP solver,
fixed sparsity, warm started) and turn the solution into joint torques; a tick whose solve
failed goes through the failure policy (:mod:`controllers.policy`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import mujoco
import numpy as np
from numpy.typing import NDArray

from controllers.clock import ClockConfig, PlanClock
from controllers.contacts import (
    CONTACT_VARIABLES,
    CORNERS,
    FORCE_DIM,
    PYRAMID_ROWS,
    ContactSensor,
    edge_tangential_map,
    local_wrench_map,
    pyramid_matrix,
    shared_tangential_map,
    wrench_matrix,
)
from controllers.dynamic_filter import MAX_PASSES
from controllers.errors import InvalidPlan
from controllers.ik import JointTrajectory
from controllers.policy import MODE_SAFE, FailurePolicy, FailurePolicyConfig, TickFailure
from controllers.qp_backend import STATUS_NON_FINITE, QPSettings, QPSolution, SparseQP
from controllers.qp_fallback import STAGE_NONE, FallbackConfig, FallbackResult, QPFallback
from controllers.references import SIDES, build_references
from controllers.schedule import ContactSchedule, FootPhase, ScheduleConfig
from controllers.step_adjust import LATERAL, SAGITTAL, Replan, StepAdjustConfig, StepAdjuster
from controllers.tasks import PDGains, jacobian_rate_product, orientation_error
from models.contract import CORNERS as CONTACT_CORNERS
from models.contract import FREE_DOFS, HEEL_CORNERS, TOE_CORNERS
from models.robot import RobotDescription, describe_robot
from planner.body import REFERENCE_BODY
from planner.plan import ContactMode, Foothold, Plan
from planner.rotations import matrix_from_quat
from planner.side import Side

FloatArray = NDArray[np.float64]

FREE_QPOS = 7  # qpos entries of the floating base (position + quaternion)
WRENCH = 6  # rows of a 6-D sole task / constraint
NV_CONTACT = CONTACT_VARIABLES  # contact variables per foot
_TASK_ROWS_FIXED = 9  # CoM (3) + angular momentum (3) + torso orientation (3)
MAX_RETIME = 50.0  # 1/s, WBCConfig.retime's largest value (a 20 ms time constant)
MAX_REPLAN_GAIN = 2.0  # WBCConfig.lateral_replan's and sagittal_replan's largest (twice the Eq. 18 correction)
_FD_MAX_DT = 5e-3  # s, longest tick gap over which Jacobians are finite-differenced
_TORQUE_TOLERANCE = 1e-3  # share of the torque range a solution may exceed before it is rejected
_LOADED = 0.5  # share of min_normal_force above which a QP corner force counts as loaded
_MOMENT_ARM = 0.1  # m, scale of the yaw-moment variable (about the sole half length)
_STRUCTURAL = 1e-12  # |entry| below which a constant matrix entry is structurally zero
# Corner sensing (WBCConfig.corner_sensing): the fewest touching corners a foot is restricted to; with
# fewer it pushes on all four. Measured on flat, 10 mm of unknown terrain noise (correlation 0.05 m,
# touchdown at 0.25 m/s): restricted down to a single corner, seeds 1 and 3 fell at steps 2 and 4;
# down to two, both walked, with 2 and 0 slip events (8 and 3 without corner sensing).
MIN_SENSED_CORNERS = 2


REFERENCE_WEIGHT = 70.0 * 9.81  # [N] models/biped's weight, for which the weights below were chosen
REFERENCE_LEG = REFERENCE_BODY.leg_length  # [m] its leg length, hip to sole
LEG_ROUNDING = 6  # decimals (1 um) of the leg length in the moment scale (makes models/biped's exactly 1)


@dataclass(frozen=True)
class _RollMaps:
    """A line contact's constant maps (:meth:`WholeBodyController._prepare_rolling`)."""

    corner_map: FloatArray  # (12, 7) K_e S_v
    friction: FloatArray  # (32, 7) its friction rows
    cost: FloatArray  # (7, 7) its contact cost block
    mid: FloatArray  # (3,) the edge midpoint in the sole frame
    on: NDArray[np.bool_]  # (4,) corners on the edge


@dataclass(frozen=True)
class _SubsetMaps:
    """A flat sole's contact on some of its corners (:meth:`WholeBodyController._prepare_subsets`)."""

    corner_map: FloatArray  # (12, 7) K_e S_v: the shear and yaw shared by the corners on
    friction: FloatArray  # (32, 7) its friction rows
    wrench: FloatArray  # (6, 7) E_e S_v, the local wrench about the sole site
    cost: FloatArray  # (7, 7) its contact cost block (tilting moment about the corners' centroid)
    on: NDArray[np.bool_]  # (4,) the corners that push
    pull: FloatArray  # (4,) each corner's normal-force pull, in multiples of the four-corner one (4/n or 0)


@dataclass(frozen=True)
class WBCWeights:
    """Cost weights of the QP (see :class:`WholeBodyController`), each per squared SI unit of
    its residual, chosen for ``models/biped`` (70 kg, 0.97 m legs).

    For another robot the controller applies :meth:`for_robot`: the weights on forces scale by
    (W_ref / W)^2 and those on moments by (W_ref L_ref / (W L))^2 (W the robot's weight, L its leg
    length), so that the cost compares forces as shares of the weight and moments as shares of
    weight times size, as the motion tasks (accelerations) already are. Without it the QP's
    trade-offs depend on the robot's mass: measured on ``models/biped_160`` (55 kg, 0.848 m legs)
    on exact terrain, the friction margin p05 of ``convex`` was 0.19 with the 70 kg weights and 0.27
    with the scaled ones (``flat`` 0.24 and 0.29; ``models/biped``: 0.245 and 0.282, unchanged,
    every factor being exactly 1 for it).

    Attributes:
        com: CoM acceleration task in single support (``com_rockers`` on rockers), per
            (m/s^2)^2. 10: a stiffer CoM task pushes the CoPs to the sole edges, and the
            friction margin p05 of the lightly loaded corners fell to 0.03-0.18 on ``flat`` and
            ``convex`` (measured again with solref 0.002 and 20: ``convex`` 0.136,
            ``heel_toe`` ``inclined_rises`` walked today's way 0.061 against 0.19).
        com_rockers: the same in every single support of a plan that walks on rockers
            (``reach.rockers``: the pivot on the heel edge, then the sole, then the toe edge),
            per (m/s^2)^2. Higher (20): an edge has no CoP room, the angular momentum task is
            cheap, and at 10 the QP fell short of the planned lateral CoM acceleration by
            0.3-0.4 m/s^2 on stance toe rockers whose swing leg asks a yaw moment of 26-36 N m
            (``heel_toe`` ``inclined`` seed 3, 0.6 m steps). Measured with contact solref 0.002
            (``python -m experiments.heel_toe``, ``inclined``): 10 in single support, seed 3
            drifted 47 mm sideways after the 0.2 m pit of footholds 22-23 and fell in the stop
            (seeds 1, 2 and 4 met every target); 20 only while the stance sole is on an edge,
            seed 2 fell at 3.90 s and seed 3 at 20.58 s (the weight switching inside a single
            support); 20 in every single support, seeds 1-4 meet every target.
        com_double_support: the same with both feet in stance. Higher (100): with the CoPs held
            near the sole centres (``moment``) and a cheap angular momentum task, two feet can
            produce the commanded CoM acceleration only in a plane, and at 10 the QP gave up
            ~0.35 m/s^2 of it and let the torso tilt instead; on the 10 deg slope the start
            stance then left the CoM 9 mm behind and to the side at lift-off, and the walk fell
            for double_support_fraction <= 0.2 (measured: 0, 0.1, 0.2 fell; 0.5 a failed QP at
            the first lift-off).
        angular_momentum: centroidal angular momentum rate task, per (N m)^2.
        torso: torso angular acceleration task, per (rad/s^2)^2. Low (0.2, against 10 for the
            CoM): the swing leg's angular momentum about the CoM needs up to 0.15-0.26 m of CoP
            offset (inverse dynamics of the IK trajectory, 0.3 m steps), more than the sole
            has; a low weight lets the heavy torso pitch and roll a little to absorb it (a hip
            strategy) instead of the CoM leaving the plan, and keeps the slope walkable.
        swing_position: swing sole linear acceleration task, per (m/s^2)^2.
        swing_orientation: swing sole angular acceleration task, per (rad/s^2)^2.
        posture: joint acceleration task towards the IK trajectory, per (rad/s^2)^2.
        qdd: regularisation of all accelerations, per (unit/s^2)^2.
        normal_force: regularisation of each corner's normal force towards an equal share of the
            planned load m (g + c̈*_z) / (4 n_stance), per N^2; it also fixes the split of the
            normal forces that does not change the wrench (the minimum-norm split, as MuJoCo's).
        internal_force: regularisation of the corner normal forces' internal mode
            n = (1, -1, -1, 1)/2 (front-left, front-right, back-left, back-right), which changes
            neither the wrench nor the motion: it makes the split unique (MuJoCo's minimum-norm
            split has none of it) and the QP well conditioned for ADMM, per N^2.
        tangential_force: regularisation of a foot's tangential force, per N^2.
        moment: regularisation of a foot's tilting moments (CoP away from the sole centre), per
            (N m)^2. 8e-4 keeps the CoPs nearer the sole centres where a task allows it: a corner
            that carries little load still gets a full share of the shear (see
            :mod:`controllers.contacts`), so off-centre CoPs cost friction margin on tilted soles.
        yaw_moment: regularisation of a foot's yaw moment, per (N m)^2.
        unload: extra weight on every wrench component of a stance foot about to lift, per
            N^2 or (N m)^2, ramped in linearly over ``WBCConfig.unload_time`` before lift-off.
    """

    com: float = 10.0
    com_rockers: float = 20.0
    com_double_support: float = 100.0
    angular_momentum: float = 0.002
    torso: float = 0.2
    swing_position: float = 10.0
    swing_orientation: float = 2.0
    posture: float = 0.2
    qdd: float = 1e-4
    normal_force: float = 1e-6
    internal_force: float = 3e-4
    tangential_force: float = 1e-4
    moment: float = 8e-4
    yaw_moment: float = 1e-3
    unload: float = 1e-3

    def for_robot(self, weight: float, leg_length: float) -> WBCWeights:
        """These weights for a robot of ``weight`` [N] and ``leg_length`` [m] (class docstring)."""
        force = (REFERENCE_WEIGHT / weight) ** 2
        moment = (REFERENCE_WEIGHT * REFERENCE_LEG / (weight * round(leg_length, LEG_ROUNDING))) ** 2
        return replace(
            self,
            normal_force=self.normal_force * force,
            internal_force=self.internal_force * force,
            tangential_force=self.tangential_force * force,
            unload=self.unload * force,
            moment=self.moment * moment,
            yaw_moment=self.yaw_moment * moment,
            angular_momentum=self.angular_momentum * moment,
        )


@dataclass(frozen=True)
class WBCConfig:
    """Settings of :class:`WholeBodyController`.

    Attributes:
        friction_safety: mu_qp = friction_safety * terrain mu, in (0, 1]. 0.7: with the 8-sided
            pyramid every QP corner force keeps a cone margin of at least 0.3 and a shear along
            any direction up to 0.65 mu (the 4-sided pyramid at 0.6 allowed only 0.42 mu along
            the sole axes, which the 10 deg slope's 0.18 mu of standing shear plus the walking
            shear on lightly loaded corners exceeds).
        friction_hard: 0 (the default): the pyramid at ``friction_safety`` is a hard constraint.
            Otherwise, in (friction_safety, 1]: the hard pyramid is at friction_hard · mu and the
            one at friction_safety · mu becomes soft: each corner's shear may exceed it by a slack
            s_i >= 0 (the same on its 8 facets, at most (friction_hard - friction_safety) mu
            cos(pi/8) f_n,i), costing ``friction_slack_weight`` s_i^2: an infeasible demand then
            uses friction the margin held back instead of failing the QP or the motion.
        friction_slack_weight: cost of the soft pyramid's slack, per N^2.
        min_normal_force: least normal force per corner of a stance foot, in [N].
        max_normal_force: largest normal force per corner, in [N].
        com_gains: CoM PD gains (on plan CoM position and velocity).
        torso_gains: torso orientation PD gains (towards the IK's upright pelvis).
        swing_gains: swing sole PD gains (position and orientation).
        posture_gains: joint PD gains towards the IK trajectory.
        angular_momentum_damping: k_L of the task L̇ = L̇* + k_L (L* - L), in [1/s].
        stance_damping: k_v of the stance rows J a + J_dot v = -k_v v (6-D sole velocity), in [1/s].
        unload_time: wrench-weight ramp before a planned lift-off, in [s].
        late_descent_speed: a late swing foot's target moves down along the foothold normal at
            this speed after its planned landing time, in [m/s]; at the plan's
            ``swing.touchdown_speed`` when that is higher (the foot keeps descending as it arrived).
        lateral_replan: gain of the lateral foothold replanning from the measured CoM state
            (:mod:`controllers.step_adjust`): 0 (the default) plays the plan's footholds, 1 solves
            Eq. 18's condition again from the measured state, in [0, 2].
        sagittal_replan: gain of the sagittal foothold replanning (the same condition on the
            sagittal deviation: the next apex velocity restored after a push), in [0, 2]; 0 (the
            default) plays the plan's sagittal footholds.
        step_adjust: the replanning's other settings.
        retime: gain k of the plan's clock re-timed from the measured sagittal CoM
            (:mod:`controllers.clock`), in [1/s], in [0, 50]; 0 (the default) plays the plan by the
            simulation clock.
        clock: the re-timed clock's other settings.
        corner_sensing: 0 (the default): a flat stance foot's QP forces act at all four sole
            corners. 1: in double support, only at the corners whose contact switches
            (``ContactSensor.corners``) have closed within ``corner_release``, while at least
            ``MIN_SENSED_CORNERS`` (2) have (all four otherwise, and always in single support):
            a rigid four-corner sole on uneven ground stands on three corners, and a CoP the QP
            places over the fourth tips it onto the other diagonal (the rocking and slipping of
            the feet on bumps in double support, issue 12 §1).
        corner_release: how long a corner counts as touching after its switch opens, in [s] (a
            soft contact flickers while it carries load).
        qp_fallback: 1 (the default): a failed OSQP solve is solved again by
            :mod:`controllers.qp_fallback`, exactly (DAQP) and, if infeasible, with the stance
            soles' no-acceleration rows relaxed (slack costed ``fallback.slack_weight``; dynamics,
            torque limits and friction stay hard), so a walk ends only when physics does. 0: a
            failed OSQP solve fails the tick (the policy holds the last torques). The default
            since the 2 ms contact: ``inclined_rises`` seed 2 at ds 0.25 had 4 failed ticks at a
            lift-off (OSQP at its 2000 iterations), none with the fallback (5 exact ticks).
        fallback: the fallback's settings.
        dynamic_filter: IK passes along the plan's CoM corrected by the dynamic filter
            (:mod:`controllers.dynamic_filter`: the whole body's ZMP, not the point mass's, on the
            plan's pivot), in [0, MAX_PASSES]; 0 (the default) tracks the plan's CoM. The walk's
            driver runs the filter (:func:`experiments.episode.tracked`); the controller tracks
            the plan it is given.
        refresh_kinematics: run ``mj_forward`` at the start of ``compute``. Needed after
            ``mj_step`` (whose derived quantities belong to the state before the step); turn it
            off when the caller runs ``mj_step1`` before ``compute`` and ``mj_step2`` after.
        weights: cost weights.
        qp: OSQP settings.
        schedule: touchdown handling.
        policy: failure handling.
    """

    friction_safety: float = 0.7
    friction_hard: float = 0.0
    friction_slack_weight: float = 0.01
    min_normal_force: float = 5.0
    max_normal_force: float = 1500.0
    com_gains: PDGains = field(default_factory=lambda: PDGains.critical(8.0))
    torso_gains: PDGains = field(default_factory=lambda: PDGains.critical(15.0))
    swing_gains: PDGains = field(default_factory=lambda: PDGains.critical(25.0))
    posture_gains: PDGains = field(default_factory=lambda: PDGains.critical(12.0))
    angular_momentum_damping: float = 5.0
    stance_damping: float = 10.0
    unload_time: float = 0.06
    late_descent_speed: float = 0.1
    lateral_replan: float = 0.0
    sagittal_replan: float = 0.0
    step_adjust: StepAdjustConfig = field(default_factory=StepAdjustConfig)
    retime: float = 0.0
    clock: ClockConfig = field(default_factory=ClockConfig)
    corner_sensing: int = 0
    corner_release: float = 0.005
    qp_fallback: int = 1
    fallback: FallbackConfig = field(default_factory=FallbackConfig)
    dynamic_filter: int = 0
    refresh_kinematics: bool = True
    weights: WBCWeights = field(default_factory=WBCWeights)
    qp: QPSettings = field(default_factory=QPSettings)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    policy: FailurePolicyConfig = field(default_factory=FailurePolicyConfig)

    def __post_init__(self) -> None:
        if not (0 < self.friction_safety <= 1):
            raise ValueError(f"WBCConfig.friction_safety must be in (0, 1], got {self.friction_safety!r}")
        if self.friction_hard != 0.0 and not (self.friction_safety < self.friction_hard <= 1):
            raise ValueError(
                f"WBCConfig.friction_hard must be 0 (off) or in (friction_safety = {self.friction_safety!r}, 1], "
                f"got {self.friction_hard!r}"
            )
        if not (math.isfinite(self.friction_slack_weight) and self.friction_slack_weight > 0):
            raise ValueError(
                f"WBCConfig.friction_slack_weight must be finite and > 0, got {self.friction_slack_weight!r}"
            )
        if not (0 <= self.min_normal_force < self.max_normal_force < math.inf):
            raise ValueError(
                f"WBCConfig needs 0 <= min_normal_force < max_normal_force < inf, got "
                f"{self.min_normal_force!r}, {self.max_normal_force!r}"
            )
        for name in ("lateral_replan", "sagittal_replan"):
            gain = getattr(self, name)
            if not (0.0 <= gain <= MAX_REPLAN_GAIN):
                raise ValueError(
                    f"WBCConfig.{name} must be in [0, {MAX_REPLAN_GAIN:g}], got {gain!r}; "
                    "hint: 0 plays the plan's footholds, 1 is the full Eq. 18 correction"
                )
        if not (math.isfinite(self.retime) and 0.0 <= self.retime <= MAX_RETIME):
            raise ValueError(
                f"WBCConfig.retime must be in [0, {MAX_RETIME:g}] 1/s, got {self.retime!r}; "
                "hint: 0 plays the plan by the clock, 5 re-times it with a 0.2 s time constant"
            )
        if self.retime > 0 and self.sagittal_replan > 0:
            raise ValueError(
                "WBCConfig: retime and sagittal_replan cannot both be on (measured on slope: with both at their "
                "tested values the walk fails before any push); hint: use one of them"
            )
        if isinstance(self.qp_fallback, bool) or self.qp_fallback not in (0, 1):
            raise ValueError(
                f"WBCConfig.qp_fallback must be 0 or 1, got {self.qp_fallback!r}; "
                "hint: 1 solves a failed tick again with DAQP, relaxing the stance rows if infeasible"
            )
        if isinstance(self.dynamic_filter, bool) or self.dynamic_filter not in range(MAX_PASSES + 1):
            raise ValueError(
                f"WBCConfig.dynamic_filter must be an integer in [0, {MAX_PASSES}], got {self.dynamic_filter!r}; "
                "hint: 1 corrects the plan's CoM once for the whole body's angular momentum"
            )
        if isinstance(self.corner_sensing, bool) or self.corner_sensing not in (0, 1):
            raise ValueError(
                f"WBCConfig.corner_sensing must be 0 or 1, got {self.corner_sensing!r}; "
                "hint: 1 puts a flat stance foot's QP forces on its touching corners only"
            )
        for name in (
            "angular_momentum_damping",
            "stance_damping",
            "unload_time",
            "late_descent_speed",
            "corner_release",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"WBCConfig.{name} must be finite and >= 0, got {value!r}")


@dataclass(frozen=True)
class QPStats:
    """One solve's log record (no solution vector).

    Attributes:
        status: OSQP status text (``"skipped ..."`` when no solve ran).
        success: whether the solution was applied.
        iterations: ADMM iterations.
        primal_residual, dual_residual: OSQP's residuals.
        solve_time: OSQP's solve time, in [s].
        setup_time: wall time from the start of ``compute`` to the solve (state refresh,
            schedule, assembly, OSQP update), in [s].
        fallback: the :mod:`controllers.qp_fallback` stage whose solution was applied
            (``"exact"``, ``"relaxed"``), ``""`` when OSQP's was (or none).
        stance_slack: the relaxed stage's largest stance-row slack, in [m/s^2] or [rad/s^2]
            (0 otherwise).
    """

    status: str
    success: bool
    iterations: int
    primal_residual: float
    dual_residual: float
    solve_time: float
    setup_time: float
    fallback: str = STAGE_NONE
    stance_slack: float = 0.0


@dataclass(frozen=True)
class TickResult:
    """What one ``compute`` produced.

    Attributes:
        time: simulation time of the tick, in [s] (the plan's time too, unless re-timed).
        torque: (nu,) values for ``data.ctrl`` (actuator order), in [N m] for gear 1.
        mode: ``"ok"``, ``"hold"`` or ``"safe"`` (see :mod:`controllers.policy`).
        qp: the solve's statistics.
        forces: per side, the net contact force the QP chose on the foot, world frame, in [N]
            (zeros when this tick's solve was not applied).
        corner_forces: per side, (4, 3) its corner forces (the minimum-norm distribution, see
            :mod:`controllers.contacts`), world frame, in [N].
        friction_margin: per side, (4,) 1 - ‖f_t‖/(mu_terrain f_n) of those corner forces
            (nan for unloaded corners).
        stance: per side, whether the foot was in stance.
        com_reference: the CoM reference the controller tracked at this tick: the plan's, laterally
            translated by the replanning (:mod:`controllers.step_adjust`) when it is on, in [m].
        qdd: (nv,) the QP's accelerations (zeros when not applied).
        tick_time: wall time of ``compute``, in [s].
        friction_slack: the largest corner slack of the soft friction pyramid the applied solve
            used, in [N] (0 without ``friction_hard``).
        foothold_targets: per side, where the controller sends (or holds) that foot's current
            foothold, in [m]; ``None``: the plan's footholds (no replanning).
        plan_time: the re-timed plan time τ the references were read at (:mod:`controllers.clock`),
            in [s]; ``None``: the simulation time ``time``.
    """

    time: float
    torque: FloatArray
    mode: str
    qp: QPStats
    forces: Mapping[Side, FloatArray]
    corner_forces: Mapping[Side, FloatArray]
    friction_margin: Mapping[Side, FloatArray]
    stance: Mapping[Side, bool]
    com_reference: FloatArray
    qdd: FloatArray
    tick_time: float
    friction_slack: float = 0.0
    foothold_targets: Mapping[Side, tuple[float, float, float]] | None = None
    plan_time: float | None = None


def chain_mask(model: mujoco.MjModel) -> NDArray[np.bool_]:
    """(nv, nv) True where dofs i and j lie on one root-to-leaf chain (the mass matrix's sparsity)."""
    nv = model.nv
    anc = np.zeros((nv, nv), dtype=bool)
    for i in range(nv):
        j = i
        while j >= 0:
            anc[i, j] = True
            j = int(model.dof_parentid[j])
    return anc | anc.T


def _skipped(status: str) -> QPStats:
    return QPStats(status, False, 0, math.inf, math.inf, 0.0, 0.0)


class WholeBodyController:
    r"""Inverse-dynamics QP with corner contact forces, solved once per ``compute``.

    **Variables** x = (a, v̂_L, v̂_R), 32 in all: a = q̈ (nv = 18; free joint first: world linear,
    pelvis-frame angular); v_s = S_v v̂_s the contact variables of foot s (its 4 corner normal
    forces, its shear and its yaw moment, in the force frame F_s of its foothold; see
    :mod:`controllers.contacts`), scaled by S_v = diag(m g/8 (x4), m g/2 (x2), m g/2 · 0.1 m) so
    that all columns have similar magnitudes. Corner forces phi_s = K v_s, local wrench about the
    sole site E v_s, world wrench R6_s E v_s with R6_s = diag(R_F, R_F). Torques are eliminated:
    tau = M_j a + h_j - Σ_s (J_sᵀ R6_s E S_v)_j v̂_s on the actuated rows j, with
    h = qfrc_bias - qfrc_passive and J_s = [J_p; J_r] the sole site Jacobian.

    **Constraint rows** (102, in this order):

    1. floating-base dynamics (6, equality): M_b a - Σ_s (J_sᵀ R6_s E S_v)_b v̂_s = -h_b;
    2. torque limits (12): tau_min - h_j ≤ M_j a - Σ_s (J_sᵀ R6_s E S_v)_j v̂_s ≤ tau_max - h_j,
       from the actuators' ctrlrange (times gear);
    3. stance soles (6 per foot): J_s a = -J̇_s q̇ - k_v J_s q̇ (a stance sole does not accelerate;
       a small damping of its measured 6-D velocity); free (±inf) for a swing foot. A sole the
       plan rolls about its toe or heel edge (``ContactMode.TOE``/``HEEL``, :mod:`planner.rolling`)
       is a *line contact*: its edge midpoint e does not accelerate, J_e a = -J̇_e q̇ - k_v J_e q̇
       (3 rows, ``mj_jac``/``mj_jacDot`` at e), nor does it turn about its own x and z axes,
       R_Sᵀ (J_r a + J̇_r q̇) = -k_v ω_S (2 rows; the pitch row is free), its pitch follows the sole
       orientation task (weight ``swing_orientation``), only the edge's two corners push (the
       others' normal forces bounded to 0, shear and yaw shared by the two:
       :func:`controllers.contacts.edge_tangential_map`), and its wrench columns use the corners
       where the rolled sole puts them, G(R_S, c, R_F). A stance foot the plan has in the air (an
       early touchdown, a late lift-off) takes the mode of its foothold's first or last planned
       contact sample;
    4. friction (32 per foot): inscribed 8-sided pyramids cos(j pi/4) t_i,1 + sin(j pi/4) t_i,2
       ≤ mu_qp cos(pi/8) f_n,i (j = 0..7) of every corner force phi = K S_v v̂,
       mu_qp = friction_safety · mu_terrain ≤ mu_terrain; with ``friction_hard`` the pyramid is
       soft: each corner's 8 rows get - s_i (a slack variable per corner, 8 more columns after
       v̂_R, cost ``friction_slack_weight`` s_i²) and 16 more rows bound it, 0 ≤ s_i ≤
       (friction_hard - friction_safety) mu cos(pi/8) f_n,i, so the hard limit is the pyramid at
       friction_hard · mu;
    5. normal forces (4 per foot): f_min ≤ f_n,i ≤ f_max for a stance foot, f_n,i = 0 for a swing
       foot (with 4. this zeroes all its forces). The corner forces being unilateral keeps each
       foot's CoP inside its sole; there is no separate CoP row. With ``corner_sensing``, in
       double support a flat stance foot whose contact switches report two or three corners
       touching pushes on those only: the others' normal forces are bounded to 0 and the shear
       and yaw moment are shared by the touching ones (:func:`controllers.contacts.edge_tangential_map`,
       the same pattern), so its CoP stays over the ground it stands on. In single support the
       stance foot keeps all four (measured on ``flat`` with 10 mm of unknown terrain noise:
       restricted there too, the CoM error grew from 8 mm at 2.0 s to 0.27 m, a fall at step 6),
       so at the other foot's lift-off it goes from its touching corners to all four in one tick.

    **When OSQP fails** (``qp_fallback`` 1): the same problem goes to
    :class:`~controllers.qp_fallback.QPFallback`: DAQP exactly, then, if it is infeasible, with the
    rows of 3. relaxed by a costed slack (the lowest-priority hard rows: a demand on the motion,
    not contact physics); the stage and the slack are in :class:`QPStats`.

    **Cost** ½ Σ_i w_i ‖T_i a - b_i‖² + ½ w_qdd ‖a‖² + ½ Σ_s v_sᵀ W_v v_s - q_fᵀ v (weights in
    :class:`WBCWeights`):

    - CoM: T = J_com (``mj_jacSubtreeCom``), b = c̈* + K_p(c* - c) + K_d(ċ* - ċ) - J̇_com q̇, with
      (c*, ċ*, c̈*) the plan's CoM and J̇_com q̇ a finite difference of J_com between ticks;
    - centroidal angular momentum: T = H (``mj_angmomMat``, about the CoM),
      b = L̇* + k_L (L* - H q̇) - Ḣ q̇ (Ḣ q̇ by finite difference), L* = H(q*) q̇* of the IK
      trajectory: a damping of the angular momentum about the CoM the reference motion does not
      have (the planner's point mass has none; the legs' rotation over the feet has some);
    - torso orientation: T = J_r,torso, b = K_p log(R* Rᵀ) - K_d ω, R* the IK's upright pelvis
      orientation (J̇_r q̇ = 0 for the free-floating pelvis);
    - swing soles (6 each, weight 0 in stance): T = J_s, b = [p̈* + K_p e_p + K_d ė_p;
      alpha* + K_p log(R* Rᵀ) + K_d (ω* - ω)] - J̇_s q̇ (``mj_jacDot``); position reference from the
      plan, orientation from the IK (:mod:`controllers.references`); for a late foot, the
      foothold pose moving down its normal at ``late_descent_speed`` (or the plan's touchdown
      speed, the higher);
    - posture (12): T = [0 I], b = q̈_ik + K_p(q_ik - q) + K_d(q̇_ik - q̇);
    - contact regularisation per stance foot: ``normal_force`` Σ_i (f_n,i - f̄)² with
      f̄ = m (g + c̈*_z) / (4 n_stance) (an unbiased pull towards an equal split),
      ``internal_force`` (n · f_n)² on the internal mode n = (1, -1, -1, 1)/2 of the corner
      normals (zero in MuJoCo's minimum-norm split while all four corners carry load; a large
      weight keeps the CoP inside the sole's diamond, a small one lets it use the whole sole),
      ``tangential_force`` ‖F_t‖², ``yaw_moment`` M_z², ``moment`` (M_x² + M_y²), plus
      ``unload`` · ramp on every variable of a stance foot within ``unload_time`` of its
      lift-off (a smooth hand-over instead of a force step), only while the other foot is in
      stance: a foot that is the only support keeps its load until the other one lands, however
      late (the clock unloaded it before: on ``inclined``'s rolled boards, where the gait has no
      double support, a touchdown 20 ms late took the single support's vertical force from 840
      to 370 N and the CoM dropped 0.09 m/s).

    Args:
        model: the biped (or a scene with it as body 1 onwards).
        plan: the plan being walked (time axis: ``data.time`` is plan time).
        joint_trajectory: :func:`controllers.ik.solve_plan` of this plan on this model.
        config: settings.
        friction: the terrain's friction coefficient mu (default ``plan.terrain.friction``).
        solver: a QP backend built for this controller's masks (tests inject failing ones);
            default a new :class:`~controllers.qp_backend.SparseQP`.
        robot: the model's robot description (default: :func:`models.describe_robot` of ``model``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        plan: Plan,
        joint_trajectory: JointTrajectory,
        config: WBCConfig | None = None,
        friction: float | None = None,
        solver: SparseQP | None = None,
        robot: RobotDescription | None = None,
    ):
        self.model = model
        self.plan = plan
        self.config = config or WBCConfig()
        self.robot = robot if robot is not None else describe_robot(model)
        self.weights = self.config.weights.for_robot(self.robot.weight, self.robot.leg_length)
        mu = plan.terrain.friction if friction is None else friction
        if not (math.isfinite(mu) and mu > 0):
            raise InvalidPlan(f"terrain friction must be finite and > 0, got {mu!r}")
        self.friction = float(mu)
        self.mu_qp = self.config.friction_safety * self.friction
        self._check_inputs(plan, joint_trajectory)
        self.ref = build_references(
            model,
            plan,
            joint_trajectory,
            self.robot.root_body,
            (self.robot.feet[SIDES[0]].site, self.robot.feet[SIDES[1]].site),
        )
        self.schedule = ContactSchedule(plan, self.config.schedule)
        self.replans: list[Replan] = []
        """Every foothold move of the replanning, in time order (both axes)."""
        self.adjusters = tuple(
            StepAdjuster(
                plan,
                gain,
                self.config.com_gains.kp,
                self.config.com_gains.kd,
                0.5 * min(self.robot.feet[s].sole.width for s in SIDES),
                self.config.step_adjust,
                axis=axis,
                half_length=0.5 * min(self.robot.feet[s].sole.length for s in SIDES),
                replans=self.replans,
            )
            for axis, gain in ((LATERAL, self.config.lateral_replan), (SAGITTAL, self.config.sagittal_replan))
            if gain > 0
        )
        """The foothold replanning, one :class:`~controllers.step_adjust.StepAdjuster` per axis it is on."""
        self.clock = PlanClock(plan, self.config.retime, self.config.clock) if self.config.retime > 0 else None
        """The plan's clock re-timed from the measured CoM (:mod:`controllers.clock`), or ``None``."""
        self._touchdowns_seen = 0
        self._phases: Mapping[Side, FootPhase] | None = None
        self.policy = FailurePolicy(self.config.policy, self.robot.actuators.tau_min, self.robot.actuators.tau_max)
        self.sensor = ContactSensor(model, self.robot)
        self._foothold_rot = {id(f): matrix_from_quat(np.array(f.quat)) for f in plan.footholds}
        self.late_descent_speed = max(self.config.late_descent_speed, plan.spec.swing.touchdown_speed)
        """A late swing foot's descent speed: the configured one or the plan's touchdown speed, m/s."""
        self._prepare_problem()
        self.qp = solver if solver is not None else SparseQP(self.p_mask, self.a_mask, self.config.qp)
        self._fallback = QPFallback(self.config.fallback) if self.config.qp_fallback else None
        self._relaxable = np.zeros(self.m, dtype=bool)
        self._relaxable[self._r_con_all] = True  # the stance soles' rows (class docstring, 3.)
        if (self.qp.n, self.qp.m) != (self.n, self.m):
            raise InvalidPlan(f"injected solver has size {(self.qp.n, self.qp.m)}, expected {(self.n, self.m)}")
        self._prev_t: float | None = None
        self._t_sim = 0.0
        self._rate = 1.0  # dτ/dt of the re-timed clock (exactly 1 without it: the references unscaled)
        self._rate2 = 1.0  # its square, the scale of the references' accelerations

    # ------------------------------------------------------------------ set-up

    def _check_inputs(self, plan: Plan, jt: JointTrajectory) -> None:
        tr = plan.trajectory
        if not plan.complete or tr is None:
            raise InvalidPlan(f"plan {plan.spec.name!r} is partial or has no trajectory (failure: {plan.failure!r})")
        if jt.q.shape != (len(tr.t), self.model.nq) or jt.qd.shape != (len(tr.t), self.model.nv):
            raise InvalidPlan(
                f"joint trajectory has q {jt.q.shape}, qd {jt.qd.shape}; expected ({len(tr.t)}, {self.model.nq}) "
                f"and ({len(tr.t)}, {self.model.nv}) for this plan and model; hint: run solve_plan(model, plan)"
            )
        if not np.allclose(jt.t, tr.t):
            raise InvalidPlan("joint trajectory time grid differs from the plan's; hint: run solve_plan(model, plan)")

    def _prepare_problem(self) -> None:
        m, robot = self.model, self.robot
        nv = m.nv
        nj = nv - FREE_DOFS
        self._nv = nv
        soft = self.config.friction_hard > 0
        self.n = nv + 2 * NV_CONTACT + (2 * CORNERS if soft else 0)
        # the soft pyramid's slacks, one per corner (only with friction_hard)
        c_s0 = nv + 2 * NV_CONTACT
        self._c_s = [slice(c_s0 + CORNERS * i, c_s0 + CORNERS * (i + 1)) for i in range(2)] if soft else []
        # row blocks: dynamics | torques | stance soles | friction | normal forces | slack bounds
        self._r_con = [slice(nv + WRENCH * i, nv + WRENCH * (i + 1)) for i in range(2)]
        self._r_con_all = slice(nv, nv + 2 * WRENCH)
        n_fric = PYRAMID_ROWS * CORNERS
        r_fric0 = nv + 2 * WRENCH
        self._r_fric = [slice(r_fric0 + n_fric * i, r_fric0 + n_fric * (i + 1)) for i in range(2)]
        r_norm0 = r_fric0 + 2 * n_fric
        self._r_norm = [slice(r_norm0 + CORNERS * i, r_norm0 + CORNERS * (i + 1)) for i in range(2)]
        r_slack0 = r_norm0 + 2 * CORNERS
        self._r_slack = (
            [slice(r_slack0 + 2 * CORNERS * i, r_slack0 + 2 * CORNERS * (i + 1)) for i in range(2)] if soft else []
        )
        self.m = r_slack0 + (4 * CORNERS if soft else 0)
        self._c_w = [slice(nv + NV_CONTACT * i, nv + NV_CONTACT * (i + 1)) for i in range(2)]
        # scaling of the contact variables: corner normals, shear, yaw moment
        weight = robot.weight
        self._s_v = np.array([weight / (2 * CORNERS)] * CORNERS + [weight / 2] * 2 + [weight / 2 * _MOMENT_ARM])
        self._corner_map = [shared_tangential_map(robot.feet[s].sole.corners) * self._s_v for s in SIDES]  # (12, 7)
        self._cur_corner_map = list(self._corner_map)
        self._wrench_map = [local_wrench_map(robot.feet[s].sole.corners) * self._s_v for s in SIDES]  # (6, 7)
        pyramid = pyramid_matrix(self.mu_qp)
        fric_rows = [pyramid @ k for k in self._corner_map]
        norm_rows = [k[FORCE_DIM - 1 :: FORCE_DIM] for k in self._corner_map]
        # structural masks
        chain = chain_mask(m)
        foot_dofs = []
        for s in SIDES:
            dofs = np.zeros(nv, dtype=bool)
            dofs[:FREE_DOFS] = True
            dofs[robot.feet[s].leg_dofs] = True
            foot_dofs.append(dofs)
        a_mask = np.zeros((self.m, self.n), dtype=bool)
        a_mask[:nv, :nv] = chain
        for i in range(2):
            a_mask[:nv, self._c_w[i]] = foot_dofs[i][:, None]
            a_mask[self._r_con[i], :nv] = foot_dofs[i][None, :]
            a_mask[self._r_fric[i], self._c_w[i]] = np.abs(fric_rows[i]) > _STRUCTURAL
            a_mask[self._r_norm[i], self._c_w[i]] = np.abs(norm_rows[i]) > _STRUCTURAL
        slack_rows = self._slack_rows(norm_rows) if soft else []
        for i in range(len(self._c_s)):
            fric_cols, bound_a, bound_v = slack_rows[i]
            a_mask[self._r_fric[i], self._c_s[i]] = fric_cols != 0
            a_mask[self._r_slack[i], self._c_s[i]] = bound_a != 0
            a_mask[self._r_slack[i], self._c_w[i]] = np.abs(bound_v) > _STRUCTURAL
        p_mask = np.zeros((self.n, self.n), dtype=bool)
        p_mask[:nv, :nv] = True
        p_mask[np.arange(self.n), np.arange(self.n)] = True
        self._normals = [np.arange(self._c_w[i].start, self._c_w[i].start + CORNERS) for i in range(2)]
        for i in range(2):
            p_mask[np.ix_(self._normals[i], self._normals[i])] = True  # the tilting-moment cost couples them
        self.p_mask, self.a_mask = p_mask, a_mask
        # value buffers; constant parts filled once
        self._A = np.zeros((self.m, self.n))
        self._P = np.zeros((self.n, self.n))
        self._qvec = np.zeros(self.n)
        self._l = np.zeros(self.m)
        self._u = np.zeros(self.m)
        self._fric_flat = [np.where(a_mask[self._r_fric[i], self._c_w[i]], fric_rows[i], 0.0) for i in range(2)]
        for i in range(2):
            self._A[self._r_fric[i], self._c_w[i]] = self._fric_flat[i]
            self._A[self._r_norm[i], self._c_w[i]] = np.where(a_mask[self._r_norm[i], self._c_w[i]], norm_rows[i], 0.0)
            self._l[self._r_fric[i]] = -np.inf
            self._u[self._r_fric[i]] = 0.0
        for i in range(len(self._c_s)):
            fric_cols, bound_a, bound_v = slack_rows[i]
            self._A[self._r_fric[i], self._c_s[i]] = fric_cols
            self._A[self._r_slack[i], self._c_s[i]] = bound_a
            self._A[self._r_slack[i], self._c_w[i]] = np.where(a_mask[self._r_slack[i], self._c_w[i]], bound_v, 0.0)
            self._l[self._r_slack[i]] = np.concatenate([np.zeros(CORNERS), np.full(CORNERS, -np.inf)])
            self._u[self._r_slack[i]] = np.concatenate([np.full(CORNERS, np.inf), np.zeros(CORNERS)])
            slack = np.arange(self._c_s[i].start, self._c_s[i].stop)
            self._P[slack, slack] = self.config.friction_slack_weight  # the diagonal: one cost per slack
        self._tau_lo = robot.actuators.tau_min.copy()
        self._tau_hi = robot.actuators.tau_max.copy()
        # task rows: CoM 3 | angular momentum 3 | torso 3 | left sole 6 | right sole 6 | posture nj
        self._k_swing = [slice(_TASK_ROWS_FIXED + WRENCH * i, _TASK_ROWS_FIXED + WRENCH * (i + 1)) for i in range(2)]
        self._k_feet = slice(_TASK_ROWS_FIXED, _TASK_ROWS_FIXED + 2 * WRENCH)
        self._k_post = slice(_TASK_ROWS_FIXED + 2 * WRENCH, _TASK_ROWS_FIXED + 2 * WRENCH + nj)
        self._T = np.zeros((self._k_post.stop, nv))
        self._T[self._k_post, FREE_DOFS:] = np.eye(nj)
        self._b = np.zeros(self._k_post.stop)
        self._w = np.zeros(self._k_post.stop)
        w = self.weights
        # _w[0:3] (CoM) depends on the stance and is set every tick with the sole rows
        reach = self.plan.spec.reach
        self._w_com_single = w.com_rockers if reach is not None and reach.rockers else w.com
        self._w[3:6] = w.angular_momentum
        self._w[6:9] = w.torso
        self._w[self._k_post] = w.posture
        self._w_swing = np.array([w.swing_position] * 3 + [w.swing_orientation] * 3)
        self._w_roll = np.array([0.0] * 3 + [w.swing_orientation] * 3)  # a rolling sole: its pitch task
        self._jp_e, self._jr_e = np.zeros((3, nv)), np.zeros((3, nv))
        self._jdp_e, self._jdr_e = np.zeros((3, nv)), np.zeros((3, nv))
        # contact cost per foot: diag(normal per corner, tangential, yaw) + moment Σ (M_x² + M_y²)
        reg = np.array([w.normal_force] * CORNERS + [w.tangential_force] * 2 + [w.yaw_moment])
        tilt = self._wrench_map[0][3:5]  # M_x, M_y rows (identical for both feet)
        mode = np.zeros(NV_CONTACT)
        mode[:CORNERS] = np.array([1.0, -1.0, -1.0, 1.0]) / 2 * self._s_v[:CORNERS]
        base = np.diag(reg * self._s_v**2) + w.moment * (tilt.T @ tilt) + w.internal_force * np.outer(mode, mode)
        self._contact_p = base
        self._p_block = [
            np.ix_(np.arange(self._c_w[i].start, self._c_w[i].stop), np.arange(self._c_w[i].start, self._c_w[i].stop))
            for i in range(2)
        ]
        self._prepare_rolling(pyramid, reg, a_mask)
        self._subsets = self._prepare_subsets(pyramid, reg, a_mask) if self.config.corner_sensing else {}
        self._corner_seen = np.full((2, CORNERS), -math.inf)  # sim time each corner's switch last closed
        self._w_normal = w.normal_force * self._s_v[0] ** 2  # per scaled unit^2
        self._load = robot.total_mass
        self._gravity = float(np.linalg.norm(robot.gravity))
        self._unload_p = np.diag(np.full(NV_CONTACT, w.unload) * self._s_v**2)
        # views of the task matrix that MuJoCo writes its Jacobians into (C-contiguous row blocks)
        T = self._T
        self._t_com, self._t_h, self._t_torso = T[0:3], T[3:6], T[6:9]
        self._t_jp = [T[self._k_swing[i].start : self._k_swing[i].start + 3] for i in range(2)]
        self._t_jr = [T[self._k_swing[i].start + 3 : self._k_swing[i].stop] for i in range(2)]
        self._jt = [T[self._k_swing[i]].T for i in range(2)]  # (nv, 6) views: J_sᵀ
        self._Jd = np.zeros((2 * WRENCH, nv))
        self._jd_p = [self._Jd[WRENCH * i : WRENCH * i + 3] for i in range(2)]
        self._jd_r = [self._Jd[WRENCH * i + 3 : WRENCH * (i + 1)] for i in range(2)]
        self._prev_ch = np.zeros((6, nv))
        self._zero6 = np.zeros(6)
        self._rot6 = [np.zeros((WRENCH, WRENCH)) for _ in range(2)]
        self._fn_lo = self.config.min_normal_force
        self._fn_hi = self.config.max_normal_force
        self._M = np.zeros((nv, nv))
        self._sites = [robot.feet[s].site for s in SIDES]
        self._bodies = [robot.feet[s].body for s in SIDES]
        self._r_force = [np.eye(3), np.eye(3)]
        self._zero_forces = MappingProxyType({s: np.zeros(3) for s in SIDES})
        self._zero_corners = MappingProxyType({s: np.zeros((CORNERS, 3)) for s in SIDES})
        self._nan_margin = MappingProxyType({s: np.full(CORNERS, np.nan) for s in SIDES})

    def _slack_rows(self, norm_rows: list[FloatArray]) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
        """Per foot, the soft pyramid's slack entries: in its friction rows (-1 on the facets of
        its corner), and its bound rows s_i >= 0 and s_i - (friction_hard - friction_safety) mu
        cos(pi/8) f_n,i <= 0 (slack columns, contact-variable columns).
        """
        out = []
        gap = (
            (self.config.friction_hard - self.config.friction_safety) * self.friction * math.cos(math.pi / PYRAMID_ROWS)
        )
        eye = np.eye(CORNERS)
        for i in range(2):
            fric_cols: FloatArray = np.asarray(-np.kron(eye, np.ones((PYRAMID_ROWS, 1))), dtype=np.float64)  # (32, 4)
            bound_a: FloatArray = np.vstack([eye, eye])
            bound_v: FloatArray = np.vstack([np.zeros((CORNERS, NV_CONTACT)), -gap * np.asarray(norm_rows[i])])
            out.append((fric_cols, bound_a, bound_v))
        return out

    def _prepare_rolling(self, pyramid: FloatArray, reg: FloatArray, a_mask: NDArray[np.bool_]) -> None:
        """Line contacts of a foot rolling about its toe or heel edge (:mod:`controllers.contacts`).

        Per foot and edge: the corner map K_e (the shear and the yaw moment about the edge's
        midpoint shared by its two corners, the other corners carrying nothing), its friction
        rows, its cost block (no internal mode; the tilting moment about the edge midpoint), the
        edge midpoint in the sole frame, and which corners are on the edge. Everything fits the
        flat foot's sparsity pattern (checked), so OSQP's pattern stays fixed.
        """
        self._roll: dict[tuple[int, int], _RollMaps] = {}
        plan_modes = self.plan.trajectory.feet if self.plan.trajectory is not None else {}
        self._modes = [np.asarray(plan_modes[s].mode) for s in SIDES]
        self._hold_modes = [self._foothold_modes(i) for i in range(2)]
        for i in range(len(SIDES)):
            for mode, names in ((ContactMode.TOE, TOE_CORNERS), (ContactMode.HEEL, HEEL_CORNERS)):
                on = np.array([n in names for n in CONTACT_CORNERS])
                k_e, fric, p, mid = self._corner_set_maps(i, on, pyramid, reg, a_mask, "a line contact")
                self._roll[(i, int(mode))] = _RollMaps(k_e, fric, p, mid, on)

    def _corner_set_maps(
        self, i: int, on: NDArray[np.bool_], pyramid: FloatArray, reg: FloatArray, a_mask: NDArray[np.bool_], what: str
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Foot i pushing on the corners ``on`` only (a line contact, or the touching corners of
        corner sensing): the scaled corner map K_e S_v (:func:`controllers.contacts.edge_tangential_map`),
        its friction rows, its contact cost block (no internal mode; the tilting moment about the
        corners' centroid) and that centroid in the sole frame.

        Raises:
            InvalidPlan: the friction rows or the cost block leave the flat foot's sparsity
                pattern (OSQP reads only the pattern's entries).
        """
        corners = self.robot.feet[SIDES[i]].sole.corners
        k_e = edge_tangential_map(corners, on) * self._s_v
        fric = pyramid @ k_e
        mask = a_mask[self._r_fric[i], self._c_w[i]]
        if np.any(np.abs(fric[~mask]) > _STRUCTURAL):
            raise InvalidPlan(f"internal: {what}'s friction rows leave the flat foot's sparsity pattern")
        mid = corners[on].mean(axis=0)
        tilt = (wrench_matrix(np.eye(3), corners - mid, np.eye(3)) @ k_e)[3:5]
        cost = np.diag(reg * self._s_v**2) + self.weights.moment * (tilt.T @ tilt)
        if np.any(np.abs(cost[~self.p_mask[self._p_block[i]]]) > _STRUCTURAL):
            raise InvalidPlan(f"internal: {what}'s cost block leaves the QP's sparsity pattern")
        return k_e, np.where(mask, fric, 0.0), cost, mid

    def _prepare_subsets(
        self, pyramid: FloatArray, reg: FloatArray, a_mask: NDArray[np.bool_]
    ) -> dict[tuple[int, int], _SubsetMaps]:
        """Per foot and set of two or three corners (a 4-bit mask), the maps of a flat sole
        pushing on those corners only (``WBCConfig.corner_sensing``): the shear and yaw moment
        shared by them (:func:`controllers.contacts.edge_tangential_map`), its friction rows,
        local wrench, and cost block (no internal mode; the tilting moment about the corners'
        centroid). The friction rows and the cost block fit the flat foot's sparsity pattern
        (checked: OSQP reads only the pattern's entries).
        """
        out: dict[tuple[int, int], _SubsetMaps] = {}
        for i, side in enumerate(SIDES):
            corners = self.robot.feet[side].sole.corners
            for bits in range(1 << CORNERS):
                on = np.array([bool(bits >> c & 1) for c in range(CORNERS)])
                if not MIN_SENSED_CORNERS <= int(on.sum()) < CORNERS:
                    continue
                k_e, fric, cost, _ = self._corner_set_maps(i, on, pyramid, reg, a_mask, "a corner subset")
                wrench = wrench_matrix(np.eye(3), corners, np.eye(3)) @ k_e
                pull = np.where(on, CORNERS / int(on.sum()), 0.0)
                out[(i, bits)] = _SubsetMaps(k_e, fric, wrench, cost, on, pull)
        return out

    def _sensed_subset(self, i: int) -> _SubsetMaps | None:
        """Foot i's corners that count as touching (``WBCConfig.corner_sensing``), or ``None``
        for all four (all touching, or fewer than two).
        """
        on = self._t_sim - self._corner_seen[i] <= self.config.corner_release
        bits = int(sum(1 << c for c in range(CORNERS) if on[c]))
        return self._subsets.get((i, bits))

    def _foothold_modes(self, i: int) -> dict[int, tuple[int, int, int]]:
        """Per foothold of foot i (by id): (land sample, its mode, the last contact sample's mode)."""
        tr = self.plan.trajectory
        out: dict[int, tuple[int, int, int]] = {}
        if tr is None:
            return out
        modes = self._modes[i]
        for f in self.plan.footholds:
            if f.foot is not SIDES[i]:
                continue
            a = min(int(np.searchsorted(tr.t, f.land_time - 1e-9)), len(tr.t) - 1)
            b = len(tr.t) - 1 if f.lift_time is None else max(int(np.searchsorted(tr.t, f.lift_time + 1e-9)) - 1, a)
            out[id(f)] = (a, int(modes[a]), int(modes[b]))
        return out

    def contact_mode(self, i: int, k: int, phase: FootPhase) -> ContactMode:
        """The contact mode foot i tracks at sample k: the plan's; for a stance foot the plan
        has in the air (an early touchdown, a late lift-off), that of its foothold's first or
        last planned contact sample.
        """
        if not phase.stance:
            return ContactMode.SWING
        m = int(self._modes[i][k])
        if m == ContactMode.SWING:
            a, m_a, m_b = self._hold_modes[i][id(phase.foothold)]
            m = m_a if k < a else m_b
            if m == ContactMode.SWING:
                m = ContactMode.FLAT
        return ContactMode(m)

    # ------------------------------------------------------------------ state

    @property
    def failed(self) -> bool:
        """Whether the run has ended as a controller failure (the policy is in safe mode)."""
        return self.policy.failed

    @property
    def failure(self) -> str | None:
        """Why the run failed (``None`` while it has not)."""
        return self.policy.failure

    @property
    def failure_detail(self) -> TickFailure | None:
        """Why the run failed, as a record (``None`` while it has not)."""
        return self.policy.detail

    # ------------------------------------------------------------------ tick

    def compute(self, data: mujoco.MjData) -> TickResult:
        """Torques for ``data.ctrl`` at plan time ``data.time`` (class docstring)."""
        started = time.perf_counter()
        if self.config.refresh_kinematics:
            mujoco.mj_forward(self.model, data)
        self._t_sim = float(data.time)
        if self.clock is not None:
            root = self.robot.root_body
            mujoco.mj_subtreeVel(self.model, data)  # the CoM velocity, before the task Jacobians exist
            x, xd = float(data.subtree_com[root][0]), float(data.subtree_linvel[root][0])
            for adj in self.adjusters:  # against the reference the CoM task tracks: translated sagittally
                if adj.axis == SAGITTAL:
                    offset = adj.com_offset(self.clock.tau)
                    x, xd = x - offset[0], xd - offset[1]
            t = self.clock.update(self._t_sim, x, xd)
            self._rate = self.clock.rate
            self._rate2 = self._rate**2
        else:
            t = self._t_sim
        k = self.ref.index(t)
        q_j = data.qpos[FREE_QPOS:]
        qd_j = data.qvel[FREE_DOFS:]
        corners = self.sensor.corners(data)
        touching = {s: bool(corners[s].any()) for s in SIDES}
        if self._subsets:  # the switches' last closing times, for corner sensing only
            for i, s in enumerate(SIDES):
                self._corner_seen[i][corners[s]] = self._t_sim
        phases = self.schedule.update(t, touching, {s: data.site_xpos[self._sites[i]] for i, s in enumerate(SIDES)})
        self._phases = phases
        stance = MappingProxyType({s: phases[s].stance for s in SIDES})
        if self.adjusters and len(self.schedule.touchdowns) > self._touchdowns_seen:
            for td in self.schedule.touchdowns[self._touchdowns_seen :]:
                for adj in self.adjusters:
                    adj.landed(phases[td.side].foothold, td.position)
            self._touchdowns_seen = len(self.schedule.touchdowns)
        if self.policy.mode == MODE_SAFE:
            tau, mode = self.policy.apply(None, q_j, qd_j, self.policy.detail)
            return self._result(t, k, tau, mode, _skipped("skipped (safe mode)"), None, stance, started)
        if self.schedule.failure is not None:
            failure = TickFailure(self.schedule.failure, t, "schedule")
            tau, mode = self.policy.apply(None, q_j, qd_j, failure, fatal=True)
            return self._result(t, k, tau, mode, _skipped("skipped (schedule failure)"), None, stance, started)
        self._assemble(data, t, k, phases)
        built = time.perf_counter()
        sol = self.qp.solve(self._P, self._qvec, self._A, self._l, self._u)
        fb = None
        if not sol.success and self._fallback is not None and sol.status != STATUS_NON_FINITE:
            # exactly the data OSQP was given: P and A at their structural masks only
            p_seen = np.where(self.p_mask, self._P, 0.0)
            a_seen = np.where(self.a_mask, self._A, 0.0)
            fb = self._fallback.solve(p_seen, self._qvec, a_seen, self._l, self._u, self._relaxable)
            sol = self._with_fallback(sol, fb)
        tau_j, reason = self._torques(sol, t)
        tau, mode = self.policy.apply(tau_j, q_j, qd_j, reason)
        used = fb is not None and fb.success and reason is None
        stats = QPStats(
            sol.status,
            reason is None,
            sol.iterations,
            sol.primal_residual,
            sol.dual_residual,
            sol.solve_time + (fb.solve_time if fb is not None else 0.0),
            built - started + sol.update_time,
            fb.stage if used and fb is not None else STAGE_NONE,
            fb.slack if used and fb is not None else 0.0,
        )
        return self._result(t, k, tau, mode, stats, sol if reason is None else None, stance, started)

    def _assemble(self, data: mujoco.MjData, t: float, k: int, phases: Mapping[Side, FootPhase]) -> None:
        """Fill P, q, A, l, u (class docstring) for the state in ``data`` at sample k."""
        m, cfg, ref, nv = self.model, self.config, self.ref, self._nv
        qd = data.qvel
        A, T, b, lo, up = self._A, self._T, self._b, self._l, self._u
        mujoco.mj_fullM(m, data, self._M)
        h = data.qfrc_bias - data.qfrc_passive
        A[:nv, :nv] = self._M
        lo[:FREE_DOFS] = -h[:FREE_DOFS]
        up[:FREE_DOFS] = lo[:FREE_DOFS]
        lo[FREE_DOFS:nv] = self._tau_lo - h[FREE_DOFS:]
        up[FREE_DOFS:nv] = self._tau_hi - h[FREE_DOFS:]
        # Jacobians, straight into the task rows
        pelvis = self.robot.root_body
        mujoco.mj_jacSubtreeCom(m, data, self._t_com, pelvis)
        mujoco.mj_angmomMat(m, data, self._t_h, pelvis)
        mujoco.mj_jacBody(m, data, None, self._t_torso, self.robot.torso_body)
        for i in range(2):
            site = self._sites[i]
            mujoco.mj_jacSite(m, data, self._t_jp[i], self._t_jr[i], site)
            mujoco.mj_jacDot(m, data, self._jd_p[i], self._jd_r[i], data.site_xpos[site], self._bodies[i])
        tqd = T @ qd  # task velocities: c_dot, L, omega_torso, sole twists, joint velocities
        feet_jdot_qd = self._Jd @ qd
        t_fd = self._t_sim  # the Jacobians' finite differences are in simulation time
        dt_fd = t_fd - self._prev_t if self._prev_t is not None else 0.0
        ch_dot_qd = (
            jacobian_rate_product(T[0:6], self._prev_ch, qd, dt_fd) if 0.0 < dt_fd <= _FD_MAX_DT else self._zero6
        )
        self._prev_t = t_fd
        self._prev_ch[:] = T[0:6]
        # CoM, angular momentum, torso
        g = cfg.com_gains
        com_err = ref.com[k] - data.subtree_com[pelvis]
        b[0:3] = ref.com_acceleration[k] + g.kp * com_err + g.kd * (ref.com_velocity[k] - tqd[0:3]) - ch_dot_qd[0:3]
        if self.adjusters:
            soles = {s_: data.site_xpos[self._sites[i]] for i, s_ in enumerate(SIDES)}
            for adj in self.adjusters:
                adj.update(t, k, data.subtree_com[pelvis], tqd[0:3], phases, soles)
                e, ed, edd = adj.com_offset(t)
                b[adj.axis] += edd + g.kp * e + g.kd * ed
        b[3:6] = (
            ref.angular_momentum_rate[k] * self._rate2
            + cfg.angular_momentum_damping * (ref.angular_momentum[k] * self._rate - tqd[3:6])
            - ch_dot_qd[3:6]
        )
        g = cfg.torso_gains
        r_torso = data.xmat[self.robot.torso_body].reshape(3, 3)
        b[6:9] = g.kp * orientation_error(ref.torso_rotation[k], r_torso) - g.kd * tqd[6:9]
        # soles: stance rows, wrench columns, swing tasks
        A[self._r_con_all, :nv] = T[self._k_feet]
        n_stance = sum(1 for s_ in SIDES if phases[s_].stance)
        self._w[0:3] = self.weights.com_double_support if n_stance == len(SIDES) else self._w_com_single
        share = self._load * (self._gravity + ref.com_acceleration[k][2]) / (CORNERS * max(n_stance, 1)) / self._s_v[0]
        for i, side in enumerate(SIDES):
            phase = phases[side]
            r_force = self._foothold_rot[id(phase.foothold)]
            self._r_force[i] = r_force
            rows_k, con, nrm = self._k_swing[i], self._r_con[i], self._r_norm[i]
            jdot_qd = feet_jdot_qd[WRENCH * i : WRENCH * (i + 1)]
            roll = self._roll.get((i, int(self.contact_mode(i, k, phase))))
            if roll is not None:
                self._roll_rows(i, roll, data, r_force, tqd[rows_k], qd)
                self._w[rows_k] = self._w_roll
                b[rows_k] = self._swing_reference(i, phase, k, t, data, tqd[rows_k]) - jdot_qd
                self._P[self._p_block[i]] = self._unloading(roll.cost, phase, t, phases[side.other].stance)
                self._qvec[self._normals[i]] = np.where(roll.on, -2.0 * share * self._w_normal, 0.0)
                continue
            rot6 = self._rot6[i]
            rot6[:3, :3] = r_force
            rot6[3:, 3:] = r_force
            # a flat sole: on all four corners, or (corner sensing, both feet in stance) on those touching
            sub = self._sensed_subset(i) if self._subsets and n_stance == len(SIDES) else None
            wrench, corner_map, friction = (
                (self._wrench_map[i], self._corner_map[i], self._fric_flat[i])
                if sub is None
                else (sub.wrench, sub.corner_map, sub.friction)
            )
            A[:nv, self._c_w[i]] = -(self._jt[i] @ (rot6 @ wrench))
            if self._cur_corner_map[i] is not corner_map:  # back from a line contact or another corner set
                self._cur_corner_map[i] = corner_map
                self._A[self._r_fric[i], self._c_w[i]] = friction
            if phase.stance:
                lo[con] = -jdot_qd - cfg.stance_damping * tqd[rows_k]
                up[con] = lo[con]
                lo[nrm] = self._fn_lo if sub is None else np.where(sub.on, self._fn_lo, 0.0)
                up[nrm] = self._fn_hi if sub is None else np.where(sub.on, self._fn_hi, 0.0)
                self._w[rows_k] = 0.0
                b[rows_k] = 0.0
                weights = self._unloading(
                    self._contact_p if sub is None else sub.cost, phase, t, phases[side.other].stance
                )
                pull = -share * self._w_normal
                self._qvec[self._normals[i]] = pull if sub is None else pull * sub.pull
            else:
                lo[con] = -np.inf
                up[con] = np.inf
                lo[nrm] = 0.0
                up[nrm] = 0.0
                self._w[rows_k] = self._w_swing
                b[rows_k] = self._swing_reference(i, phase, k, t, data, tqd[rows_k]) - jdot_qd
                weights = self._contact_p
                self._qvec[self._normals[i]] = 0.0
            self._P[self._p_block[i]] = weights
        # posture
        g = cfg.posture_gains
        b[self._k_post] = (
            ref.joint_acceleration[k] * self._rate2
            + g.kp * (ref.joint_position[k] - data.qpos[FREE_QPOS:])
            + g.kd * (ref.joint_velocity[k] * self._rate - tqd[self._k_post])
        )
        # cost: P_aa = Tᵀ W T + w_qdd I, q_a = -Tᵀ W b
        wt = self._w[:, None] * T
        pqq = T.T @ wt
        pqq.flat[:: nv + 1] += self.weights.qdd
        self._P[:nv, :nv] = pqq
        self._qvec[:nv] = -(wt.T @ b)

    def _unloading(self, weights: FloatArray, phase: FootPhase, t: float, other_stance: bool) -> FloatArray:
        """A stance foot's contact cost block plus the ``unload`` ramp within ``unload_time`` of
        its lift-off while the other foot (``other_stance``) is in stance (class docstring).
        """
        cfg = self.config
        lift = phase.foothold.lift_time
        if other_stance and lift is not None and cfg.unload_time > 0 and t > lift - cfg.unload_time:
            return weights + self._unload_p * min((t - lift + cfg.unload_time) / cfg.unload_time, 1.0)
        return weights

    def _roll_rows(
        self, i: int, roll: _RollMaps, data: mujoco.MjData, r_force: FloatArray, twist: FloatArray, qd: FloatArray
    ) -> None:
        """Constraint rows, wrench columns, friction rows and force bounds of foot i in line
        contact (class docstring): its edge midpoint does not accelerate (3 rows), nor does the
        sole turn about its own x and z axes (2 rows, in the sole frame); its pitch about the edge
        is left to the sole orientation task; only the edge's corners push.
        """
        m, cfg, A, lo, up = self.model, self.config, self._A, self._l, self._u
        nv = self._nv
        site, body = self._sites[i], self._bodies[i]
        r_s = data.site_xmat[site].reshape(3, 3)
        point = data.site_xpos[site] + r_s @ roll.mid
        jp, jr, jdp, jdr = self._jp_e, self._jr_e, self._jdp_e, self._jdr_e
        mujoco.mj_jac(m, data, jp, jr, point, body)
        mujoco.mj_jacDot(m, data, jdp, jdr, point, body)
        con = self._r_con[i]
        rows = A[con, :nv]
        rows[:3] = jp
        rows[3:] = r_s.T @ jr
        A[con, :nv] = rows
        v_edge = jp @ qd
        w_sole = r_s.T @ twist[3:]
        bound = np.empty(WRENCH)
        bound[:3] = -(jdp @ qd) - cfg.stance_damping * v_edge
        bound[3:] = -(r_s.T @ (jdr @ qd)) - cfg.stance_damping * w_sole
        lo[con], up[con] = bound, bound
        lo[con.start + 4], up[con.start + 4] = -np.inf, np.inf  # pitch about the edge: free
        nrm = self._r_norm[i]
        lo[nrm] = np.where(roll.on, self._fn_lo, 0.0)
        up[nrm] = np.where(roll.on, self._fn_hi, 0.0)
        g_world = wrench_matrix(r_s, self.robot.feet[SIDES[i]].sole.corners, r_force) @ roll.corner_map
        A[:nv, self._c_w[i]] = -(self._jt[i] @ g_world)
        if self._cur_corner_map[i] is not roll.corner_map:
            self._cur_corner_map[i] = roll.corner_map
            A[self._r_fric[i], self._c_w[i]] = roll.friction

    def _swing_reference(
        self, i: int, phase: FootPhase, k: int, t: float, data: mujoco.MjData, twist: FloatArray
    ) -> FloatArray:
        """[a_des; alpha_des] of a swinging sole (class docstring)."""
        g = self.config.swing_gains
        ref = self.ref
        site = self._sites[i]
        p = data.site_xpos[site]
        r_site = data.site_xmat[site].reshape(3, 3)
        out = np.empty(WRENCH)
        if phase.late:
            hold = phase.foothold
            r_ref = self._foothold_rot[id(hold)]
            speed = self.late_descent_speed
            normal = r_ref[:, 2]
            target = self._target(hold)
            p_ref = np.asarray(target) - normal * (speed * (t - hold.land_time))
            out[:3] = g.kp * (p_ref - p) + g.kd * (-speed * normal - twist[:3])
            out[3:] = g.kp * orientation_error(r_ref, r_site) - g.kd * twist[3:]
            return out
        out[:3] = (
            ref.sole_acceleration[i][k] * self._rate2
            + g.kp * (ref.sole_position[i][k] - p)
            + g.kd * (ref.sole_velocity[i][k] * self._rate - twist[:3])
        )
        for adj in self.adjusters:
            dp, dv, da = adj.swing_offset(phase.foothold, t)
            out[:3] += da * self._rate2 + g.kp * dp + g.kd * dv * self._rate
        out[3:] = (
            ref.sole_angular_acceleration[i][k] * self._rate2
            + g.kp * orientation_error(ref.sole_rotation[i][k], r_site)
            + g.kd * (ref.sole_angular_velocity[i][k] * self._rate - twist[3:])
        )
        return out

    @staticmethod
    def _with_fallback(sol: QPSolution, fb: FallbackResult) -> QPSolution:
        """OSQP's failed solution with the fallback's x when it found one, else with both reasons."""
        if fb.success:
            return replace(sol, status=f"{fb.stage} fallback ({sol.status})", success=True, x=fb.x, y=None)
        return replace(sol, status=f"{sol.status} (fallback: {fb.status})")

    def _torques(self, sol: QPSolution, t: float) -> tuple[FloatArray | None, TickFailure | None]:
        """Joint torques of a successful solve, or why it cannot be used."""
        if not sol.success or sol.x is None:
            return None, TickFailure(f"QP {sol.status} at t = {t:.3f} s after {sol.iterations} iterations", t, "qp")
        # rows 6..nv: A_tau x = M_j a - (J^T R6 E S_v)_j v and l_tau = tau_min - h_j, so tau = A_tau x + h_j
        nv = self._nv
        tau = self._A[FREE_DOFS:nv] @ sol.x - (self._l[FREE_DOFS:nv] - self._tau_lo)
        slack = _TORQUE_TOLERANCE * (self._tau_hi - self._tau_lo)
        over = np.maximum(self._tau_lo - slack - tau, tau - self._tau_hi - slack)
        if not np.isfinite(tau).all() or over.max() > 0:
            j = int(np.argmax(over)) if np.isfinite(over).all() else int(np.argmin(np.isfinite(tau)))
            joint = self.robot.joint_names[j]
            limit = self._tau_hi[j] if tau[j] > self._tau_hi[j] else self._tau_lo[j]
            message = (
                f"QP solution at t = {t:.3f} s violates the torque limit of {joint}: "
                f"{tau[j]:.1f} N m outside [{self._tau_lo[j]:g}, {self._tau_hi[j]:g}]"
            )
            return None, TickFailure(message, t, "torque", joint, float(tau[j]), float(limit))
        return np.clip(tau, self._tau_lo, self._tau_hi), None

    def _result(
        self,
        t: float,
        k: int,
        tau: FloatArray,
        mode: str,
        stats: QPStats,
        sol: QPSolution | None,
        stance: Mapping[Side, bool],
        started: float,
    ) -> TickResult:
        ctrl = self.robot.torque_to_ctrl(tau)
        if sol is not None and sol.x is not None:
            x = sol.x
            phi = [(self._cur_corner_map[i] @ x[self._c_w[i]]).reshape(CORNERS, FORCE_DIM) for i in range(2)]
            fn = np.array([p[:, 2] for p in phi])
            ft = np.array([np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2) for p in phi])
            loaded = fn > _LOADED * self.config.min_normal_force
            margin = np.full(fn.shape, np.nan)
            margin[loaded] = 1.0 - ft[loaded] / (self.friction * fn[loaded])
            corners = [phi[i] @ self._r_force[i].T for i in range(2)]
            f_map: Mapping[Side, FloatArray] = MappingProxyType(
                {s: corners[i].sum(axis=0) for i, s in enumerate(SIDES)}
            )
            c_map: Mapping[Side, FloatArray] = MappingProxyType({s: corners[i] for i, s in enumerate(SIDES)})
            m_map: Mapping[Side, FloatArray] = MappingProxyType({s: margin[i] for i, s in enumerate(SIDES)})
            qdd = x[: self._nv].copy()
            slack = max((float(np.max(x[c])) for c in self._c_s), default=0.0)
        else:
            slack = 0.0
            qdd = np.zeros(self._nv)
            f_map, c_map, m_map = self._zero_forces, self._zero_corners, self._nan_margin
        return TickResult(
            time=self._t_sim if self.clock is not None else t,
            torque=ctrl,
            mode=mode,
            qp=stats,
            forces=f_map,
            corner_forces=c_map,
            friction_margin=m_map,
            stance=stance,
            com_reference=self._com_reference(t, k),
            qdd=qdd,
            tick_time=time.perf_counter() - started,
            friction_slack=max(slack, 0.0),
            foothold_targets=self._targets(),
            plan_time=t if self.clock is not None else None,
        )

    def _com_reference(self, t: float, k: int) -> FloatArray:
        if not self.adjusters:
            return self.ref.com[k]
        out = np.array(self.ref.com[k])
        for adj in self.adjusters:
            out[adj.axis] += adj.com_offset(t)[0]
        return out

    def _target(self, hold: Foothold) -> tuple[float, float, float]:
        """Where the foot is sent for ``hold``: the plan's foothold moved by every axis's replanning."""
        if not self.adjusters:
            return hold.position
        if len(self.adjusters) == 1:
            return self.adjusters[0].target(hold)
        out = np.array(hold.position, dtype=float)
        for adj in self.adjusters:
            out += np.asarray(adj.target(hold)) - hold.position  # planes: the moves add
        return (float(out[0]), float(out[1]), float(out[2]))

    def _targets(self) -> Mapping[Side, tuple[float, float, float]] | None:
        if not self.adjusters or self._phases is None:
            return None
        phases = self._phases
        return MappingProxyType({s: self._target(phases[s].foothold) for s in SIDES})
