"""models/: the one robot description (read from the MJCF, checked against the naming contract),
the one name lookup, the one stance solver, and both bipeds held to their anthropometric tables."""

from __future__ import annotations

import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

import models
from experiments.config import body_of
from models.anthropometry import derive
from models.errors import ContractError, InvalidTarget, NameNotFound, RobotError, RobotFileError, StanceUnreachable
from models.lookup import lookup
from models.robot import DEFAULT_ROBOT, describe_robot, load_robot, robot_digest, robot_scene
from models.stance import solve_stance
from planner.body import REFERENCE_BODY
from planner.side import Side

MODELS = Path(models.__file__).resolve().parent
ROBOTS = {"biped": (1.83, 70.0), "biped_160": (1.60, 55.0)}
XML_PRECISION = 6e-5  # m and kg m^2 relative: the MJCF files print 4 significant digits


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request: pytest.FixtureRequest) -> models.RobotDescription:
    return load_robot(MODELS / request.param)


def _scene_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(robot_scene(DEFAULT_ROBOT)))


def test_lookup_errors_list_the_valid_names() -> None:
    with pytest.raises(NameNotFound, match="left_sole_front_left") as info:
        lookup(_scene_model(), mujoco.mjtObj.mjOBJ_GEOM, "left_heel")
    assert isinstance(info.value, RobotError)
    assert "'left_heel'" in str(info.value)


def test_the_description_reads_the_sole_rectangle_and_its_edges_from_the_spheres() -> None:
    robot = load_robot(DEFAULT_ROBOT)
    for side in Side:
        sole = robot.feet[side].sole
        assert sole.length == pytest.approx(0.24, abs=1e-12) and sole.width == pytest.approx(0.10, abs=1e-12)
        np.testing.assert_allclose(sole.centre, 0.0, atol=1e-12)
        np.testing.assert_allclose(sole.toe, [[0.12, 0.05, 0.0], [0.12, -0.05, 0.0]], atol=1e-12)
        np.testing.assert_allclose(sole.heel, [[-0.12, 0.05, 0.0], [-0.12, -0.05, 0.0]], atol=1e-12)
        assert sole.reach == pytest.approx(0.1325)
        assert sole.corners.flags.writeable is False


def test_the_description_reads_legs_limits_and_mass_from_the_model() -> None:
    robot = load_robot(DEFAULT_ROBOT)
    model = _scene_model()
    for side in Side:
        leg = robot.legs[side]
        assert (leg.thigh, leg.shank, leg.ankle_height) == pytest.approx((0.4484, 0.4502, 0.0714), abs=1e-12)
        assert leg.hip[1] == pytest.approx(side.sign * 0.09)
        assert model.joint(robot.knee_joints[side]).name == f"{side.value}_knee"
    assert robot.leg_length == pytest.approx(0.97)
    assert robot.straight_com_height == pytest.approx(1.0680, abs=1e-4)
    assert robot.total_mass == pytest.approx(70.0) and robot.timestep == 0.001
    knee = robot.joint_names.index("left_knee")
    np.testing.assert_array_equal(robot.joint_range[knee], [0.0, 2.4])
    assert robot.actuators.tau_max[knee] == 300.0 and robot.actuators.tau_min[knee] == -300.0
    np.testing.assert_array_equal(robot.stand_qpos, model.key("stand").qpos)


def test_the_planner_reference_body_is_models_biped() -> None:
    assert body_of(load_robot(DEFAULT_ROBOT)) == REFERENCE_BODY


@pytest.mark.parametrize("robot_name", sorted(ROBOTS))
def test_each_biped_is_its_anthropometric_derivation(robot_name: str) -> None:
    height, mass = ROBOTS[robot_name]
    a = derive(height, mass)
    model = mujoco.MjModel.from_xml_path(str(MODELS / robot_name / "scene.xml"))
    robot = describe_robot(model)
    assert robot.total_mass == pytest.approx(mass, abs=1e-9) == pytest.approx(a.total_mass)
    leg = robot.legs[Side.LEFT]
    for got, want in ((leg.thigh, a.thigh_length), (leg.shank, a.shank_length), (leg.ankle_height, a.ankle_height)):
        assert got == pytest.approx(want, abs=XML_PRECISION)
    assert 2 * leg.hip[1] == pytest.approx(a.hip_separation, abs=2 * XML_PRECISION)
    sole = robot.feet[Side.LEFT].sole
    assert (sole.length, sole.width) == pytest.approx((a.sole_length, a.sole_width), abs=2 * XML_PRECISION)
    for body, segment in (
        ("pelvis", a.pelvis),
        ("torso", a.torso),
        ("left_thigh", a.thigh),
        ("left_shank", a.shank),
        ("left_foot", a.foot),
    ):
        b = model.body(body)
        assert b.mass[0] == pytest.approx(segment.mass, rel=1e-9), body
        np.testing.assert_allclose(b.ipos, segment.com, atol=XML_PRECISION, err_msg=body)
        np.testing.assert_allclose(b.inertia, segment.inertia, rtol=1e-3, err_msg=body)


