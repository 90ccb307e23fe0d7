"""The legs' reach, toe-off and strikes, and the reach CoM surface (planner.reach, planner.rolling,
planner.reach_surface)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import planner
from experiments.heel_toe import CASE_NAMES, HEEL_TOE, Run
from planner.cli import main as planner_main
from planner.plan import ContactMode
from planner.presets import build_preset
from planner.reach import ankles, fold_length, format_reach, hips, knee_of, least_pitch, leg, reach_length, rolled
from planner.rotations import matrices_from_quats
from planner.side import Side
from planner.spec import ReachSpec, SpecError, spec_from_dict, spec_to_dict

# 0.6 m steps at about 0.8 m/s, with start and stop stances half a step long (as the heel-to-toe presets)
LONG = {
    "step_length": "0.6",
    "apex_velocity": "0.63",
    "com_height": "1.0",
    "n_steps": "6",
    "start.foot_x": "-0.3",
    "stop.foot_x": "3.3",
}


def test_a_straight_leg_reaches_exactly_its_length_and_a_vertical_one_needs_only_the_knee_angle():
    r = ReachSpec(knee_min=0.0, margin=0.0)
    assert reach_length(r) == pytest.approx(r.thigh + r.shank, abs=1e-12)
    ankle = np.array([[0.0, 0.0, 0.0]])
    hip = np.array([[0.0, 0.0, r.thigh + r.shank]])
    slack, dorsi = leg(hip, ankle, np.eye(3)[None], r)
    assert slack[0] == pytest.approx(0.0, abs=1e-12) and dorsi[0] == pytest.approx(0.0, abs=1e-6)
    # a knee bent by 2a with thigh = shank puts the shank a forward of the hip-ankle line
    eq = ReachSpec(thigh=0.45, shank=0.45)
    a = 0.3
    hip = np.array([[0.0, 0.0, 0.9 * math.cos(a)]])
    _, dorsi = leg(hip, ankle, np.eye(3)[None], eq)
    assert dorsi[0] == pytest.approx(a, abs=1e-9)


def test_a_rolled_sole_keeps_its_edge_on_the_foothold():
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(5, 3))
    q = rng.normal(size=(5, 4))
    rot = matrices_from_quats(q)
    pitch = rng.uniform(-0.5, 0.5, size=5)
    for edge in (0.12, -0.12):
        p2, r2 = rolled(pos, rot, edge, pitch)
        before = pos + rot @ np.array([edge, 0.0, 0.0])
        after = p2 + r2 @ np.array([edge, 0.0, 0.0])
        np.testing.assert_allclose(after, before, atol=1e-12)
        np.testing.assert_allclose(np.einsum("nji,nj->ni", rot, r2[:, :, 1]), np.tile([0, 1, 0], (5, 1)), atol=1e-12)


def test_toe_off_relieves_the_trailing_ankle():
    r = ReachSpec()
    pos, rot = np.zeros((1, 3)), np.eye(3)[None]
    hip = np.array([[0.35, 0.0, 0.75]])  # far ahead: a flat foot would dorsiflex past its limit
    _, flat = leg(hip, ankles(pos, rot, r), rot, r)
    assert flat[0] > r.dorsiflexion - r.ankle_margin
    need = least_pitch(hip, pos, rot, r.toe, 1.0, r.toe_off_max, r)
    assert 0 < need[0] < r.toe_off_max
    p2, r2 = rolled(pos, rot, r.toe, need)
    _, rolled_dorsi = leg(hip, ankles(p2, r2, r), r2, r)
    assert rolled_dorsi[0] <= r.dorsiflexion - r.ankle_margin


def _long_flat(**extra: str) -> planner.Plan:
    return planner.plan(build_preset("flat", overrides={**LONG, "reach.rolling": "true", **extra}))


def test_long_steps_roll_heel_to_toe_only_in_double_support_and_the_pose_is_smooth():
    p = _long_flat()
    tr = p.trajectory
    assert tr is not None
    modes = {s: tr.feet[s].mode for s in Side}
    assert any((m == ContactMode.TOE).any() for m in modes.values())
    assert any((m == ContactMode.HEEL).any() for m in modes.values())
    for side in Side:
        foot, other = tr.feet[side], tr.feet[side.other]
        rolling = (foot.mode == ContactMode.TOE) | (foot.mode == ContactMode.HEEL)
        assert np.all(other.contact[rolling])  # never in single support
        assert np.all(foot.contact == (foot.mode != ContactMode.SWING))
        # velocity is the derivative of position, and the sole never jumps
        dp = np.gradient(foot.position, tr.dt, axis=0)
        assert np.max(np.abs(dp[1:-1] - foot.velocity[1:-1])) < 2e-3
        assert np.max(np.linalg.norm(np.diff(foot.position, axis=0), axis=1)) < 0.01
        # while it rolls on its toe, the toe edge stays on the foothold
        toe = foot.mode == ContactMode.TOE
        for hold in (f for f in p.footholds if f.foot is side):
            on = toe & (tr.t >= hold.land_time) & (tr.t <= (hold.lift_time or np.inf))
            if on.any():
                e = foot.position[on] + matrices_from_quats(foot.quat[on]) @ np.array([p.spec.reach.toe, 0, 0])
                np.testing.assert_allclose(
                    e, np.tile(np.array(hold.position) + np.array([p.spec.reach.toe, 0, 0]), (len(e), 1)), atol=1e-9
                )


def test_without_rolling_the_long_steps_are_reported_out_of_reach_and_with_it_they_are_not():
    flat_feet = _long_flat(**{"reach.rolling": "false"})
    heel_toe = _long_flat(com_surface='"reach"')
    assert flat_feet.trajectory is not None
    for foot in flat_feet.trajectory.feet.values():
        assert set(np.unique(foot.mode).tolist()) <= {ContactMode.FLAT, ContactMode.SWING}
    assert not all(x.ok for x in flat_feet.reach)
    assert all(x.ok for x in heel_toe.reach)
    assert all(x.toe_off > 0 for x in heel_toe.reach[1:])


def test_the_reach_surface_lowers_the_com_where_a_leg_is_short_and_nowhere_else():
    fixed = _long_flat(**{"com_height": "1.05", "reach.rolling": "false"})
    reach = _long_flat(**{"com_height": "1.05", "reach.rolling": "false", "com_surface": '"reach"'})
    assert min(x.margin for x in fixed.reach) < fixed.spec.reach.margin - 0.005
    assert min(x.margin for x in reach.reach) >= reach.spec.reach.margin - 1e-6
    assert reach.info["reach_passes"] >= 2
    top = max(v[1] for v in reach.surface.vertices)
    assert top <= 1.05 + 1e-12 and min(v[1] for v in reach.surface.vertices) < 1.05 - 0.01


def test_plan_json_names_the_modes_and_the_reach(tmp_path):
    p = _long_flat()
    d = json.loads(p.to_json())
    assert set(d["trajectory"]["left_mode"]) <= {"flat", "toe", "heel", "swing"}
    assert len(d["trajectory"]["right_pitch"]) == len(d["trajectory"]["t"])
    assert {"step", "margin", "dorsiflexion", "toe_off", "strike", "knee_flexion", "ok"} <= set(d["reach"][0])


def test_spec_reach_table_round_trips_and_bad_values_name_their_field():
    spec = build_preset("inclined")
    assert spec.com_surface == "reach" and spec.reach is not None and spec.reach.rolling
    assert spec_from_dict(spec_to_dict(spec)) == spec
    raw = spec_to_dict(build_preset("flat"))
    raw["reach"] = {"thigh": 0.0, "toe_off_max_deg": 95.0, "rolling": "yes"}
    with pytest.raises(SpecError) as err:
        spec_from_dict(raw)
    text = str(err.value)
    assert "reach.thigh" in text and "reach.toe_off_max_deg" in text and "reach.rolling" in text
    raw = spec_to_dict(build_preset("flat"))
    del raw["reach"]
    raw["com_surface"] = "reach"
    with pytest.raises(SpecError, match=r"reach: expected a \[reach\] table"):
        spec_from_dict(raw)


def test_the_presets_fill_the_reach_table_from_the_body():
    from dataclasses import replace

    from planner.body import REFERENCE_BODY

    small = replace(
        REFERENCE_BODY,
        leg_length=0.848,
        sole_length=0.21,
        sole_width=0.087,
        thigh=0.392,
        shank=0.394,
        com_above_hip=0.0856,
    )
    r = build_preset("flat", body=small).reach
    assert r is not None and (r.thigh, r.shank, r.com_above_hip) == (0.392, 0.394, 0.0856)
    assert build_preset("flat").reach.thigh == REFERENCE_BODY.thigh
    assert not build_preset("flat").reach.rolling and build_preset("flat").com_surface == "fixed"


def test_planner_check_prints_the_reach_and_strict_fails_on_a_step_out_of_reach(tmp_path, capsys):
    spec_path = tmp_path / "long.toml"
    assert (
        planner_main(
            ["preset", "flat", "--out", str(spec_path), *[a for k, v in LONG.items() for a in ("--set", f"{k}={v}")]]
        )
        == 0
    )
    capsys.readouterr()
    assert planner_main(["check", str(spec_path), "--json", str(tmp_path / "c.json")]) == 0
    out = capsys.readouterr().out
    assert "reach: legs 0.895 m hip to ankle" in out and "OUT OF REACH" in out
    rows = json.loads((tmp_path / "c.json").read_text())["reach"]
    assert len(rows) == 6 and not all(r["ok"] for r in rows)
    assert planner_main(["check", str(spec_path), "--strict"]) == 1


def test_the_biped_walks_long_steps_heel_to_toe_with_line_contacts_on_the_rolling_edge():
    """0.45 m steps at a 1.0 m CoM: every step rolls about its toe (about 22 deg); the QP pushes a
    rolling foot only at its edge's corners, the toe edge stays put, and the walk ends upright."""
    import mujoco

    from models.contract import CORNERS, TOE_CORNERS
    from tests._controllers_common import standing_on

    p = planner.plan(
        build_preset(
            "flat",
            overrides={
                "step_length": "0.45",
                "com_height": "1.0",
                "n_steps": "4",
                "reach.rolling": "true",
                "com_surface": '"reach"',
            },
        )
    )
    tr = p.trajectory
    assert tr is not None
    assert all(x.ok for x in p.reach) and all(x.toe_off > math.radians(5) for x in p.reach[1:3])
    model, data, wbc = standing_on(p)
    toe = np.array([c in TOE_CORNERS for c in CORNERS])
    rolled_ticks, off_edge, edge_drift = 0, 0.0, 0.0
    edge_start: dict[Side, np.ndarray] = {}
    for _ in range(int((p.duration + 0.3) / model.opt.timestep)):
        result = wbc.compute(data)
        k = wbc.ref.index(data.time)
        for side in (Side.LEFT, Side.RIGHT):
            site = wbc.robot.feet[side].site
            if result.stance[side] and tr.feet[side].mode[k] == ContactMode.TOE:
                rolled_ticks += 1
                off_edge = max(off_edge, float(np.abs(result.corner_forces[side][~toe]).max()))
                r_s = data.site_xmat[site].reshape(3, 3)
                edge = data.site_xpos[site] + r_s @ np.array([p.spec.reach.toe, 0.0, 0.0])
                start = edge_start.setdefault(side, edge.copy())
                edge_drift = max(edge_drift, float(np.linalg.norm(edge[:2] - start[:2])))
            else:
                edge_start.pop(side, None)
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
        assert data.xpos[model.body("pelvis").id][2] > 0.6, f"fell at t = {data.time:.3f} s"
    assert not wbc.failed
    assert rolled_ticks > 200
    assert off_edge < 0.01
    assert edge_drift < 0.005
    assert {e.step for e in wbc.schedule.touchdowns} >= {s.index for s in p.steps[1:]}


