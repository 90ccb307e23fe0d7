"""Where the hips are for a CoM: the segment model (planner.hip_model, reach.hip_model) against the
biped's own kinematics and mass distribution in MuJoCo."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

import models
from planner.hip_model import headings, hip_centres, segment_com
from planner.presets import build_preset
from planner.reach import ankles
from planner.side import Side
from planner.spec import ReachSpec, SpecError, spec_from_dict, spec_to_dict

LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def _postures(n: int, rng: np.random.Generator) -> tuple[mujoco.MjModel, list[mujoco.MjData]]:
    """``n`` random leg postures of the biped with its pelvis upright, turned by a random yaw."""
    model = mujoco.MjModel.from_xml_path(str(models.robot_scene()))
    out = []
    for _ in range(n):
        d = mujoco.MjData(model)
        yaw = rng.uniform(-0.5, 0.5)
        d.qpos[:3] = rng.uniform(-0.3, 0.3, 3) + np.array([0.0, 0.0, 1.0])
        d.qpos[3:7] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        for side in Side:
            for j in LEG_JOINTS:
                jid = model.joint(f"{side.value}_{j}").id
                lo, hi = model.jnt_range[jid]
                d.qpos[model.jnt_qposadr[jid]] = rng.uniform(max(lo, -1.0), min(hi, 1.0))
        mujoco.mj_kinematics(model, d)
        mujoco.mj_comPos(model, d)
        out.append(d)
    return model, out


def _feet(model: mujoco.MjModel, data: list[mujoco.MjData], r: ReachSpec) -> dict[Side, tuple[np.ndarray, np.ndarray]]:
    feet = {}
    for side in Side:
        site = model.site(models.contract.sole_site(side)).id
        pos = np.array([d.site_xpos[site] for d in data])
        rot = np.array([d.site_xmat[site].reshape(3, 3) for d in data])
        feet[side] = (ankles(pos, rot, r), rot)
    return feet


def test_the_segment_model_is_the_biped_s_own_com_for_any_leg_posture():
    r = replace(build_preset("flat").reach, hip_model="segments")
    model, data = _postures(40, np.random.default_rng(3))
    feet = _feet(model, data, r)
    hips = {s: np.array([d.xanchor[model.joint(f"{s.value}_hip_pitch").id] for d in data]) for s in Side}
    pelvis = (hips[Side.LEFT] + hips[Side.RIGHT]) / 2.0
    psi = np.array([2.0 * math.atan2(d.qpos[6], d.qpos[3]) for d in data])
    com = np.array([d.subtree_com[1] for d in data])
    np.testing.assert_allclose(segment_com(pelvis, psi, feet, r), com, atol=1e-6)
    # the keyframe model's fixed offsets are centimetres off in the same postures
    fixed = com - np.array([r.com_ahead_of_hip, 0.0, r.com_above_hip])
    assert np.max(np.linalg.norm(fixed - pelvis, axis=1)) > 0.03


def test_the_hips_solve_the_segment_model_for_a_com_and_the_feet():
    r = replace(ReachSpec(), hip_model="segments")
    model, data = _postures(20, np.random.default_rng(5))
    feet = _feet(model, data, r)
    psi = headings(feet)
    pelvis = np.array([d.xanchor[model.joint("left_hip_pitch").id] for d in data])
    com = segment_com(pelvis, psi, feet, r)
    out = hip_centres(com, r, feet)
    lateral = np.column_stack([-np.sin(psi), np.cos(psi), np.zeros_like(psi)])
    for side in Side:
        np.testing.assert_allclose(out[side], pelvis + side.sign * r.hip_width * lateral, atol=1e-8)


def test_the_keyframe_model_needs_no_feet_and_the_segment_model_does():
    from planner.reach import hip_pair

    com = np.array([[0.0, 0.0, 1.0]])
    r = ReachSpec()
    out = hip_pair(com, r)
    np.testing.assert_allclose(out[Side.LEFT], [[-r.com_ahead_of_hip, r.hip_width, 1.0 - r.com_above_hip]])
    with pytest.raises(ValueError, match="segments"):
        hip_pair(com, replace(r, hip_model="segments"))


def test_the_circular_mean_heading_of_two_soles():
    def rz(a: float) -> np.ndarray:
        return np.array([[[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]]])

    feet = {Side.LEFT: (np.zeros((1, 3)), rz(3.0)), Side.RIGHT: (np.zeros((1, 3)), rz(-3.0))}
    assert abs(abs(headings(feet)[0]) - math.pi) < 1e-12  # not 0: the mean of +-3 rad across +-pi


def test_the_robot_s_segments_fill_the_spec_and_bad_values_are_named():
    base = spec_to_dict(build_preset("flat"))
    assert "hip_model" not in base["reach"] and "thigh_mass" not in base["reach"]  # the defaults
    ok = spec_from_dict({**base, "reach": {**base["reach"], "hip_model": "segments", "thigh_mass": 0.12}})
    assert ok.reach is not None and ok.reach.hip_model == "segments" and ok.reach.thigh_mass == 0.12
    assert spec_from_dict(spec_to_dict(ok)) == ok
    with pytest.raises(SpecError, match=r"reach\.hip_model"):
        spec_from_dict({**base, "reach": {**base["reach"], "hip_model": "ik"}})
    with pytest.raises(SpecError, match=r"reach\.thigh_mass"):
        spec_from_dict({**base, "reach": {**base["reach"], "thigh_mass": 0.3, "shank_mass": 0.2}})
    with pytest.raises(SpecError, match=r"reach\.foot_mass"):
        spec_from_dict({**base, "reach": {**base["reach"], "foot_mass": 0.5}})


def test_segment_hips_put_the_planned_ankle_where_the_ik_would():
    """On a heel-to-toe plan the segment model's stance dorsiflexion is larger where a leg trails:
    the legs' mass behind the hips moves the hips forward of the keyframe model's."""
    over = {
        "step_length": "0.6",
        "apex_velocity": "0.7",
        "com_height": "1.0",
        "reach.rolling": "true",
        "com_surface": '"reach"',
        "reach.rockers": "true",
    }
    import planner
    from planner.reach import sample_legs

    p = planner.plan(build_preset("flat", overrides=over))
    tr = p.trajectory
    assert tr is not None and p.spec.reach is not None
    r = p.spec.reach
    key = sample_legs(tr, r)
    seg = sample_legs(tr, replace(r, hip_model="segments"))
    diff = np.nanmax(seg[Side.LEFT][1] - key[Side.LEFT][1])
    assert math.radians(1.0) < diff < math.radians(10.0), math.degrees(diff)


def test_a_swinging_sole_pitches_toes_down_for_as_long_as_its_ankle_needs():
    """The airborne toe-off ("swing" roll, planner.rolling) covers the swinging ankle's need into
    mid-swing, where the knee flexes most: on 3 cm rises at 0.35 m steps (heel-to-toe) the
    swinging ankle needed 72 deg of dorsiflexion (the limit is 51.6) when the roll had to be back
    at zero by half the swing."""
    import planner
    from planner.plan import ContactMode
    from planner.reach import hip_pair, leg
    from planner.rotations import matrices_from_quats

    over = {
        "step_length": "0.35",
        "apex_velocity": "0.45",
        "max_rise": "0.03",
        "com_height": "0.95",
        "step_width": "0.225",
        "lift_fraction": "0",
        "reach.rolling": "true",
        "com_surface": '"reach"',
        "reach.rockers": "true",
        "double_support_fraction": "0",
        "reach.hip_model": '"segments"',
    }
    p = planner.plan(build_preset("inclined", seed=2, overrides=over))
    tr, r = p.trajectory, p.spec.reach
    assert tr is not None and r is not None
    rots = {s: matrices_from_quats(tr.feet[s].quat) for s in Side}
    pair = hip_pair(tr.com, r, {s: (tr.feet[s].position, rots[s]) for s in Side})
    for side in Side:
        _, dorsi = leg(pair[side], ankles(tr.feet[side].position, rots[side], r), rots[side], r)
        swing = np.asarray(tr.feet[side].mode) == ContactMode.SWING
        assert np.max(dorsi[swing]) < r.dorsiflexion + math.radians(1.0), (side, math.degrees(np.max(dorsi[swing])))
