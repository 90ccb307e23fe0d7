"""Model lint and physics checks for the MJCF robots under models/.

Menagerie-style checks (every scene compiles and steps with zero warnings, the folder contract,
every element named), plus the numbers models/biped/README.md states: total mass, standing CoM
height, sole placement at the `stand` keyframe, a static PD hold and the contact options.
"""

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

_MODELS = Path(__file__).resolve().parent.parent / "models"
_BIPED = _MODELS / "biped"
_SCENES = sorted(_MODELS.glob("*/scene*.xml"))
_SIDES = ("left", "right")
_LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
_LEG_AXES = ((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0))
_CORNERS = ("front_left", "front_right", "back_left", "back_right")
_SNAKE_CASE = re.compile(r"^[a-z][a-z0-9]*(_[a-z0-9]+)*$")
_NAMED_TYPES = {
    "body": mujoco.mjtObj.mjOBJ_BODY,
    "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM,
    "site": mujoco.mjtObj.mjOBJ_SITE,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR,
}
_COUNTS = {"body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite", "actuator": "nu"}


@pytest.fixture(scope="module")
def biped() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(_BIPED / "scene.xml"))


@pytest.fixture
def stand(biped: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(biped)
    mujoco.mj_resetDataKeyframe(biped, data, biped.key("stand").id)
    mujoco.mj_forward(biped, data)
    return data


def _leg_joint_names() -> list[str]:
    return [f"{side}_{joint}" for side in _SIDES for joint in _LEG_JOINTS]


def _names(model: mujoco.MjModel, kind: str) -> list[str]:
    count = getattr(model, _COUNTS[kind])
    return [mujoco.mj_id2name(model, _NAMED_TYPES[kind], i) for i in range(count)]


def _actuated_addresses(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    joints = model.actuator_trnid[:, 0]
    return model.jnt_qposadr[joints], model.jnt_dofadr[joints]


def _world_contact_force(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Sum of contact forces on geom[1] of every contact, in the world frame, in [N]."""
    total = np.zeros(3)
    f6 = np.zeros(6)
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, f6)
        total += data.contact[i].frame.reshape(3, 3).T @ f6[:3]
    return total


def _torso_tilt(data: mujoco.MjData) -> float:
    """Angle between the torso's z axis and the world's z axis, in [rad]."""
    return float(np.arccos(np.clip(data.body("torso").xmat[8], -1.0, 1.0)))


@pytest.mark.parametrize("scene", _SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_scene_compiles_and_steps_one_second_without_warnings(scene: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    if model.nkey and "stand" in [model.key(i).name for i in range(model.nkey)]:
        mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    base_ctrl = data.ctrl.copy()
    lo, hi = model.actuator_ctrlrange.T
    rng = np.random.default_rng(0)
    for _ in range(round(1.0 / model.opt.timestep)):
        noise = 0.05 * rng.uniform(-1.0, 1.0, model.nu) * (hi - lo) / 2
        data.ctrl[:] = np.clip(base_ctrl + noise, lo, hi)
        mujoco.mj_step(model, data)
    warnings = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert all(n == 0 for n in warnings.values()), warnings
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert data.time == pytest.approx(1.0)


@pytest.mark.parametrize("scene", _SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_robot_is_body_one_so_mink_com_task_sees_the_robot(scene: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(scene))
    assert model.body(1).name == "pelvis"
    assert model.body_rootid[1:].tolist() == [1] * (model.nbody - 1)


def test_required_bodies_sites_and_keyframe_exist(biped: mujoco.MjModel) -> None:
    for body in ("pelvis", "torso", "left_foot", "right_foot"):
        biped.body(body)
    for site in ("left_sole", "right_sole", "imu", "pelvis"):
        biped.site(site)
    stand = biped.key("stand")  # raises KeyError when missing
    np.testing.assert_array_equal(stand.qpos[3:7], [1.0, 0.0, 0.0, 0.0])  # the pelvis upright
    assert stand.ctrl.shape == (biped.nu,) and np.any(stand.ctrl != 0)  # its static torques
    assert biped.joint("root").type == mujoco.mjtJoint.mjJNT_FREE


def test_legs_have_six_hinges_in_order_with_parent_axes(biped: mujoco.MjModel) -> None:
    expected = ["root", *_leg_joint_names()]
    assert _names(biped, "joint") == expected
    for side in _SIDES:
        for joint, axis in zip(_LEG_JOINTS, _LEG_AXES, strict=True):
            j = biped.joint(f"{side}_{joint}")
            assert j.type == mujoco.mjtJoint.mjJNT_HINGE
            np.testing.assert_array_equal(j.axis, axis)
            assert 0.01 <= j.armature[0] <= 0.05
            assert 0.5 <= biped.dof_damping[j.dofadr[0]] <= 1.0
    np.testing.assert_array_equal(biped.joint("left_knee").range, [0.0, 2.4])
    # 0.9 rad of dorsiflexion: flat-footed double support without heel-off (README, joint ranges)
    for side in _SIDES:
        np.testing.assert_array_equal(biped.joint(f"{side}_ankle_pitch").range, [-0.9, 0.9])


def test_twelve_motors_are_named_like_their_joints(biped: mujoco.MjModel) -> None:
    assert _names(biped, "actuator") == _leg_joint_names()


@pytest.mark.parametrize("scene", _SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_hinge_has_one_torque_motor_with_symmetric_limits(scene: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(scene))
    hinges = [n for n in _names(model, "joint") if n != "root"]
    assert _names(model, "actuator") == hinges
    for i in range(model.nu):
        assert model.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        joint = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, model.actuator_trnid[i, 0])
        assert joint == model.actuator(i).name
        assert model.actuator_gear[i, 0] == 1.0
        assert model.actuator_dyntype[i] == mujoco.mjtDyn.mjDYN_NONE
        assert model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE
        lo, hi = model.actuator_ctrlrange[i]
        assert lo == -hi and 50.0 <= hi <= 400.0
        np.testing.assert_array_equal(model.actuator_forcerange[i], model.actuator_ctrlrange[i])


def test_soles_collide_only_through_four_corner_spheres(biped: mujoco.MjModel) -> None:
    colliding = [biped.geom(i).name for i in range(biped.ngeom) if biped.geom_contype[i] or biped.geom_conaffinity[i]]
    spheres = [f"{side}_sole_{corner}" for side in _SIDES for corner in _CORNERS]
    assert sorted(colliding) == sorted([*spheres, "floor"])
    for name in spheres:
        geom = biped.geom(name)
        assert geom.type == mujoco.mjtGeom.mjGEOM_SPHERE
        assert 0.01 <= geom.size[0] <= 0.015
        assert biped.body(geom.bodyid[0]).name == name.split("_sole")[0] + "_foot"


@pytest.mark.parametrize("scene", _SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
@pytest.mark.parametrize("kind", sorted(_NAMED_TYPES))
def test_every_element_is_named_in_unique_lowercase_snake_case(scene: Path, kind: str) -> None:
    model = mujoco.MjModel.from_xml_path(str(scene))
    names = _names(model, kind)
    if kind == "body":
        assert names[0] == "world"
    assert all(names), f"unnamed {kind}: ids {[i for i, n in enumerate(names) if not n]}"
    assert len(set(names)) == len(names), f"duplicate {kind} names in {names}"
    bad = [n for n in names if not _SNAKE_CASE.match(n)]
    assert not bad, f"{kind} names not lowercase snake_case: {bad}"


@pytest.mark.parametrize("robot", sorted(p.parent for p in _MODELS.glob("*/scene.xml")))
def test_model_folder_follows_the_menagerie_contract(robot: Path) -> None:
    for name in (f"{robot.name}.xml", "scene.xml", "README.md", "LICENSE", "CHANGELOG.md"):
        assert (robot / name).is_file(), f"{robot / name} is missing"
    readme = (robot / "README.md").read_text(encoding="utf-8")
    assert re.search(r"MuJoCo\s*(version\s*)?(>=|≥|\d)", readme)
    assert "4.0.1" in readme


def test_total_mass_is_the_papers_subjects(biped: mujoco.MjModel) -> None:
    total = biped.body_subtreemass[1]
    assert total == pytest.approx(70.0, abs=1e-9)
    assert np.all(biped.body_mass[1:] > 0.5)


def test_standing_com_is_about_one_metre_above_the_soles(biped: mujoco.MjModel, stand: mujoco.MjData) -> None:
    com = stand.subtree_com[1]
    assert 0.9 <= com[2] <= 1.05
    soles = np.array([stand.site(f"{side}_sole").xpos for side in _SIDES])
    np.testing.assert_allclose(com[:2], soles.mean(axis=0)[:2], atol=1e-3)


def test_soles_are_flat_on_the_ground_at_stand(biped: mujoco.MjModel, stand: mujoco.MjData) -> None:
    hip_half_width = abs(biped.body("left_thigh").pos[1])
    for side, sign in zip(_SIDES, (1.0, -1.0), strict=True):
        sole = stand.site(f"{side}_sole")
        assert abs(sole.xpos[2]) < 1e-3
        assert sole.xpos[1] == pytest.approx(sign * hip_half_width, abs=1e-3)
        np.testing.assert_allclose(sole.xmat.reshape(3, 3)[:, 2], [0.0, 0.0, 1.0], atol=1e-6)
        np.testing.assert_allclose(sole.xmat.reshape(3, 3)[:, 0], [1.0, 0.0, 0.0], atol=1e-6)
        for corner in _CORNERS:
            geom = stand.geom(f"{side}_sole_{corner}")
            bottom = geom.xpos[2] - biped.geom(geom.id).size[0]
            assert abs(bottom) < 1e-3
    hip = stand.xpos[biped.body("left_thigh").id]
    assert hip[2] == pytest.approx(0.8986, abs=1e-3)
    assert _torso_tilt(stand) < 1e-9
    assert stand.ncon == 8


@pytest.mark.parametrize(
    ("kp", "kd", "feedforward"),
    [(1000.0, 30.0, True), (2000.0, 50.0, False)],
    ids=["pd_plus_keyframe_ctrl", "pure_pd"],
)
def test_pd_hold_keeps_the_stand_pose_balanced_for_two_seconds(
    biped: mujoco.MjModel, stand: mujoco.MjData, kp: float, kd: float, feedforward: bool
) -> None:
    qadr, dadr = _actuated_addresses(biped)
    q_ref = stand.qpos[qadr].copy()
    tau_ff = biped.key("stand").ctrl.copy() if feedforward else np.zeros(biped.nu)
    lo, hi = biped.actuator_ctrlrange.T
    pelvis_z0 = stand.qpos[2]
    soles0 = {side: stand.site(f"{side}_sole").xpos.copy() for side in _SIDES}
    max_drop, max_tilt = 0.0, 0.0
    for _ in range(round(2.0 / biped.opt.timestep)):
        tau = tau_ff + kp * (q_ref - stand.qpos[qadr]) - kd * stand.qvel[dadr]
        stand.ctrl[:] = np.clip(tau, lo, hi)
        mujoco.mj_step(biped, stand)
        max_drop = max(max_drop, abs(stand.qpos[2] - pelvis_z0))
        max_tilt = max(max_tilt, _torso_tilt(stand))
    assert max_drop < 0.02
    assert max_tilt < np.radians(5.0)
    for side in _SIDES:
        assert np.linalg.norm(stand.site(f"{side}_sole").xpos - soles0[side]) < 0.005
    weight = biped.body_subtreemass[1] * -biped.opt.gravity[2]
    force = _world_contact_force(biped, stand)
    assert force[2] == pytest.approx(weight, rel=0.02)
    assert all(n.number == 0 for n in stand.warning)


def _readme_option(name: str) -> str:
    """The value of `name="..."` in the README's quoted <option> element."""
    readme = (_BIPED / "README.md").read_text(encoding="utf-8")
    option = re.search(r"<option\s[^>]*>", readme)
    assert option, "README.md must quote the <option> element"
    value = re.search(rf'\b{name}="([^"]*)"', option.group(0))
    assert value, f"README.md <option> lacks {name}"
    return value.group(1)


def test_contact_options_are_what_the_readme_says(biped: mujoco.MjModel) -> None:
    opt = biped.opt
    assert opt.timestep == float(_readme_option("timestep")) == 0.001
    integrator = mujoco.mjtIntegrator(opt.integrator).name
    assert integrator == f"mjINT_{_readme_option('integrator').upper()}" == "mjINT_IMPLICITFAST"
    cone = mujoco.mjtCone(opt.cone).name
    assert cone == f"mjCONE_{_readme_option('cone').upper()}" == "mjCONE_ELLIPTIC"
    assert opt.impratio == float(_readme_option("impratio")) >= 10.0
    readme = (_BIPED / "README.md").read_text(encoding="utf-8")
    for side in _SIDES:
        for corner in _CORNERS:
            geom = biped.geom(f"{side}_sole_{corner}")
            assert geom.solref[0] >= 2 * opt.timestep
            assert f'solref="{geom.solref[0]:g} {geom.solref[1]:g}"' in readme
            assert geom.condim[0] == 3
            np.testing.assert_allclose(geom.friction, [1.0, 0.02, 0.001])


def test_floor_contacts_use_the_sole_contact_parameters(biped: mujoco.MjModel, stand: mujoco.MjData) -> None:
    assert stand.ncon == 8
    sole_solref = biped.geom("left_sole_front_left").solref
    for i in range(stand.ncon):
        contact = stand.contact[i]
        np.testing.assert_allclose(contact.solref, sole_solref)
        assert contact.dim == 3
        np.testing.assert_allclose(contact.frame[:3], [0.0, 0.0, 1.0], atol=1e-12)


def test_point_foot_variant_stands_on_two_touching_spheres() -> None:
    model = mujoco.MjModel.from_xml_path(str(_BIPED / "scene_point_foot.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("stand").id)
    mujoco.mj_forward(model, data)
    assert _names(model, "joint") == [
        "root",
        *[f"{side}_{joint}" for side in _SIDES for joint in _LEG_JOINTS[:4]],
    ]
    assert model.body_subtreemass[1] == pytest.approx(70.0, abs=1e-9)
    feet = []
    for side in _SIDES:
        sphere = data.geom(f"{side}_point_foot")
        assert abs(sphere.xpos[2] - model.geom(sphere.id).size[0]) < 1e-3
        np.testing.assert_allclose(data.site(f"{side}_foot").xpos, sphere.xpos)
        feet.append(sphere.xpos)
    com = data.subtree_com[1]
    assert 0.9 <= com[2] <= 1.05
    np.testing.assert_allclose(com[:2], np.mean(feet, axis=0)[:2], atol=1e-3)
    assert data.ncon == 2
