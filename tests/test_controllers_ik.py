"""controllers.ik: tiny residuals on a walkable plan, typed errors naming step and time."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

import planner
from controllers.errors import InvalidPlan, ModelMismatch, NonFiniteValue, UnreachablePlan
from controllers.ik import IKConfig, differentiate, solve_plan
from models.errors import StanceUnreachable
from models.robot import describe_robot
from models.stance import solve_stance
from planner.presets import build_preset
from planner.side import Side
from sim.scene import build_scene


def test_ik_tracks_a_walkable_flat_plan_with_tiny_residuals() -> None:
    jt = walkable_trajectory()
    plan = walkable_plan()
    assert jt.q.shape == (len(plan.trajectory.t), flat_model().nq)
    worst = jt.residuals.worst()
    assert worst["com"] < 1e-4
    assert worst["torso orientation"] < 1e-4
    for side in Side:
        assert worst[f"{side.value} foot position"] < 1e-4
        contact = plan.trajectory.feet[side].contact
        # in stance the sole orientation is tracked exactly; in swing it may tilt at a joint limit
        assert jt.residuals.foot_orientation[side][contact].max() < 1e-4
        assert jt.residuals.foot_orientation[side].max() < IKConfig().max_swing_orientation_error


def test_ik_velocities_and_accelerations_are_smooth_and_finite() -> None:
    jt = walkable_trajectory()
    assert np.isfinite(jt.qd).all() and np.isfinite(jt.qdd).all()
    assert np.abs(jt.qd[:, 6:]).max() < 15.0  # rad/s
    assert np.abs(jt.qdd[:, 6:]).max() < 500.0  # rad/s^2, no joint-limit snap
    # at rest at both ends
    assert np.abs(jt.qd[0]).max() < 1e-3 and np.abs(jt.qd[-1]).max() < 1e-3


def test_without_a_start_configuration_the_ik_starts_in_the_plan_start_stance() -> None:
    model, plan = flat_model(), walkable_plan()
    data = mujoco.MjData(model)
    data.qpos[:] = walkable_trajectory().q[0]
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.subtree_com[1], plan.start.com_rest, atol=1e-5)
    for foothold in plan.footholds[:2]:
        site = model.site(f"{foothold.foot.value}_sole").id
        np.testing.assert_allclose(data.site_xpos[site], foothold.position, atol=1e-5)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3)[:, 2], [0, 0, 1], atol=1e-5)


def test_differentiate_recovers_a_constant_joint_velocity() -> None:
    model = flat_model()
    q0 = model.key("stand").qpos.copy()
    v = np.zeros(model.nv)
    v[[0, 5, 9]] = [0.3, 0.2, -1.0]  # base x, base yaw (body frame), left knee
    q = np.empty((50, model.nq))
    for k in range(50):
        q[k] = q0
        mujoco.mj_integratePos(model, q[k], v, 1e-3 * k)
    qd, qdd = differentiate(model, q, 1e-3)
    np.testing.assert_allclose(qd, np.tile(v, (50, 1)), atol=1e-9)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-6)


def test_a_start_stance_with_the_com_too_high_is_unreachable_naming_the_legs() -> None:
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "3", "com_height": "1.3"}))
    with pytest.raises(StanceUnreachable, match="legs 0.970 m hip to sole") as info:
        solve_plan(flat_model(), plan)
    assert info.value.com_error > 0.1


def test_steps_too_long_for_the_legs_are_unreachable_naming_the_step_time_and_joint() -> None:
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "3", "step_length": "0.8"}))
    model = flat_model()
    com_rest, feet = plan.start_targets()
    q_start = solve_stance(model, com_rest, feet, config=None).qpos  # the stance itself is reachable
    with pytest.raises(UnreachablePlan) as info:
        solve_plan(model, plan, q_start=q_start)
    err = info.value
    assert err.step == 0 and 0.5 < err.time < plan.steps[0].apex_time and err.quantity == "com"
    assert err.joints and all(j.endswith(("_knee", "_hip_pitch", "_ankle_pitch")) for j in err.joints)
    assert f"t = {err.time:.3f} s" in str(err) and "step 0" in str(err) and "shorten step_length" in str(err)
    assert f"legs {describe_robot(model).leg_length:.3f} m hip to sole" in str(err)


def test_a_crouched_long_stance_is_unreachable_at_the_ankle_dorsiflexion_limit() -> None:
    overrides = {"n_steps": "3", "com_height": "0.85", "step_length": "0.45"}
    plan = planner.plan(build_preset("flat", overrides=overrides))
    with pytest.raises(StanceUnreachable, match=r"left_ankle_pitch = -0\.900 \(range \[-0\.9, 0\.9\]\)") as info:
        solve_plan(flat_model(), plan)
    assert "left_ankle_pitch" in info.value.joints


def test_a_non_finite_plan_sample_is_refused_before_mink_sees_it() -> None:
    plan = walkable_plan()
    tr = plan.trajectory
    com = np.array(tr.com)
    com[5, 2] = np.nan
    bad = replace(plan, trajectory=replace(tr, com=com))
    with pytest.raises(NonFiniteValue, match=r"sample 5"):
        solve_plan(flat_model(), bad)


def test_a_partial_plan_is_rejected() -> None:
    plan = replace(walkable_plan(), complete=False, failure="test")
    with pytest.raises(InvalidPlan, match="not walkable"):
        solve_plan(flat_model(), plan)


def test_the_ik_starts_from_the_scene_start_configuration_it_is_given() -> None:
    plan = walkable_plan()
    scene = build_scene(plan)
    q_scene = np.array(scene.data.qpos)
    jt = solve_plan(scene.model, plan, q_start=q_scene)
    # the scene's stance is lowered by REST_PENETRATION (25 um); the first IK sample lifts it back
    dq = np.zeros(scene.model.nv)
    mujoco.mj_differentiatePos(scene.model, dq, 1.0, q_scene, jt.q[0])
    assert 0.0 < np.abs(dq).max() < 1e-4
    assert jt.iterations[0] >= 1  # solved from q_scene, not from an already converged stance pose
    default = walkable_trajectory()
    assert np.abs(jt.q[10:] - default.q[10:]).max() < 1e-6  # the same trajectory once converged


@pytest.mark.parametrize("kind", ["shape", "nan"])
def test_a_malformed_start_configuration_is_refused(kind: str) -> None:
    model = flat_model()
    bad = np.array(model.key("stand").qpos)
    if kind == "shape":
        bad, error = bad[:-1], ModelMismatch
    else:
        bad[7], error = np.nan, NonFiniteValue
    with pytest.raises(error, match="q_start"):
        solve_plan(model, walkable_plan(), q_start=bad)
