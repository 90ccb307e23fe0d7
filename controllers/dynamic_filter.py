r"""The dynamic filter: the plan's CoM corrected so that the whole body, not the point mass, puts
its ZMP where the plan's pendulum has its pivot (not in the paper; the second pass of Kajita et
al.'s preview-control gait generator, ICRA 2003, solved here as a boundary-value problem).

The planner's CoM is a point mass on its pivot (Eqs. 10, 13): its ZMP is the pivot. The IK's
whole-body motion along that CoM has a centroidal angular momentum L (the swinging leg, the
stance leg turning over its foot: :mod:`controllers.references`), and moment balance about the
CoP moves the whole body's ZMP from the point mass's by

.. math:: e_x = -\frac{\dot L_y}{m (g + \ddot z)}, \qquad e_y = \frac{\dot L_x}{m (g + \ddot z)}

Measured on the heel-to-toe ``inclined`` plan (seed 2): up to +-200 mm sagittally in single
support. On a flat sole the QP moves the CoP by that much (the ankle has the authority); on a
rolling sole the CoP can only be on its edge (:mod:`planner.rolling`), so the QP gives up the CoM
instead: it fell 0.2 m/s behind the plan in the first 0.12 s of the first toe rocker.

The correction Δc (x and y) puts the whole body's ZMP back on the pivot, to first order (the
linear inverted pendulum about the plan, ω² = (g + z̈) / (z - z_c), z_c the height of the
single-contact step's foothold):

.. math:: \Delta c - \frac{\Delta \ddot c}{\omega^2(t)} = -e(t), \qquad \Delta c(0) = \Delta c(T) = 0

a boundary-value problem (the pendulum's unstable mode is solved backwards, its stable mode
forwards, as preview control does over its horizon), discretised by central differences on the
plan's grid: a tridiagonal system, solved in O(N). Δc decays as exp(-ω|t - t_e|) away from every
source, so the ends are held at the cost of a correction that starts near them (with a 0.4 s
start the first source is only about one time constant away). Δc̈ is taken from the equation
itself, ω²(Δc + e) (it carries the angular momentum's demand sample by sample, spikes
included: up to 2.5 m/s² added on a flat plan), Δċ by central differences of Δc. Heights, feet
and footholds are the plan's.

The IK then runs again along the corrected CoM, ``passes`` times, a fixed-point iteration: the
angular momentum changes with the joint motion, so each pass corrects for the offset e of the last
IK (the whole body's ZMP is then the pivot + e_new - e_used, and e_new - e_used is the fixed
point's residual, :class:`FilterReport`). These IK passes have the ``FILTER_*`` reach limits (the IK's own where
looser): the first IK has checked the plan with the IK's own limits, the corrected CoM is the
controller's choice, and the legs may miss it by millimetres where a joint is at its limit (the
QP tracks the corrected CoM and the plan's soles; the IK gives it its posture and L*). Measured
on ``inclined`` seed 2 (21 s plan): 74 mm (rms) of offset before, a residual of 16 mm after one
pass, 4 mm after two; each pass costs about one IK (13-16 s there).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_banded

from controllers.ik import IKConfig, JointTrajectory, solve_plan
from controllers.phases import pivot_heights
from controllers.references import momenta_and_sole_rates
from models.robot import RobotDescription
from planner.plan import Plan, frozen
from planner.side import Side

FloatArray = NDArray[np.float64]

MAX_PASSES = 3  # IK passes along a corrected CoM a filter may ask for
MIN_OMEGA2 = 3.0  # 1/s^2: ω² floor (the CoM 3.3 m above its soles: guards a degenerate height)
MAX_OMEGA2 = 40.0  # 1/s^2: ω² cap (the CoM 0.25 m above its soles)
FILTER_COM_ERROR = 0.01  # m: the corrected CoM may be missed by 1 cm where a joint binds
FILTER_FOOT_POSITION_ERROR = 0.01  # m (the QP tracks the plan's soles, not the IK's)
FILTER_FOOT_ORIENTATION_ERROR = 0.05  # rad


@dataclass(frozen=True)
class FilterReport:
    """What the filter did (an ``events.jsonl`` record).

    Attributes:
        passes: IK passes along a corrected CoM.
        offset_rms, offset_max: per axis (x, y), in [m], as (before, after): before, the offset
            e of the plan's IK (how far its whole body's ZMP is from the pivot, in this module's
            model); after, what the last pass's correction left of it in the same model,
            e_new - e_used (the fixed point's residual; MuJoCo's inverse dynamics puts the
            whole body's ZMP a few mm further off, ``tests/test_dynamic_filter.py``).
        correction_max: the largest |Δc| per axis (x, y), in [m].
        ik_com_residual_max: the largest distance of the last IK's CoM from the corrected CoM, m.
        solve_time: wall time of the filter's IK passes and solves, in [s].
    """

    passes: int
    offset_rms: tuple[tuple[float, float], tuple[float, float]]
    offset_max: tuple[tuple[float, float], tuple[float, float]]
    correction_max: tuple[float, float]
    ik_com_residual_max: float
    solve_time: float

    def to_json(self) -> dict[str, object]:
        """Plain data."""
        return {
            "passes": self.passes,
            "offset_rms_before": list(self.offset_rms[0]),
            "offset_rms_after": list(self.offset_rms[1]),
            "offset_max_before": list(self.offset_max[0]),
            "offset_max_after": list(self.offset_max[1]),
            "correction_max": list(self.correction_max),
            "ik_com_residual_max": self.ik_com_residual_max,
            "solve_time": self.solve_time,
        }


def zmp_offset(model: mujoco.MjModel, plan: Plan, jt: JointTrajectory, robot: RobotDescription) -> FloatArray:
    """E (N, 2): the whole body's ZMP minus the point mass's along ``jt`` (module docstring), in [m]."""
    tr = plan.trajectory
    assert tr is not None
    sites = (robot.feet[Side.LEFT].site, robot.feet[Side.RIGHT].site)
    momentum, _ = momenta_and_sole_rates(model, jt, robot.root_body, sites)
    rate = np.gradient(momentum, tr.dt, axis=0) if len(momentum) > 1 else np.zeros_like(momentum)
    weight = float(model.body_subtreemass[robot.root_body]) * (plan.spec.gravity + tr.com_acceleration[:, 2])
    return np.stack([-rate[:, 1] / weight, rate[:, 0] / weight], axis=1)


def pendulum_rate(plan: Plan) -> FloatArray:
    """ω² (N,) of the plan's CoM over the pivot of its single-contact step
    (:func:`controllers.phases.pivot_heights`, as :mod:`controllers.step_adjust` takes it), in
    [1/s^2], clipped to [MIN_OMEGA2, MAX_OMEGA2].
    """
    tr = plan.trajectory
    assert tr is not None
    height = np.maximum(tr.com[:, 2] - pivot_heights(plan), 1e-3)
    return np.clip((plan.spec.gravity + tr.com_acceleration[:, 2]) / height, MIN_OMEGA2, MAX_OMEGA2)


def correction(offset: FloatArray, omega2: FloatArray, dt: float) -> FloatArray:
    """Δc (N, k) solving Δc - Δc̈ / ω² = -e with Δc = 0 at both ends (module docstring), by
    central differences: Δc_{i-1} - (2 + ω_i² dt²) Δc_i + Δc_{i+1} = ω_i² dt² e_i.
    """
    n = len(offset)
    if n < 3:  # noqa: PLR2004
        return np.zeros_like(offset)
    h2 = omega2 * dt * dt
    bands = np.zeros((3, n))  # solve_banded's layout: bands[1 + i - j, j] = A[i, j]
    bands[0, 2:] = 1.0  # A[i, i + 1] for the rows 1 .. n - 2
    bands[1] = -(2.0 + h2)
    bands[1, 0] = bands[1, -1] = 1.0  # the boundary rows: Δc_0 = Δc_{n-1} = 0
    bands[2, :-2] = 1.0  # A[i, i - 1] for the rows 1 .. n - 2
    rhs = h2[:, None] * offset
    rhs[0] = rhs[-1] = 0.0
    return np.asarray(solve_banded((1, 1), bands, rhs), dtype=float)


def corrected_plan(plan: Plan, delta: FloatArray, offset: FloatArray, omega2: FloatArray) -> Plan:
    """``plan`` with its CoM samples moved by ``delta`` (N, 2) in x and y, the velocity by central
    differences and the acceleration by ω² (Δc + e) (the filter's equation, with the ``offset`` e
    it was solved for), both the plan's own at the first and last samples (it starts and ends at
    rest); footholds, feet and heights are the plan's.
    """
    tr = plan.trajectory
    assert tr is not None
    com = np.array(tr.com)
    velocity = np.array(tr.com_velocity)
    acceleration = np.array(tr.com_acceleration)
    com[:, :2] += delta
    if len(delta) > 2:  # noqa: PLR2004
        inner = slice(1, -1)  # the boundary rows hold Δc = 0 (and the plan's rest), not the equation
        velocity[inner, :2] += (delta[2:] - delta[:-2]) / (2.0 * tr.dt)
        acceleration[inner, :2] += omega2[inner, None] * (delta[inner] + offset[inner])
    trajectory = replace(tr, com=frozen(com), com_velocity=frozen(velocity), com_acceleration=frozen(acceleration))
    return replace(plan, trajectory=trajectory)


def _stats(offset: FloatArray) -> tuple[tuple[float, float], tuple[float, float]]:
    rms = np.sqrt(np.mean(offset**2, axis=0))
    peak = np.max(np.abs(offset), axis=0)
    return (float(rms[0]), float(rms[1])), (float(peak[0]), float(peak[1]))


def filter_plan(
    model: mujoco.MjModel,
    plan: Plan,
    jt: JointTrajectory,
    passes: int,
    config: IKConfig,
    q_start: NDArray[np.floating],
    robot: RobotDescription,
) -> tuple[Plan, JointTrajectory, FilterReport]:
    """``passes`` filter passes from the IK ``jt`` of ``plan`` (module docstring): the corrected
    plan, the IK along it and what the filter did.

    Raises:
        ValueError: ``passes`` outside [1, MAX_PASSES].
        controllers.errors.UnreachablePlan: the corrected CoM out of the legs' reach beyond
            the ``FILTER_*`` limits.
    """
    if isinstance(passes, bool) or passes not in range(1, MAX_PASSES + 1):
        raise ValueError(f"dynamic filter passes must be in [1, {MAX_PASSES}], got {passes!r}")
    started = time.perf_counter()
    tr = plan.trajectory
    assert tr is not None
    omega2 = pendulum_rate(plan)
    loose = replace(
        config,
        max_com_error=max(config.max_com_error, FILTER_COM_ERROR),
        max_foot_position_error=max(config.max_foot_position_error, FILTER_FOOT_POSITION_ERROR),
        max_foot_orientation_error=max(config.max_foot_orientation_error, FILTER_FOOT_ORIENTATION_ERROR),
    )
    offset = zmp_offset(model, plan, jt, robot)
    before = _stats(offset)
    for _ in range(passes):
        total = correction(offset, omega2, tr.dt)
        current = corrected_plan(plan, total, offset, omega2)
        jt = solve_plan(model, current, config=loose, q_start=q_start, robot=robot)
        new = zmp_offset(model, current, jt, robot)
        residual, offset = new - offset, new
    after = _stats(residual)
    peak = np.max(np.abs(total), axis=0)
    report = FilterReport(
        passes=passes,
        offset_rms=(before[0], after[0]),
        offset_max=(before[1], after[1]),
        correction_max=(float(peak[0]), float(peak[1])),
        ik_com_residual_max=float(np.max(jt.residuals.com)),
        solve_time=time.perf_counter() - started,
    )
    return current, jt, report
