"""Contact measurement against static and sliding cases with known answers."""

import itertools
import math

import mujoco
import numpy as np
import pytest

import planner
from models.robot import describe_foot
from planner.presets import build_preset
from planner.side import Side
from planner.terrain import Board, Terrain
from sim.errors import SimError
from sim.hold import JointHold
from sim.measure import Meter, MeterConfig
from sim.probe import PROBE_MASS, probe_spec
from sim.scene import REST_PENETRATION, add_terrain, build_scene
from sim.simulator import Simulator
from sim.terrain import rasterize


def _probe_on_board(board, mu):
    """The free rigid sole resting on a heightfield made of one tilted board."""
    spec = probe_spec()
    add_terrain(spec, rasterize(Terrain((board,), friction=mu), margin=0.2), mu)
    model = spec.compile()
    data = mujoco.MjData(model)
    quat = board.quat()
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    data.qpos[0:3] = np.array(board.origin) - REST_PENETRATION * rot.reshape(3, 3)[:, 2]
    data.qpos[3:7] = quat
    mujoco.mj_forward(model, data)
    return model, data, Meter(model, {Side.LEFT: describe_foot(model, Side.LEFT)}, root_body=1)


@pytest.fixture(scope="module")
def standing():
    plan = planner.plan(build_preset("flat"))
    scene = build_scene(plan)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    sim = Simulator(scene)
    meter = Meter.for_scene(scene)
    for _ in range(300):
        sim.step(hold(scene.data))
        m = meter.sample(scene.data)
    return scene, m


def test_the_standing_robot_carries_its_weight_on_both_soles(standing):
    scene, m = standing
    assert m.total_force == pytest.approx([0.0, 0.0, scene.weight], abs=1e-3 * scene.weight)
    for side, foot in m.feet.items():
        assert foot.loaded and foot.stance and foot.contacts == 4  # one per sphere, off the grid's edges
        assert foot.normal_force == pytest.approx(scene.weight / 2, rel=0.05)
        # the CoP lies inside the sole rectangle, near its centre
        site = scene.data.site_xpos[scene.robot.feet[side].site]
        assert abs(foot.cop[0] - site[0]) < 0.12 and abs(foot.cop[1] - site[1]) < 0.05
        assert foot.min_margin > 0.999  # flat ground, no tangential load
        assert foot.slip_speed < 1e-5 and not foot.slipping
    assert m.other_contacts == 0
    assert np.array_equal(m.com, scene.data.subtree_com[scene.robot.root_body])


def test_foot_forces_equal_mj_contact_force_in_the_world_frame(standing):
    scene, m = standing
    model, data = scene.model, scene.data
    f6 = np.zeros(6)
    per_foot = {side: np.zeros(3) for side in Side}
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, f6)
        g0, g1 = data.contact[i].geom
        side = next(s for s, f in scene.robot.feet.items() if g0 in f.geoms or g1 in f.geoms)
        # the force acts on geom[1]; the foot is geom[0] on the exact terrain (MuJoCo orders a pair
        # by geom type: sphere before mesh) and geom[1] on a heightfield
        sign = 1.0 if g1 in scene.robot.feet[side].geoms else -1.0
        per_foot[side] += sign * data.contact[i].frame.reshape(3, 3).T @ f6[:3]
    for side in Side:
        assert m.feet[side].force == pytest.approx(per_foot[side], abs=1e-9)


def test_the_pyramidal_fallback_gives_the_same_wrench():
    plan = planner.plan(build_preset("flat"))
    scene = build_scene(plan)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    sim = Simulator(scene)
    for _ in range(50):
        sim.step(hold(scene.data))
    fast = Meter.for_scene(scene).sample(scene.data)
    scene.model.opt.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL  # the meter reads the cone when built
    slow_meter = Meter.for_scene(scene)
    scene.model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    slow = slow_meter.sample(scene.data)
    for side in Side:
        assert slow.feet[side].force == pytest.approx(fast.feet[side].force, abs=1e-9)
        assert slow.feet[side].torque == pytest.approx(fast.feet[side].torque, abs=1e-9)
        assert slow.feet[side].slip_velocity == pytest.approx(fast.feet[side].slip_velocity, abs=1e-9)


@pytest.mark.parametrize(("theta_deg", "mu"), [(10.0, 1.0), (15.0, 0.8), (25.0, 0.6)])
def test_a_sole_on_a_plane_tilted_by_theta_has_margin_one_minus_tan_theta_over_mu(theta_deg, mu):
    theta = math.radians(theta_deg)
    board = Board(-1.0, 1.0, -0.5, 0.5, (0.0, 0.0, 0.3), pitch=theta)
    model, data, meter = _probe_on_board(board, mu)
    for _ in range(300):
        mujoco.mj_step(model, data)
        m = meter.sample(data)
    foot = m.feet[Side.LEFT]
    expected = 1.0 - math.tan(theta) / mu
    assert foot.net_margin == pytest.approx(expected, abs=1e-4)
    # the split between the corners is statically indeterminate, but they bracket the total
    assert m.contacts.margin.min() <= expected + 1e-4 <= m.contacts.margin.max() + 2e-4
    assert np.all(m.contacts.friction == pytest.approx(mu))
    weight = PROBE_MASS * np.linalg.norm(model.opt.gravity)
    assert foot.force == pytest.approx([0.0, 0.0, weight], abs=1e-3 * weight)
    assert foot.normal_force == pytest.approx(weight * math.cos(theta), rel=1e-3)
    assert foot.slip_speed < 1e-4 and not foot.slipping  # creep only