def test_a_line_contact_shares_its_shear_and_yaw_between_the_edge_corners_only():
    from controllers.contacts import edge_tangential_map, shared_tangential_map

    corners = np.array([[0.12, 0.05, 0.0], [0.12, -0.05, 0.0], [-0.12, 0.05, 0.0], [-0.12, -0.05, 0.0]])
    on = np.array([True, True, False, False])
    v = np.array([100.0, 50.0, 0.0, 0.0, 7.0, -3.0, 2.0])  # f_n (4), F_t (2), M_z
    phi = (edge_tangential_map(corners, on) @ v).reshape(4, 3)
    np.testing.assert_allclose(phi[~on], 0.0, atol=0)
    np.testing.assert_allclose(phi[:, :2].sum(axis=0), v[4:6], atol=1e-12)
    mid = corners[on].mean(axis=0)
    yaw = np.sum(np.cross(corners[on] - mid, phi[on] * [1, 1, 0])[:, 2])
    assert yaw == pytest.approx(v[6], abs=1e-12)
    assert not np.allclose(edge_tangential_map(corners, on), shared_tangential_map(corners))


def test_a_swinging_sole_pitches_about_its_toe_where_a_flat_one_would_overstretch_the_ankle():
    """Early in a swing the sole is far behind the hip and the knee bent: flat, it would need more
    dorsiflexion than the ankle has (the IK then missed its orientation, inclined_rolls seeds 2 and
    4); the plan pitches it toes-down about its toe in the air, and only in the air."""
    overrides = {
        "step_length": "0.35",
        "apex_velocity": "0.45",
        "max_rise": "0",
        "com_height": "0.95",
        "step_width": "0.225",
        "lift_fraction": "0",
    }
    worst = {}
    for rolling in ("false", "true"):
        p = planner.plan(build_preset("inclined", seed=2, overrides={**overrides, "reach.rolling": rolling}))
        tr, r = p.trajectory, p.spec.reach
        assert tr is not None and r is not None
        foot = tr.feet[Side.LEFT]  # the start stance's rear foot, first to swing
        lift = next(f.lift_time for f in p.footholds if f.foot is Side.LEFT)
        early = (tr.t > lift) & (tr.t < lift + 0.15)
        rot = matrices_from_quats(foot.quat[early])
        hip = hips(tr.com[early], Side.LEFT, r)
        _, dorsi = leg(hip, ankles(foot.position[early], rot, r), rot, r)
        worst[rolling] = float(dorsi.max())
        if rolling == "true":
            assert not foot.contact[early].any() and foot.pitch[early].max() > math.radians(10)
    # capped at 30 deg the pitch does not remove all of it: what is left is within the 0.3 rad the
    # IK lets a swinging sole's orientation miss by (controllers.ik.IKConfig), and the flat one is not
    swing_allowance = 0.3
    assert worst["false"] > r.dorsiflexion + swing_allowance
    assert worst["true"] < r.dorsiflexion + swing_allowance


