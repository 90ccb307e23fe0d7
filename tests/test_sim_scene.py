"""Sole drop tests and the start-stance scene (the robot description and the stance solver are
tested in test_robot_description.py)."""

import mujoco
import numpy as np
import pytest

import planner
from models.errors import RobotFileError, StanceUnreachable
from planner.presets import build_preset, preset_names
from planner.side import Side
from sim.errors import SceneError
from sim.probe import drop_sole
from sim.scene import REST_PENETRATION, build_scene
from sim.terrain import plan_bounds, rasterize

SETTLE_TOL = 1e-3  # m: a settled sole within a millimetre of the planner's surface
SOLE_TOL = 2e-3  # m, soles at their footholds
PENETRATION = 1e-3  # m, deepest initial contact accepted


def _standable(name):
    return planner.plan(build_preset(name))


def _foothold(plan, side):
    return next(f for f in plan.footholds[:2] if f.foot is side)


@pytest.mark.parametrize("name", preset_names())
def test_a_dropped_sole_settles_within_1_mm_of_every_preset_surface(name):
    plan = planner.plan(build_preset(name))
    f = plan.footholds[1]
    hf = rasterize(plan.terrain, margin=0.5, bounds=plan_bounds(plan))
    result = drop_sole(hf, plan.terrain, plan.terrain.friction, f.position, f.quat, drop=0.02, duration=1.0)
    assert abs(result.settle_error) < SETTLE_TOL
    assert result.tilt_error < 1e-3
    assert 4 <= result.max_contacts < 50  # inside MuJoCo's per-pair cap


@pytest.fixture(scope="module", params=preset_names())
def standing(request):
    return build_scene(_standable(request.param))


def test_build_scene_places_the_robot_on_every_preset_start_stance(standing):
    scene, plan = standing, standing.plan
    data = scene.data
    for side, foot in scene.robot.feet.items():
        target = _foothold(plan, side)
        assert np.linalg.norm(data.site_xpos[foot.site] - np.array(target.position)) < SOLE_TOL
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[foot.site])
        assert abs(abs(quat @ np.array(target.quat)) - 1.0) < 1e-6
    assert np.linalg.norm(data.subtree_com[scene.robot.root_body] - np.array(plan.start.com_rest)) < 1e-3
    dist = np.array([data.contact[i].dist for i in range(data.ncon)])
    assert dist.min() > -PENETRATION
    assert dist.min() == pytest.approx(-REST_PENETRATION, abs=2e-5)
    touching = {int(g) for i in range(data.ncon) for g in data.contact[i].geom}
    assert all(g in touching for foot in scene.robot.feet.values() for g in foot.geoms)
    assert np.all(data.qvel == 0) and np.all(data.ctrl == 0)


def test_the_terrain_friction_is_the_effective_one():
    plan = planner.plan(build_preset("flat", overrides={"friction": "0.4"}))
    scene = build_scene(plan)
    data = scene.data
    # one contact per sole sphere: at the default step width the corner spheres lie off the
    # heightfield's triangle edges (on an edge a sphere gets a second contact)
    assert data.ncon == 8
    assert all(data.contact[i].friction[0] == pytest.approx(0.4) for i in range(data.ncon))
    sole = scene.robot.feet[Side.LEFT].geoms[0]
    assert scene.model.geom_friction[sole][0] == 1.0  # the sole's own, which MuJoCo's max would pick


def test_reset_restores_the_initial_state(standing):
    q0 = standing.data.qpos.copy()
    standing.data.qpos[0] += 0.1
    standing.data.time = 3.0
    standing.reset()
    assert np.array_equal(standing.data.qpos, q0)
    assert standing.data.time == 0.0


def test_the_scene_describes_its_own_compiled_model():
    scene = build_scene(_standable("flat"))
    model, robot = scene.model, scene.robot
    assert model.body(robot.root_body).name == "pelvis" and robot.root_body == 1
    assert model.body(robot.torso_body).name == "torso"
    names = [model.geom(g).name for g in scene.terrain_geoms]
    assert names and all(n.startswith("terrain_") for n in names) and scene.hfield == -1
    assert scene.solids is not None and scene.heightfield is None
    assert len(names) == len(scene.solids.prisms)
    assert model.site(robot.feet[Side.RIGHT].site).name == "right_sole"
    assert model.geom(robot.feet[Side.LEFT].geoms[0]).name == "left_sole_front_left"
    for i, name in enumerate(robot.actuators.names):
        joint = model.joint(name)
        assert robot.actuators.qpos[i] == joint.qposadr[0] and robot.actuators.dof[i] == joint.dofadr[0]
    assert scene.mass == pytest.approx(70.0)


def test_a_missing_robot_file_is_a_robot_file_error():
    with pytest.raises(RobotFileError, match="robot path"):
        build_scene(_standable("flat"), robot="/nonexistent/robot.xml")


def test_a_given_qpos_that_penetrates_the_terrain_is_refused():
    plan = _standable("flat")
    scene = build_scene(plan)
    q = scene.data.qpos.copy()
    q[2] -= 0.01
    with pytest.raises(SceneError, match="penetration"):
        build_scene(plan, qpos=q)


def test_a_crouched_long_stance_is_out_of_the_biped_reach_and_the_error_says_so():
    # feet 0.45 m apart under a CoM 0.85 m above them: the trailing ankle would need more than
    # its 0.9 rad of dorsiflexion
    with pytest.raises(StanceUnreachable, match="CoM error") as info:
        build_scene(planner.plan(build_preset("flat", overrides={"step_length": "0.45", "com_height": "0.85"})))
    # the soles are hard constraints: only the CoM misses
    assert max(e.position for e in info.value.foot_errors.values()) < 1e-6
    assert info.value.com_error > 0.03


def test_a_noisy_terrain_scene_stands_on_the_noise_without_penetrating():
    from sim.terrain import HeightNoise

    # the feet where this check was set up (step width 0.2 m): the rest depth of the deepest
    # contact depends on the noise's slope under that sphere
    plan = planner.plan(build_preset("flat", overrides={"step_width": "0.2"}))
    scene = build_scene(plan, noise=HeightNoise(0.005, 0.1), rng=np.random.default_rng(2))
    data = scene.data
    dist = np.array([data.contact[i].dist for i in range(data.ncon)])
    assert data.ncon > 0
    assert -PENETRATION < dist.min() < 0  # touching, within the noise's local slope of the rest depth
    assert dist.min() == pytest.approx(-REST_PENETRATION, abs=2e-5)
    assert scene.heightfield.noise is not None
    assert np.abs(scene.heightfield.heights).max() > 0.005  # the noise is there


def test_the_public_api_is_importable_and_every_error_is_a_sim_error():
    import sim

    for name in sim.__all__:
        assert hasattr(sim, name), name
    errors = [getattr(sim, n) for n in sim.__all__ if isinstance(getattr(sim, n), type)]
    errors = [e for e in errors if issubclass(e, Exception)]
    # the robot's own errors (naming contract, stance) are models.RobotError, not sim's
    assert len(errors) == 7 and all(issubclass(e, sim.SimError) for e in errors)