def test_a_sliding_sole_is_a_slip_event_and_its_slip_distance_is_how_far_it_slid():
    theta, mu = math.radians(30.0), 0.3  # tan(theta) = 0.58 > mu
    board = Board(-1.5, 1.5, -0.5, 0.5, (0.0, 0.0, 0.0), pitch=theta)
    model, data, meter = _probe_on_board(board, mu)
    start = data.qpos[0:3].copy()
    for _ in range(300):
        mujoco.mj_step(model, data)
        m = meter.sample(data)
    # a sliding soft contact hops (module docstring): what the sole moves in a gap counts once it
    # is loaded again, so compare at a loaded tick
    for _ in range(200):
        if m.feet[Side.LEFT].loaded:
            break
        mujoco.mj_step(model, data)
        m = meter.sample(data)
    foot = m.feet[Side.LEFT]
    assert foot.loaded and foot.stance and foot.slipping and foot.slip_events == 1
    slid = np.linalg.norm(data.qpos[0:3] - start)
    assert slid > 0.05
    assert foot.slip_distance == pytest.approx(slid, rel=0.03)
    # downhill (-x for a positive pitch), along the board
    assert foot.slip_displacement[0] < 0
    assert abs(foot.slip_displacement @ board.normal()) < 1e-3 * slid


def test_slip_thresholds_are_validated():
    with pytest.raises(SimError, match="slip_speed") as info:
        MeterConfig(slip_speed=-1.0)
    assert type(info.value) is SimError  # the package's own error, with the field in its message


def test_the_com_velocity_is_the_derivative_of_the_com():
    plan = planner.plan(build_preset("flat"))
    scene = build_scene(plan)
    meter = Meter.for_scene(scene)
    sim = Simulator(scene)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    knees = [scene.robot.actuators.names.index(f"{s.value}_knee") for s in Side]
    squat = np.array(hold.q_ref)
    squat[knees] += 0.1  # a smooth squat: the CoM moves down
    hold = JointHold(squat, hold.tau_ff, hold.qpos_adr, hold.dof_adr, hold.ctrl_range)
    samples = []
    for _ in range(60):
        sim.step(hold(scene.data))
        samples.append(meter.sample(scene.data))
    dt = scene.model.opt.timestep
    speeds = []
    for a, b in itertools.pairwise(samples):
        # semi-implicit Euler: q(k+1) = q(k) + dt qdot(k+1), so the difference matches the later velocity
        fd = (b.com - a.com) / dt
        assert fd == pytest.approx(b.com_velocity, abs=2e-3 * np.abs(b.com_velocity).max() + 1e-6)
        speeds.append(np.linalg.norm(b.com_velocity))
    assert max(speeds) > 0.01


def _probe_on_flat_ground():
    return _probe_on_board(Board(-2.0, 2.0, -1.0, 1.0, (0.0, 0.0, 0.0)), 1.0)


def test_a_lift_off_is_not_slip_however_fast_the_sole_moves():
    # the sole rests loaded, then leaves the ground moving sideways at 0.5 m/s with no load: the old
    # meter let the sole centre's velocity stand in for the contacts' through the stance hold and
    # counted that as slip
    model, data, meter = _probe_on_flat_ground()
    for _ in range(200):
        mujoco.mj_step(model, data)
        meter.sample(data)
    data.qpos[2] += 0.01  # off the ground: no contact
    data.qvel[:3] = [0.5, 0.0, 0.2]
    mujoco.mj_forward(model, data)
    worst_distance, worst_speed = 0.0, 0.0
    for _ in range(40):  # longer than the stance hold
        mujoco.mj_step(model, data)
        foot = meter.sample(data).feet[Side.LEFT]
        worst_distance = max(worst_distance, foot.slip_distance)
        worst_speed = max(worst_speed, foot.slip_speed)
    assert not foot.stance and foot.slip_events == 0
    assert worst_speed == 0.0 and worst_distance < 1e-5  # the creep of the resting phase only


def test_a_landing_skid_is_the_touchdown_skid_not_slip():
    model, data, meter = _probe_on_flat_ground()
    data.qpos[2] = 0.002  # 2 mm above the ground, moving forward: it lands sliding
    data.qvel[:3] = [0.15, 0.0, -0.3]
    mujoco.mj_forward(model, data)
    skid_speed, skid_distance, slip_distance, events = 0.0, 0.0, 0.0, 0
    for _ in range(300):
        mujoco.mj_step(model, data)
        foot = meter.sample(data).feet[Side.LEFT]
        if foot.skidding:
            skid_speed = max(skid_speed, foot.slip_speed)
        skid_distance = max(skid_distance, foot.skid_distance)
        slip_distance = max(slip_distance, foot.slip_distance)
        events = foot.slip_events
    assert skid_speed > 0.05  # it landed sliding
    assert skid_distance > 1e-4 and slip_distance < 0.2 * skid_distance
    assert events == 0  # stopped within the skid window (mu = 1 stops 0.15 m/s in ~15 ms)