def test_a_foot_on_its_toe_after_lift_off_is_not_airborne_so_a_toe_reload_is_no_touchdown():
    """The touchdown detector once took a toe-off foot whose sole centre had risen for airborne,
    and its toe's reload 0.5 s before the landing for a touchdown 0.7 m off (inclined_rises)."""
    from types import SimpleNamespace

    from experiments.walklog import EventDetector

    p = _long_flat(com_surface='"reach"')
    first = next(f for f in p.footholds if f.lift_time is not None)
    side, t_lift = first.foot, float(first.lift_time)
    flat_z = first.position[2]
    raised = np.array([first.position[0] + 0.05, first.position[1], flat_z + 0.05])  # sole centre, toe down

    def sample(loaded: bool) -> SimpleNamespace:
        feet = {s: SimpleNamespace(loaded=(s is not side) or loaded) for s in Side}
        return SimpleNamespace(feet=feet, com=np.array([-1.0, 0.0, 1.0]), com_velocity=np.zeros(3))

    for bottom in (None, flat_z):  # the lowest corner still on the ground
        det = EventDetector(p, early_window=float("inf"))  # any reload may be the landing: the height rule alone
        sole = {s: np.array(first.position) for s in Side} | {side: raised}
        lows = None if bottom is None else {s: flat_z for s in Side}
        standing = {s: np.array(first.position) for s in Side}
        det.update(t_lift - 0.1, sample(True), standing, lows)  # the first sample: where it stood
        det.update(t_lift + 0.01, sample(False), sole, lows)
        det.update(t_lift + 0.02, sample(True), sole, lows)
        assert len(det.events.touchdowns) == (1 if bottom is None else 0)


