"""controllers.wbc and its parts: static QP evidence, contact maps, the failure policy, the schedule."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

import planner
from controllers.contacts import local_wrench_map, pyramid_matrix, shared_tangential_map, wrench_matrix
from controllers.ik import solve_plan
from controllers.policy import MODE_HOLD, MODE_OK, MODE_SAFE, FailurePolicy, FailurePolicyConfig, TickFailure
from controllers.qp_backend import QPSettings, QPSolution, SparseQP
from controllers.schedule import ContactSchedule, ScheduleConfig
from controllers.tasks import jacobian_rate_product, orientation_error
from controllers.wbc import TickResult, WBCConfig, WholeBodyController
from models.robot import describe_robot
from planner.presets import build_preset
from planner.side import Side

TORQUE_SLACK = 1e-6  # N m, the clip in WholeBodyController._torques
FORCE_TOL = 2.0  # N, OSQP at eps 1e-4 on forces of a few hundred N


def _standing() -> tuple[mujoco.MjModel, mujoco.MjData, WholeBodyController]:
    model = flat_model()
    data = mujoco.MjData(model)
    data.qpos[:] = walkable_trajectory().q[0]
    mujoco.mj_forward(model, data)
    return model, data, WholeBodyController(model, walkable_plan(), walkable_trajectory())


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_the_standing_qp_carries_the_weight_inside_the_cones_and_torque_limits() -> None:
    model, data, wbc = _standing()
    for _ in range(20):
        result = wbc.compute(data)
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
    result = wbc.compute(data)
    weight = float(model.body_subtreemass[1]) * 9.81
    total = sum(result.forces[s] for s in Side)
    assert result.mode == MODE_OK and result.qp.success
    assert abs(total[2] - weight) < 0.01 * weight
    assert np.linalg.norm(total[:2]) < FORCE_TOL
    for side in Side:
        assert result.stance[side]
        fz = result.corner_forces[side][:, 2]
        ft = np.linalg.norm(result.corner_forces[side][:, :2], axis=1)
        assert (fz >= WBCConfig().min_normal_force - FORCE_TOL).all()
        assert (ft <= wbc.mu_qp * fz + FORCE_TOL).all()
    lo, hi = model.actuator_ctrlrange.T
    assert (result.torque >= lo - TORQUE_SLACK).all() and (result.torque <= hi + TORQUE_SLACK).all()
    assert result.qp.primal_residual < 1e-2 and result.qp.dual_residual < 1e-2
    assert np.abs(result.qdd).max() < 0.5  # nearly static


def test_the_wrench_matrix_equals_the_corner_point_jacobians() -> None:
    model = flat_model()
    data = mujoco.MjData(model)
    data.qpos[:] = model.key("stand").qpos
    data.qpos[7:] += np.random.default_rng(1).normal(scale=0.1, size=model.nv - 6)
    mujoco.mj_forward(model, data)
    robot = describe_robot(model)
    rng = np.random.default_rng(2)
    side = Side.LEFT
    site = robot.feet[side].site
    corners = robot.feet[side].sole.corners
    r_site = data.site_xmat[site].reshape(3, 3)
    r_force = _rotation(rng)
    phi = rng.normal(size=12)
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jp, jr, site)
    via_site = np.vstack([jp, jr]).T @ wrench_matrix(r_site, corners, r_force) @ phi
    via_points = np.zeros(model.nv)
    for i, c in enumerate(corners):
        point = data.site_xpos[site] + r_site @ c
        jc = np.zeros((3, model.nv))
        mujoco.mj_jac(model, data, jc, None, point, robot.feet[side].body)
        via_points += jc.T @ (r_force @ phi[3 * i : 3 * i + 3])
    np.testing.assert_allclose(via_site, via_points, atol=1e-10)


def test_the_shared_shear_map_reproduces_the_foot_wrench_and_splits_a_shear_equally() -> None:
    corners = describe_robot(flat_model()).feet[Side.RIGHT].sole.corners
    k = shared_tangential_map(corners)
    e = local_wrench_map(corners)
    v = np.array([100.0, 150.0, 200.0, 250.0, 30.0, -20.0, 4.0])
    w = e @ v
    np.testing.assert_allclose(w[:3], [30.0, -20.0, 700.0])
    np.testing.assert_allclose(w[5], 4.0)  # yaw moment
    np.testing.assert_allclose(w[3], np.sum(corners[:, 1] * v[:4]))  # M_x = sum y_i f_n,i
    shear_only = k @ np.array([0, 0, 0, 0, 40.0, 0, 0])
    np.testing.assert_allclose(shear_only.reshape(4, 3)[:, 0], 10.0)
    # the pyramid is inscribed in the cone: its corners lie on the cone, everything it admits
    # lies inside, and along a sole axis it admits mu cos(pi / 8) of the normal force
    c = pyramid_matrix(0.8)
    assert c.shape == (32, 12)
    for angle in (np.arange(8) + 0.5) * np.pi / 4:  # the pyramid's corners
        phi = np.tile([0.8 * 10 * np.cos(angle), 0.8 * 10 * np.sin(angle), 10.0], 4)
        assert (c @ phi <= 1e-9).all()
    rng = np.random.default_rng(0)
    for _ in range(200):
        phi = np.tile([*rng.uniform(-10.0, 10.0, 2), 10.0], 4)
        if (c @ phi <= 0).all():
            assert np.hypot(phi[0], phi[1]) <= 0.8 * phi[2] + 1e-12
    along = 0.8 * np.cos(np.pi / 8) * 10
    assert (c @ np.tile([along, 0.0, 10.0], 4) <= 1e-9).all()
    assert (c @ np.tile([along * 1.001, 0.0, 10.0], 4) > 0).any()


def test_the_finite_difference_jdot_qdot_matches_the_com_acceleration_of_a_coasting_motion() -> None:
    model = flat_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    q0 = model.key("stand").qpos.copy()
    v = rng.normal(scale=0.5, size=model.nv)
    dt = 1e-3

    def com_and_jac(t: float) -> tuple[np.ndarray, np.ndarray]:
        data.qpos[:] = q0
        mujoco.mj_integratePos(model, data.qpos, v, t)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSubtreeCom(model, data, jac, 1)
        return data.subtree_com[1].copy(), jac

    c_prev, j_prev = com_and_jac(-dt)
    c_now, j_now = com_and_jac(0.0)
    c_next, _ = com_and_jac(dt)
    # q_ddot = 0 along the motion (constant tangent velocity), so c_ddot = J_dot q_dot
    fd_acc = (c_next - 2 * c_now + c_prev) / dt**2
    np.testing.assert_allclose(jacobian_rate_product(j_now, j_prev, v, dt), fd_acc, atol=2e-2 * np.abs(fd_acc).max())
    np.testing.assert_allclose(j_now @ v, (c_next - c_prev) / (2 * dt), atol=1e-5)


def test_orientation_error_is_the_rotation_vector_between_frames() -> None:
    rng = np.random.default_rng(4)
    r = _rotation(rng)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    angle = 0.7
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rot = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    np.testing.assert_allclose(orientation_error(rot @ r, r), angle * axis, atol=1e-12)


class _FailingSolver(SparseQP):
    """Fails ``count`` consecutive solves starting at solve number ``start``."""

    def __init__(self, wbc: WholeBodyController, start: int, count: int):
        super().__init__(wbc.p_mask, wbc.a_mask, QPSettings())
        self.calls = 0
        self.start, self.count = start, count

    def solve(self, *args: np.ndarray) -> QPSolution:
        self.calls += 1
        sol = super().solve(*args)
        if self.start <= self.calls < self.start + self.count:
            return replace(sol, status="maximum iterations reached", status_val=2, success=False, x=None, y=None)
        return sol


def _run(wbc: WholeBodyController, model: mujoco.MjModel, data: mujoco.MjData, ticks: int) -> list[TickResult]:
    out = []
    for _ in range(ticks):
        result = wbc.compute(data)
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
        out.append(result)
    return out


def test_an_injected_failed_solve_holds_the_last_torques_then_recovers() -> None:
    model, data, probe = _standing()
    held = WBCConfig(qp_fallback=0)  # the fallback (the default) would solve the failed ticks again
    wbc = WholeBodyController(model, walkable_plan(), walkable_trajectory(), held, solver=None)
    wbc.qp = _FailingSolver(wbc, start=10, count=3)
    results = _run(wbc, model, data, 20)
    del probe
    modes = [r.mode for r in results]
    assert modes[9:12] == [MODE_HOLD] * 3 and modes[12] == MODE_OK
    for r in results[9:12]:
        np.testing.assert_array_equal(r.torque, results[8].torque)  # the last valid torques, not the solve's x
        assert not r.qp.success and r.qp.status == "maximum iterations reached"
        assert all(np.all(f == 0) for f in r.forces.values())
    assert not wbc.failed and wbc.failure is None


def test_more_failed_ticks_than_hold_ticks_end_in_safe_mode_and_flag_the_failure() -> None:
    model, data, _ = _standing()
    config = WBCConfig(qp_fallback=0)
    wbc = WholeBodyController(model, walkable_plan(), walkable_trajectory(), config)
    wbc.qp = _FailingSolver(wbc, start=5, count=1000)
    results = _run(wbc, model, data, 5 + config.policy.hold_ticks + 5)
    modes = [r.mode for r in results]
    hold = config.policy.hold_ticks
    assert modes[4 : 4 + hold] == [MODE_HOLD] * hold
    assert set(modes[4 + hold :]) == {MODE_SAFE}
    assert wbc.failed and wbc.failure is not None
    assert f"{hold + 1} consecutive failed ticks" in wbc.failure and "maximum iterations reached" in wbc.failure
    lo, hi = model.actuator_ctrlrange.T
    safe = results[-1].torque
    assert (safe >= lo).all() and (safe <= hi).all()


def test_the_policy_state_machine_holds_then_goes_safe_and_stays_there() -> None:
    policy = FailurePolicy(
        FailurePolicyConfig(hold_ticks=2, safe_kp=10.0, safe_kd=1.0), -np.ones(2) * 50, np.ones(2) * 50
    )
    q, qd = np.zeros(2), np.zeros(2)
    good = np.array([1.0, -1.0])
    tau, mode = policy.apply(good, q, qd, None)
    assert mode == MODE_OK and np.array_equal(tau, good)
    tau, mode = policy.apply(None, q, qd, TickFailure("fail 1", 0.001, "qp"))
    assert mode == MODE_HOLD and np.array_equal(tau, good)
    tau, mode = policy.apply(None, q, qd, TickFailure("fail 2", 0.002, "qp"))
    assert mode == MODE_HOLD and np.array_equal(tau, good)
    tau, mode = policy.apply(None, q + 0.1, qd, TickFailure("fail 3", 0.003, "qp"))
    assert mode == MODE_SAFE and policy.failed and policy.failure is not None and "fail 3" in policy.failure
    assert policy.detail is not None and policy.detail.time == 0.003 and policy.detail.quantity == "qp"
    np.testing.assert_allclose(tau, 0.0)  # the pose on entering safe mode is the hold target
    tau, mode = policy.apply(good, q + 0.2, qd + 1.0, None)  # a success no longer helps
    assert mode == MODE_SAFE
    np.testing.assert_allclose(tau, 10.0 * (0.1 - 0.2) - 1.0 * 1.0)


def test_the_schedule_switches_an_early_touching_foot_to_stance_and_logs_it() -> None:
    plan = walkable_plan()
    schedule = ContactSchedule(plan, ScheduleConfig(early_window=0.05, late_timeout=0.1))
    land = next(f for f in plan.footholds if f.step == 1)
    side = land.foot
    zero = {s: np.zeros(3) for s in Side}
    both = dict.fromkeys(Side, True)
    lift = next(f for f in plan.footholds if f.foot is side and f.step is None).lift_time
    assert lift is not None
    phases = schedule.update(lift + 0.001, {side: False, side.other: True}, zero)
    assert not phases[side].stance and phases[side].foothold is land
    # a contact right after lift-off is a scuff, not a touchdown
    phases = schedule.update(lift + 0.01, both, zero)
    assert not phases[side].stance and schedule.scuffs
    t_early = land.land_time - 0.03
    phases = schedule.update(t_early, both, zero)
    assert phases[side].stance and phases[side].foothold is land
    event = schedule.touchdowns[-1]
    assert event.step == 1 and event.delay == pytest.approx(-0.03)


def test_the_schedule_holds_a_late_foot_in_swing_then_times_out_as_a_failure() -> None:
    plan = walkable_plan()
    schedule = ContactSchedule(plan, ScheduleConfig(early_window=0.05, late_timeout=0.1))
    land = next(f for f in plan.footholds if f.step == 1)
    side = land.foot
    zero = {s: np.zeros(3) for s in Side}
    air = {side: False, side.other: True}
    schedule.update(land.land_time - 0.2, air, zero)
    phases = schedule.update(land.land_time + 0.05, air, zero)
    assert not phases[side].stance and phases[side].late and schedule.failure is None
    schedule.update(land.land_time + 0.11, air, zero)
    assert schedule.failure is not None and "touchdown timeout" in schedule.failure and "step 1" in schedule.failure


def test_the_soft_friction_pyramid_is_opt_in_and_validated() -> None:
    from controllers.wbc import WBCConfig

    with pytest.raises(ValueError, match="friction_hard"):
        WBCConfig(friction_hard=0.5)  # below friction_safety
    with pytest.raises(ValueError, match="friction_hard"):
        WBCConfig(friction_hard=1.2)
    with pytest.raises(ValueError, match="friction_slack_weight"):
        WBCConfig(friction_hard=0.95, friction_slack_weight=0.0)
    assert WBCConfig().friction_hard == 0.0  # off by default: the hard pyramid at friction_safety


def test_a_late_touchdown_leaves_the_only_stance_foot_its_load(monkeypatch: pytest.MonkeyPatch) -> None:
    """The unload ramp before a planned lift-off acts only while the other foot stands. Without
    double support (the heel-to-toe gait's), a landing foot 10 ms late leaves the stance foot the
    only support past its planned lift-off: its wrench is the one a controller without any unload
    ramp chooses (the clock unloaded it before, by 37 N here; issue 11: on ``inclined`` a
    touchdown 20 ms late took the single support from 840 to 370 N).
    """
    model = flat_model()
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "3", "double_support_fraction": "0"}))
    traj = solve_plan(model, plan)
    first = min((f for f in plan.footholds if f.lift_time is not None), key=lambda f: f.lift_time or 0.0)
    side = first.foot  # swings first, and is sensed in the air past its landing
    land = next(f for f in plan.footholds if f.foot is side and f.land_time > 0)
    stance = next(f for f in plan.footholds if f.foot is side.other and f.land_time <= 0)
    assert first.lift_time is not None and stance.lift_time == pytest.approx(land.land_time)

    def late(config: WBCConfig) -> TickResult:
        wbc = WholeBodyController(model, plan, traj, config)
        sensed = wbc.sensor.corners

        def airborne(d: mujoco.MjData) -> dict[Side, np.ndarray]:
            out = dict(sensed(d))
            out[side] = np.zeros_like(out[side])
            return out

        monkeypatch.setattr(wbc.sensor, "corners", airborne)
        data = mujoco.MjData(model)
        assert first.lift_time is not None
        for time in (first.lift_time + 0.001, land.land_time + 0.01):  # the plan's state, the foot airborne
            k = int(np.argmin(np.abs(traj.t - time)))
            data.qpos[:], data.qvel[:], data.time = traj.q[k], traj.qd[k], time
            result = wbc.compute(data)
        assert result.qp.success and result.stance[side.other] and not result.stance[side]
        return result

    ramped, unramped = late(WBCConfig()), late(WBCConfig(unload_time=0.0))
    np.testing.assert_allclose(ramped.forces[side.other], unramped.forces[side.other], atol=FORCE_TOL)
