"""The dynamic filter (controllers.dynamic_filter): the boundary-value solve, and the whole body's
ZMP brought back to the plan's pivot on a real plan and its IK."""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from controllers.dynamic_filter import (
    MAX_PASSES,
    corrected_plan,
    correction,
    filter_plan,
    pendulum_rate,
)
from controllers.ik import IKConfig, JointTrajectory
from controllers.wbc import WBCConfig
from models.robot import describe_robot
from planner.side import Side
from tests._controllers_common import flat_model, walkable_plan, walkable_trajectory


def test_the_correction_solves_the_pendulum_equation_with_zero_ends() -> None:
    rng = np.random.default_rng(7)
    n, dt = 2001, 1e-3
    t = np.arange(n) * dt
    omega2 = 9.0 + 3.0 * np.sin(3.0 * t)
    offset = np.stack([0.05 * np.sin(7.0 * t), rng.normal(0.0, 0.01, n)], axis=1)
    delta = correction(offset, omega2, dt)
    assert np.all(delta[[0, -1]] == 0.0)
    second = (delta[:-2] - 2.0 * delta[1:-1] + delta[2:]) / dt**2
    residual = delta[1:-1] - second / omega2[1:-1, None] + offset[1:-1]
    assert np.max(np.abs(residual)) < 1e-9


def test_a_steady_offset_is_cancelled_by_the_com_itself_away_from_the_ends() -> None:
    # e = c constant: Δc = -c (1 - (sinh w(T - t) + sinh wt) / sinh wT), the CoM moved against
    # the offset, decaying as exp(-w t) towards the ends
    n, dt, c, w2 = 3001, 1e-3, 0.03, 10.0
    t = np.arange(n) * dt
    w, duration = np.sqrt(w2), t[-1]
    exact = -c * (1.0 - (np.sinh(w * (duration - t)) + np.sinh(w * t)) / np.sinh(w * duration))
    delta = correction(np.full((n, 1), c), np.full(n, w2), dt)
    np.testing.assert_allclose(delta[:, 0], exact, atol=1e-6 * c)
    assert -c < delta[n // 2, 0] < -0.98 * c


def test_the_corrected_plan_moves_only_the_horizontal_com() -> None:
    plan = walkable_plan()
    tr = plan.trajectory
    assert tr is not None
    n = len(tr.t)
    delta = np.zeros((n, 2))
    delta[:, 0] = 0.01 * np.sin(np.linspace(0.0, np.pi, n))
    out = corrected_plan(plan, delta, np.zeros((n, 2)), pendulum_rate(plan))
    assert out.trajectory is not None
    np.testing.assert_allclose(out.trajectory.com[:, 0] - tr.com[:, 0], delta[:, 0], atol=1e-15)
    np.testing.assert_array_equal(out.trajectory.com[:, 1:], tr.com[:, 1:])
    np.testing.assert_array_equal(out.trajectory.com_acceleration[:, 2], tr.com_acceleration[:, 2])
    for side, foot in tr.feet.items():
        np.testing.assert_array_equal(out.trajectory.feet[side].position, foot.position)
    assert out.footholds == plan.footholds


def inverse_dynamics_zmp(model: mujoco.MjModel, jt: JointTrajectory, z_c: float, root: int) -> np.ndarray:
    """(N, 2): where on the plane z = z_c the wrench that MuJoCo's inverse dynamics needs at the
    floating base (gravity and every body's inertia, mj_inverse, contacts off so that the floor
    takes none of it) has no horizontal moment."""
    free = copy.deepcopy(model)
    free.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    joint = free.body_jntadr[root]
    assert free.jnt_type[joint] == mujoco.mjtJoint.mjJNT_FREE
    dof = free.jnt_dofadr[joint]
    data = mujoco.MjData(free)
    out = np.empty((len(jt.t), 2))
    for k in range(len(jt.t)):
        data.qpos[:], data.qvel[:], data.qacc[:] = jt.q[k], jt.qd[k], jt.qdd[k]
        mujoco.mj_inverse(free, data)
        force = data.qfrc_inverse[dof : dof + 3]  # world frame, at the root's origin
        torque = data.xmat[root].reshape(3, 3) @ data.qfrc_inverse[dof + 3 : dof + 6]  # body frame
        origin = data.xpos[root]
        h = origin[2] - z_c
        out[k] = (origin[0] - (torque[1] + h * force[0]) / force[2], origin[1] + (torque[0] - h * force[1]) / force[2])
    return out


def test_the_filter_brings_the_whole_body_zmp_to_the_plans_pivot() -> None:
    model, plan, jt = flat_model(), walkable_plan(), walkable_trajectory()
    robot = describe_robot(model)
    tr = plan.trajectory
    assert tr is not None
    g = plan.spec.gravity
    pivot = tr.com[:, :2] - tr.com[:, 2:] * tr.com_acceleration[:, :2] / (g + tr.com_acceleration[:, 2:])
    single = tr.feet[Side.LEFT].contact ^ tr.feet[Side.RIGHT].contact  # the pivot is the stance sole's

    def rms_off_pivot(trajectory: JointTrajectory) -> np.ndarray:
        off = (inverse_dynamics_zmp(model, trajectory, 0.0, robot.root_body) - pivot)[single]
        return np.sqrt(np.mean(off**2, axis=0))

    filtered, jt2, report = filter_plan(model, plan, jt, 2, IKConfig(), jt.q[0], robot)
    before, after = rms_off_pivot(jt), rms_off_pivot(jt2)
    # measured by MuJoCo's inverse dynamics, independently of the filter's own model: the legs'
    # angular momentum puts the ZMP 15 cm (rms) off the pivot in single support; filtered, 6 mm
    assert before[0] > 0.1
    assert after[0] < 0.1 * before[0]
    assert after[1] < 0.2 * before[1]
    # the filter's own account agrees in kind: the offset it starts from and what it leaves
    for axis in (0, 1):
        assert report.offset_rms[1][axis] < 0.3 * report.offset_rms[0][axis]
    assert filtered.trajectory is not None
    moved = np.max(np.abs(filtered.trajectory.com[:, :2] - tr.com[:, :2]), axis=0)
    np.testing.assert_allclose(moved, report.correction_max)
    assert 0.0 < moved[0] < 0.05
    assert float(np.max(jt2.residuals.com)) < 1e-3  # the IK follows the corrected CoM


@pytest.mark.parametrize("value", [-1, MAX_PASSES + 1, True, 1.5])
def test_the_controller_config_refuses_a_bad_pass_count(value: object) -> None:
    with pytest.raises(ValueError, match="dynamic_filter"):
        WBCConfig(dynamic_filter=value)  # type: ignore[arg-type]


def test_the_filter_refuses_zero_passes() -> None:
    model, plan, jt = flat_model(), walkable_plan(), walkable_trajectory()
    with pytest.raises(ValueError, match="passes"):
        filter_plan(model, plan, jt, 0, IKConfig(), jt.q[0], describe_robot(model))