def test_a_leg_folds_to_its_knee_limit_at_the_fold_length():
    r = ReachSpec(knee_flexion=2.4, knee_margin=0.1)
    hip = np.array([[0.0, 0.0, 0.0]])
    ankle = np.array([[0.0, 0.0, -fold_length(r)]])
    d = np.linalg.norm(hip - ankle, axis=1)
    assert knee_of(d, r)[0] == pytest.approx(2.3, abs=1e-9)
    assert knee_of(np.array([r.thigh + r.shank]), r)[0] == pytest.approx(0.0, abs=1e-6)
    assert knee_of(np.array([reach_length(r)]), r)[0] == pytest.approx(r.knee_min, abs=1e-9)


# Table I's board with the heel-to-toe gait of experiments.heel_toe, and with its swings peaking
# at mid-swing and no early heel rise (the case before swing.up_apex_share and steps[0].rocker_lead)
BOARD = Run(CASE_NAMES["mocap_board"], "heel_toe", 0).overrides()
MIDSWING = {**dict(HEEL_TOE), "reach.margin": "0.03"}


def test_the_check_flags_a_swinging_knee_folded_past_its_limit_and_the_band_lifts_the_hip_for_it():
    """Onto Table I's board the first swing crosses the 0.45 m riser under its hip: its knee
    folds past the 137.5 deg limit. The step report names it; the band fit's floor from the
    swinging leg lifts the CoM there (by 18 mm when measured) though not enough."""
    folded = planner.plan(build_preset("mocap_board", overrides=MIDSWING))
    free = planner.plan(
        build_preset(
            "mocap_board", overrides={**MIDSWING, "reach.knee_flexion_deg": "179", "reach.knee_margin_deg": "0"}
        )
    )
    r = folded.spec.reach
    first = folded.reach[0]
    assert not first.ok and first.knee_flexion > r.knee_flexion - r.knee_margin
    assert "knee flexion" in format_reach(folded.reach, r)
    assert free.reach[0].ok  # the same plan without the knee's limit: every other bound holds

    def passing(p: planner.Plan) -> float:  # the CoM's height as the swing passes under the hip
        t = p.trajectory.t
        return float(p.trajectory.com[(t > 1.4) & (t < 1.55), 2].max())

    assert passing(folded) > passing(free) + 0.01
    assert folded.reach[0].knee_flexion < free.reach[0].knee_flexion
    assert all(x.ok for x in folded.reach[2:])