def test_a_robot_folder_resolves_to_its_scene_and_bad_paths_are_named(tmp_path: Path) -> None:
    assert robot_scene(DEFAULT_ROBOT) == DEFAULT_ROBOT / "scene.xml"
    with pytest.raises(RobotFileError, match="robot path"):
        robot_scene(tmp_path / "none")
    with pytest.raises(RobotFileError, match="scene.xml"):
        robot_scene(tmp_path)


def _broken_copy(tmp_path: Path, old: str, new: str) -> Path:
    folder = tmp_path / "robot"
    shutil.copytree(DEFAULT_ROBOT, folder)
    xml = folder / "biped.xml"
    text = xml.read_text()
    assert old in text
    xml.write_text(text.replace(old, new))
    return folder


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ('body name="torso"', 'body name="chest"', "torso"),
        ('name="left_sole_back_right"', 'name="left_sole_heel"', "left_sole_back_right"),
        ('<site name="left_sole" pos="0.05 0 -0.0714"/>', '<site name="left_sole" pos="0.05 0 -0.06"/>', "plane"),
        ('<motor name="left_knee" joint="left_knee"', '<motor name="left_knee" joint="left_hip_yaw"', "exactly once"),
        ('<key name="stand"', '<key name="home"', "stand"),
    ],
    ids=["no_torso", "no_corner", "site_off_plane", "unactuated", "no_stand_key"],
)
def test_a_model_breaking_the_naming_contract_is_refused_with_the_reason(
    tmp_path: Path, old: str, new: str, match: str
) -> None:
    with pytest.raises(ContractError, match=match):
        load_robot(_broken_copy(tmp_path, old, new))


def test_the_robot_digest_follows_the_included_robot_file(tmp_path: Path) -> None:
    same = tmp_path / "same"
    shutil.copytree(DEFAULT_ROBOT, same)
    assert robot_digest(same) == robot_digest(DEFAULT_ROBOT)
    changed = _broken_copy(tmp_path, 'range="0 2.4"', 'range="0 2.3"')
    assert robot_digest(changed) != robot_digest(DEFAULT_ROBOT)


def test_solve_stance_reaches_the_stand_targets_from_a_displaced_start() -> None:
    model = _scene_model()
    feet = {Side.LEFT: ((0.1, 0.09, 0.0), (1, 0, 0, 0)), Side.RIGHT: ((0.1, -0.09, 0.0), (1, 0, 0, 0))}
    result = solve_stance(model, (0.1, 0.0, 1.0), feet)
    assert result.com_error < 1e-6 and result.torso_error < 1e-6
    assert all(e.position < 1e-6 and e.orientation < 1e-6 for e in result.foot_errors.values())
    assert result.iterations < 50
    lo, hi = model.jnt_range[1:].T
    q = result.qpos[7:]
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_stance_targets_are_refused(bad: float) -> None:
    model = _scene_model()
    feet = {Side.LEFT: ((0.0, 0.09, 0.0), (1, 0, 0, 0))}
    with pytest.raises(InvalidTarget, match="com"):
        solve_stance(model, (0.0, bad, 1.0), feet)
    with pytest.raises(InvalidTarget, match="left sole position"):
        solve_stance(model, (0.0, 0.0, 1.0), {Side.LEFT: ((bad, 0.09, 0.0), (1, 0, 0, 0))})
    with pytest.raises(InvalidTarget, match="quat"):
        solve_stance(model, (0.0, 0.0, 1.0), {Side.LEFT: ((0.0, 0.09, 0.0), (0, 0, 0, 0))})


def test_an_unreachable_com_raises_with_the_best_pose_and_the_robot_size() -> None:
    model = _scene_model()
    feet = {Side.LEFT: ((0.0, 0.09, 0.0), (1, 0, 0, 0)), Side.RIGHT: ((0.0, -0.09, 0.0), (1, 0, 0, 0))}
    with pytest.raises(StanceUnreachable, match="legs 0.970 m hip to sole") as info:
        solve_stance(model, (0.0, 0.0, 1.5), feet)  # straight legs reach 1.068 m
    assert info.value.com_error > 0.4
    assert max(e.position for e in info.value.foot_errors.values()) < 1e-3  # the soles win
    assert info.value.qpos.shape == (model.nq,)


def test_the_robot_must_be_body_1() -> None:
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='box'><geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(ContractError, match="body 1"):
        solve_stance(model, (0, 0, 1), {Side.LEFT: ((0, 0, 0), (1, 0, 0, 0))})


def test_every_models_error_is_a_robot_error() -> None:
    for name in models.__all__:
        obj = getattr(models, name)
        if isinstance(obj, type) and issubclass(obj, Exception):
            assert issubclass(obj, RobotError), name


def test_the_stance_solver_stands_both_robots_on_their_soles(robot: models.RobotDescription) -> None:
    model = mujoco.MjModel.from_xml_path(str(robot.path))
    half = robot.legs[Side.LEFT].hip[1]
    feet = {side: ((0.0, side.sign * half, 0.0), (1, 0, 0, 0)) for side in Side}
    com = (0.0, 0.0, 0.94 * robot.straight_com_height)
    result = solve_stance(model, com, feet, robot=robot)
    assert result.com_error < 1e-6
