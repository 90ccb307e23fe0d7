"""Corner sensing (``WBCConfig.corner_sensing``): a flat stance foot in double support pushes
only on the sole corners whose contact switches are closed.

A rigid four-corner sole on uneven ground stands on three corners; a QP that places the CoP over
the fourth tips the sole onto the other diagonal, and the trailing foot rocks and slips before its
lift-off (issue 12 §1). The robustness section's ``terrain_noise`` family compares the walks.
"""

import math

import mujoco
import numpy as np
import pytest
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

from controllers.contacts import ContactSensor, edge_tangential_map, shared_tangential_map
from controllers.wbc import WBCConfig, WholeBodyController
from models.contract import CORNERS
from models.robot import describe_robot
from planner.side import Side

FORCE_TOL = 2.0  # N, OSQP at eps 1e-4 on forces of a few hundred N
RAISED = CORNERS.index("back_left")  # the corner the tests open


def _standing(config: WBCConfig) -> tuple[mujoco.MjModel, mujoco.MjData, WholeBodyController]:
    model = flat_model()
    data = mujoco.MjData(model)
    data.qpos[:] = walkable_trajectory().q[0]
    mujoco.mj_forward(model, data)
    return model, data, WholeBodyController(model, walkable_plan(), walkable_trajectory(), config)


def test_the_sensor_reports_each_corner_and_a_rolled_foot_opens_one_side() -> None:
    model = flat_model()
    data = mujoco.MjData(model)
    data.qpos[:] = walkable_trajectory().q[0]
    data.qpos[2] -= 0.001  # 1 mm into the ground: MuJoCo's contacts are penetrating pairs
    mujoco.mj_forward(model, data)
    sensor = ContactSensor(model, describe_robot(model))
    corners = sensor.corners(data)
    assert all(corners[s].tolist() == [True] * 4 for s in Side)
    assert sensor.touching(data) == dict.fromkeys(Side, True)
    # roll the left ankle: the sole turns about its x axis, one side lifts
    joint = model.joint("left_ankle_roll")
    data.qpos[joint.qposadr[0]] += 0.05
    mujoco.mj_forward(model, data)
    left = sensor.corners(data)[Side.LEFT]
    assert int(left.sum()) == 2
    on = [CORNERS[i] for i in range(4) if left[i]]
    assert on[0].split("_")[1] == on[1].split("_")[1]  # one side edge: both left or both right corners
    assert sensor.corners(data)[Side.RIGHT].all()
    data.qpos[2] += 0.05  # the whole robot lifted: nothing touches
    mujoco.mj_forward(model, data)
    assert not any(c.any() for c in sensor.corners(data).values())
    assert sensor.touching(data) == dict.fromkeys(Side, False)


def test_a_subset_with_every_corner_is_the_flat_feet_shared_map() -> None:
    corners = describe_robot(flat_model()).feet[Side.LEFT].sole.corners
    np.testing.assert_allclose(edge_tangential_map(corners, np.ones(4, bool)), shared_tangential_map(corners))


@pytest.mark.parametrize("sensing", [0, 1])
def test_in_double_support_an_open_corner_carries_nothing_and_the_others_the_weight(sensing: int) -> None:
    model, data, wbc = _standing(WBCConfig(corner_sensing=sensing))
    real = wbc.sensor.corners

    def one_open(d: mujoco.MjData) -> dict[Side, np.ndarray]:
        out = real(d)
        out[Side.LEFT][RAISED] = False
        return out

    wbc.sensor.corners = one_open  # type: ignore[method-assign]
    for _ in range(10):
        result = wbc.compute(data)
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
    result = wbc.compute(data)
    assert result.qp.success and all(result.stance[s] for s in Side)  # double support
    weight = float(model.body_subtreemass[1]) * 9.81
    total = sum(result.forces[s] for s in Side)
    assert abs(total[2] - weight) < 0.01 * weight
    fz = result.corner_forces[Side.LEFT][:, 2]
    ft = np.linalg.norm(result.corner_forces[Side.LEFT][:, :2], axis=1)
    others = np.arange(4) != RAISED
    assert (fz[others] >= wbc.config.min_normal_force - FORCE_TOL).all()
    assert (ft <= wbc.mu_qp * fz + FORCE_TOL).all()
    if sensing:
        assert abs(fz[RAISED]) < FORCE_TOL and ft[RAISED] < FORCE_TOL
    else:  # all four push, the open one too
        assert fz[RAISED] > wbc.config.min_normal_force - FORCE_TOL
    # after the release time with its switch closed again, the corner pushes again
    wbc.sensor.corners = real  # type: ignore[method-assign]
    for _ in range(math.ceil(wbc.config.corner_release / model.opt.timestep) + 2):
        result = wbc.compute(data)
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
    assert result.corner_forces[Side.LEFT][RAISED, 2] > wbc.config.min_normal_force - FORCE_TOL


def test_corner_sensing_is_zero_or_one() -> None:
    with pytest.raises(ValueError, match="corner_sensing"):
        WBCConfig(corner_sensing=2)
    with pytest.raises(ValueError, match="corner_release"):
        WBCConfig(corner_release=-1.0)


def test_in_single_support_the_stance_foot_keeps_all_four_corners() -> None:
    """Restricted in single support too, a walk on 10 mm of unknown bumps fell (the class
    docstring); there the stance foot pushes on every corner whatever its switches say."""
    plan, jt = walkable_plan(), walkable_trajectory()
    hold = next(f for f in plan.footholds if f.lift_time is not None)  # the first to lift
    stance = hold.foot.other
    t = hold.lift_time + 0.1  # early in that swing: the other foot alone in stance
    k = int(np.searchsorted(jt.t, t))
    model = flat_model()
    data = mujoco.MjData(model)
    data.qpos[:] = jt.q[k]
    data.qvel[:] = jt.qd[k]
    data.qpos[2] -= 0.001  # the stance sole 1 mm into the ground
    data.time = float(jt.t[k])
    for sensing in (0, 1):
        wbc = WholeBodyController(model, plan, jt, WBCConfig(corner_sensing=sensing))
        real = wbc.sensor.corners

        def one_open(d: mujoco.MjData, real=real) -> dict[Side, np.ndarray]:
            out = real(d)
            out[stance][RAISED] = False
            return out

        wbc.sensor.corners = one_open  # type: ignore[method-assign]
        result = wbc.compute(data)
        assert result.qp.success and result.stance[stance] and not result.stance[hold.foot]
        assert result.corner_forces[stance][RAISED, 2] > wbc.config.min_normal_force - FORCE_TOL


def test_a_single_corner_takes_the_whole_shear_and_no_yaw_moment() -> None:
    corners = describe_robot(flat_model()).feet[Side.LEFT].sole.corners
    on = np.array([False, False, True, False])
    k = edge_tangential_map(corners, on).reshape(4, 3, 7)
    np.testing.assert_allclose(k[2, :2, 4:6], np.eye(2))  # F_t on the one corner
    assert not k[:, :2, 6].any()  # M_z acts on nothing
    assert not k[[0, 1, 3], :2, :].any()  # the others carry no shear