def test_on_table_i_board_a_late_apex_and_an_early_heel_rise_keep_every_leg_within_its_joints():
    """The acceptance case's gait: the first swing peaks late (swing.up_apex_share 0.7) and the
    first stance's heel lifts 0.1 m before the CoM is over its toes (steps[0].rocker_lead). Its
    swinging knee then folds to within the 137.5 deg joint (146 deg at mid-swing, no early rise;
    the previous test; 135 deg here), and every leg of every step keeps inside the joints' own limits (the
    plan's 30 mm, 3 deg and 5 deg margins may be used up by a few mm or deg, as on inclined)."""
    p = planner.plan(build_preset("mocap_board", overrides=BOARD))
    r = p.spec.reach
    assert p.spec.swing.up_apex_share == 0.7 and p.spec.steps[0].rocker_lead == 0.1
    for x in p.reach:
        assert x.margin > 0.0 and x.dorsiflexion < r.dorsiflexion and x.plantarflexion < r.plantarflexion
        assert x.knee_flexion < r.knee_flexion
    assert p.reach[0].knee_flexion < r.knee_flexion - math.radians(2.0)
    no_rise = planner.plan(build_preset("mocap_board", overrides={**BOARD, "steps[0].rocker_lead": "0"}))
    assert no_rise.reach[0].knee_flexion > p.reach[0].knee_flexion + math.radians(3.0)
