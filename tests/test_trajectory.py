"""Time trajectories: start and stop at rest, continuity, multi-contact windows (Eqs. 19-23),
contacts and swing feet."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math

import numpy as np
import pytest

import planner
from planner.presets import build_preset
from planner.side import Side
from tests.conftest import lipm_spec


@pytest.fixture(scope="module")
def inclined() -> planner.Plan:
    # the paper's flat feet on its fixed-height surface (heel-to-toe: tests/test_heel_toe.py)
    overrides = {"n_steps": "8", "com_surface": '"fixed"', "reach.rolling": "false"}
    return planner.plan(build_preset("inclined", seed=4, overrides=overrides))


def test_plan_starts_and_ends_at_rest_in_double_support(inclined: planner.Plan):
    tr = inclined.trajectory
    for i in (0, -1):
        np.testing.assert_allclose(tr.com_velocity[i], 0.0, atol=1e-12)
        np.testing.assert_allclose(tr.com_acceleration[i], 0.0, atol=1e-12)
        assert tr.feet[Side.LEFT].contact[i] and tr.feet[Side.RIGHT].contact[i]
    # the CoM rests over the midpoint of the two feet
    for i, stance in ((0, inclined.start), (-1, inclined.stop)):
        mid = (tr.feet[Side.LEFT].position[i, :2] + tr.feet[Side.RIGHT].position[i, :2]) / 2
        np.testing.assert_allclose(tr.com[i, :2], mid, atol=1e-12)
        assert stance.com_rest[0] == pytest.approx(mid[0])


def test_com_follows_the_surface_and_is_c1(inclined: planner.Plan):
    tr = inclined.trajectory
    x = tr.com[:, 0]
    np.testing.assert_allclose(tr.com[:, 2], inclined.surface.z(x), atol=1e-12)
    dt = tr.dt
    # trapezoidal consistency of position and velocity (error <= dt * |jump of acceleration| / 4)
    jump = np.abs(np.diff(tr.com_acceleration, axis=0)).max()
    resid = np.abs(np.diff(tr.com, axis=0) / dt - (tr.com_velocity[1:] + tr.com_velocity[:-1]) / 2)
    assert resid.max() <= dt * jump / 2 + 1e-9
    # velocity continuous: no step larger than the largest acceleration allows
    amax = np.abs(tr.com_acceleration).max()
    assert np.abs(np.diff(tr.com_velocity, axis=0)).max() <= amax * dt * 1.01


def test_sagittal_and_lateral_accelerations_are_continuous_at_phase_edges(inclined: planner.Plan):
    # the quintics meet position, velocity and acceleration: at each window edge and at the start
    # and stop junctions the sample-to-sample change of (xddot, yddot) is no larger than nearby
    tr = inclined.trajectory
    edges = [w.start for w in inclined.double_support] + [w.end for w in inclined.double_support]
    edges += [
        inclined.start.junction_time,
        inclined.stop.junction_time,
        inclined.start.rest_until,
        inclined.stop.rest_from,
    ]
    da = np.abs(np.diff(tr.com_acceleration[:, :2], axis=0))
    for te in edges:
        i = int(np.searchsorted(tr.t, te))  # first sample at or after the edge
        local = max(da[i - 3 : i - 1].max(), da[i + 1 : i + 3].max())
        assert np.all(da[i - 1] <= 3.0 * local + 1e-9), (te, da[i - 1], local)


def test_windows_are_strictly_between_apexes_and_last_their_share():
    spec = lipm_spec(n=5, blend=0.1, ds=0.3, com_y=-0.05)
    p = planner.plan(spec)
    for w in p.double_support:
        ta, tb = p.steps[w.index].apex_time, p.steps[w.index + 1].apex_time
        assert ta < w.start < p.transitions[w.index].time < w.end < tb
        assert w.end - w.start == pytest.approx(0.3 * (tb - ta), abs=1e-12)


def test_windows_leave_apex_states_and_single_contact_samples_unchanged():
    a = planner.plan(lipm_spec(n=5, blend=0.1, ds=0.0, com_y=-0.05, v=0.55))
    b = planner.plan(lipm_spec(n=5, blend=0.1, ds=0.25, com_y=-0.05, v=0.55))
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert sa == sb
    assert a.transitions == b.transitions
    t = b.trajectory.t
    outside = np.ones(len(t), dtype=bool)
    for w in b.double_support:
        outside &= ~((t >= w.start) & (t < w.end))
    np.testing.assert_allclose(a.trajectory.com[outside], b.trajectory.com[outside], atol=1e-12)
    np.testing.assert_allclose(a.trajectory.com_velocity[outside], b.trajectory.com_velocity[outside], atol=1e-12)


def test_multi_contact_windows_reduce_the_velocity_peaks():
    p = planner.plan(lipm_spec(n=6, blend=0.1, ds=0.25, com_y=-0.05))
    peaks = p.velocity_peaks
    assert peaks.sagittal_with_windows < peaks.sagittal_single_contact
    assert peaks.lateral_with_windows < peaks.lateral_single_contact
    zero = planner.plan(lipm_spec(n=6, blend=0.1, ds=0.0, com_y=-0.05)).velocity_peaks
    assert zero.sagittal_with_windows == pytest.approx(zero.sagittal_single_contact)


def test_contact_schedule_follows_the_windows(inclined: planner.Plan):
    tr = inclined.trajectory
    left, right = tr.feet[Side.LEFT].contact, tr.feet[Side.RIGHT].contact
    assert np.all(left | right)  # never both feet in the air
    for w in inclined.double_support:
        inside = (tr.t > w.start) & (tr.t < w.end)
        assert np.all(left[inside] & right[inside])
    for k, st in enumerate(inclined.steps):
        i = int(np.argmin(np.abs(tr.t - st.apex_time)))
        foot = tr.feet[st.foot]
        other = tr.feet[st.foot.other]
        assert foot.contact[i] and not other.contact[i], k
        np.testing.assert_allclose(foot.position[i], st.cop, atol=1e-12)


def test_swing_feet_lift_and_land_at_rest_and_clear_the_terrain(inclined: planner.Plan):
    tr = inclined.trajectory
    spec = inclined.spec
    by_side = {s: [f for f in inclined.footholds if f.foot is s] for s in Side}
    for side, holds in by_side.items():
        foot = tr.feet[side]
        for a, b in itertools.pairwise(holds):
            sel = (tr.t > a.lift_time) & (tr.t < b.land_time)
            assert not foot.contact[sel].any()
            i0, i1 = np.flatnonzero(sel)[[0, -1]]
            for i, hold in ((i0, a), (i1, b)):  # one sample from lift-off / touchdown
                assert np.linalg.norm(foot.velocity[i]) < 0.02
                np.testing.assert_allclose(foot.position[i], hold.position, atol=2e-3)
            after = np.flatnonzero(tr.t >= b.land_time)[0]
            np.testing.assert_allclose(foot.position[after], b.position, atol=1e-12)
            np.testing.assert_allclose(foot.quat[after], b.quat, atol=1e-12)
            p = foot.position[sel]
            assert p[:, 2].max() >= max(a.position[2], b.position[2]) + spec.swing.clearance - 1e-6
            # every obstacle (terrain above the board the foot left, then the board it lands on)
            # under the sole rectangle is cleared by the clearance
            tau = (tr.t[sel] - a.lift_time) / (b.land_time - a.lift_time)
            for k in range(0, len(p), 5):
                hold = a if tau[k] <= 0.5 else b
                board = inclined.terrain.boards[inclined.terrain.board_index(hold.position[0], hold.position[1])]
                gx, gy = np.meshgrid(
                    np.linspace(-0.5, 0.5, 13) * spec.swing.sole_length,
                    np.linspace(-0.5, 0.5, 5) * spec.swing.sole_width,
                )
                qx, qy = p[k, 0] + gx.ravel(), p[k, 1] + gy.ravel()
                h = inclined.terrain.height(qx, qy)
                obstacle = h > board.plane_height(qx, qy) + 1e-4
                assert np.all(p[k, 2] >= h[obstacle] + spec.swing.clearance - 2e-3), (side, k)


def test_a_touchdown_speed_lands_descending_and_keeps_the_clearance():
    """swing.touchdown_speed: the descent quintic ends at the foothold with z' = -v, z'' = 0, is
    C2 at the apex, never dips below the min-jerk descent, and leaves the rise untouched."""
    from planner.swing import Swing

    kw = dict(p0=(0.0, 0.1, 0.0), p1=(0.4, 0.1, 0.03), q0=(1.0, 0.0, 0.0, 0.0), q1=(1.0, 0.0, 0.0, 0.0))
    rest = Swing(**kw, t0=1.0, t1=1.4, apex_height=0.09, lift_fraction=0.0)
    v = 0.25
    soft = Swing(**kw, t0=1.0, t1=1.4, apex_height=0.09, lift_fraction=0.0, touchdown_speed=v)
    t = np.linspace(1.0, 1.4, 4001)
    a, b = rest.evaluate(t), soft.evaluate(t)
    np.testing.assert_allclose(b["position"][-1], (0.4, 0.1, 0.03), atol=1e-12)
    assert b["velocity"][-1, 2] == pytest.approx(-v, abs=1e-12)
    assert b["acceleration"][-1, 2] == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(b["velocity"][-1, :2], 0.0, atol=1e-12)  # lands vertically
    up = t <= 1.2
    np.testing.assert_array_equal(b["position"][up], a["position"][up])
    assert np.all(b["position"][:, 2] >= a["position"][:, 2] - 1e-15)
    assert b["position"][:, 2].max() == pytest.approx(0.09, abs=1e-12)  # the apex stays the apex
    dt = t[1] - t[0]  # velocity and acceleration are the position's derivatives
    np.testing.assert_allclose(np.gradient(b["position"][:, 2], dt)[1:-1], b["velocity"][1:-1, 2], atol=2e-4)
    smooth = np.abs(t - 1.2) > 1.5 * dt  # the jerk jumps at the apex (both profiles): skip its sample
    smooth[[0, -1]] = False
    np.testing.assert_allclose(np.gradient(b["velocity"][:, 2], dt)[smooth], b["acceleration"][smooth, 2], atol=1e-3)


@pytest.mark.parametrize("v", [0.0, 0.25])
def test_a_swing_onto_a_lower_board_peaks_at_its_apex_share_and_stays_c2(v: float):
    """swing.down_apex_share: the apex moves to that share of the swing; the rise and descent
    meet at rest (z' = z'' = 0) there, the derivatives are the position's, the ends unchanged."""
    from planner.swing import Swing

    kw = dict(p0=(0.0, 0.1, 0.2), p1=(0.6, 0.1, 0.0), q0=(1.0, 0.0, 0.0, 0.0), q1=(1.0, 0.0, 0.0, 0.0))
    late = Swing(**kw, t0=1.0, t1=1.5, apex_height=0.25, lift_fraction=0.0, touchdown_speed=v, apex_share=0.7)
    t = np.linspace(1.0, 1.5, 5001)
    b = late.evaluate(t)
    k = int(np.argmax(b["position"][:, 2]))
    assert t[k] == pytest.approx(1.35, abs=1e-4) and b["position"][k, 2] == pytest.approx(0.25, abs=1e-12)
    assert b["velocity"][k, 2] == pytest.approx(0.0, abs=1e-9) and abs(b["acceleration"][k, 2]) < 1e-6
    np.testing.assert_allclose(b["position"][[0, -1]], [kw["p0"], kw["p1"]], atol=1e-12)
    assert b["velocity"][-1, 2] == pytest.approx(-v, abs=1e-12)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(b["position"][:, 2], dt)[1:-1], b["velocity"][1:-1, 2], atol=2e-4)
    smooth = np.abs(t - 1.35) > 1.5 * dt
    smooth[[0, -1]] = False
    np.testing.assert_allclose(np.gradient(b["velocity"][:, 2], dt)[smooth], b["acceleration"][smooth, 2], atol=2e-3)


def test_the_down_apex_share_moves_only_swings_onto_lower_boards_and_keeps_their_clearance():
    # the fixed CoM surface: on the reach surface the swing feet move the surface itself
    spec = build_preset("inclined", seed=0, overrides={"com_surface": '"fixed"', "reach.rolling": "false"})
    base = planner.plan(spec)
    late = planner.plan(dataclasses.replace(spec, swing=dataclasses.replace(spec.swing, down_apex_share=0.7)))
    moved = 0
    for side in Side:
        f, g = base.trajectory.feet[side], late.trajectory.feet[side]
        np.testing.assert_array_equal(f.contact, g.contact)
        same = np.all(f.position == g.position, axis=1)
        moved += int(np.sum(~same))
        lifts = [h for h in base.footholds if h.foot == side]
        for a, b in itertools.pairwise(lifts):
            span = (base.trajectory.t > a.lift_time) & (base.trajectory.t < b.land_time)
            down = b.position[2] < a.position[2]
            assert np.all(same[span]) != down  # exactly the swings onto lower boards move
    assert moved > 0
    terrain = late.terrain
    for side in Side:
        g = late.trajectory.feet[side]
        air = ~g.contact
        ground = terrain.height(g.position[air, 0], g.position[air, 1])
        assert np.all(g.position[air, 2] >= ground - 1e-9)


def test_a_late_descent_over_a_higher_board_in_between_rises_early_and_holds_its_apex():
    """A swing from a low board over a higher one onto a board lower than the first: an apex at
    0.65 of the swing rises so slowly past the higher board that it must be 0.2 m higher than one
    reached by mid-swing (on ``inclined`` seed 4 the swing knee then hit its flexion limit);
    ``plan_swing`` ends the rise earlier, at the latest share within 5 mm of the mid-swing rise's
    apex, and holds the apex height until the descent starts at 0.65. Without the board in
    between the apex stays at 0.65, no hold."""
    from planner.spec import SwingSpec
    from planner.swing import APEX_TOLERANCE, _apex, plan_swing
    from planner.terrain import Board, Terrain

    lift, high, land = (Board(-0.3, 0.3, -0.5, 0.5, (0.0, 0.0, z)) for z in (0.20, 0.39, 0.18))
    boards = (lift, dataclasses.replace(high, x_min=0.3, x_max=0.9), dataclasses.replace(land, x_min=0.9, x_max=1.5))
    terrain = Terrain(boards)
    settings = SwingSpec(lift_fraction=0.0, down_apex_share=0.65)
    p0, q0, p1 = np.array([0.0, -0.1, 0.20]), np.array([1.0, 0.0, 0.0, 0.0]), np.array([1.2, -0.1, 0.18])
    ends = (tuple(p0), tuple(p1), tuple(q0), tuple(q0), 0.0, 0.8)
    fastest = _apex(ends, terrain, settings, 0.5, 0.65)
    assert _apex(ends, terrain, settings, 0.65, 0.65) > fastest + 0.1  # the late apex without a hold
    swing = plan_swing(p0, q0, p1, q0, 0.0, 0.8, terrain, settings)
    assert 0.5 <= swing.apex_share < 0.65 and swing.descent_start == 0.65
    assert swing.apex_height <= fastest + APEX_TOLERANCE
    t = np.linspace(0.0, 0.8, 8001)
    b = swing.evaluate(t)
    hold = (t >= swing.apex_share * 0.8) & (t <= 0.65 * 0.8)
    np.testing.assert_allclose(b["position"][hold, 2], swing.apex_height, atol=1e-12)
    assert np.all(np.abs(b["velocity"][hold, 2]) < 1e-9)
    dt = t[1] - t[0]  # C2 through the hold: the derivatives are the position's
    np.testing.assert_allclose(np.gradient(b["position"][:, 2], dt)[1:-1], b["velocity"][1:-1, 2], atol=2e-4)
    air = (t > 0.0) & (t < 0.8)
    assert np.all(b["position"][air, 2] >= terrain.height(b["position"][air, 0], b["position"][air, 1]) - 1e-9)
    # no board in between: the apex at 0.65, no hold
    free = plan_swing(p0, q0, p1, q0, 0.0, 0.8, Terrain((lift, dataclasses.replace(land, x_min=0.3))), settings)
    assert free.apex_share == free.descent_start == 0.65


def test_touchdown_speed_reaches_the_plan_and_zero_leaves_it_unchanged():
    base = planner.plan(lipm_spec(n=3))
    assert base.spec.swing.touchdown_speed == 0.0
    soft_spec = dataclasses.replace(base.spec, swing=dataclasses.replace(base.spec.swing, touchdown_speed=0.2))
    soft = planner.plan(soft_spec)
    for side in Side:
        f, g = base.trajectory.feet[side], soft.trajectory.feet[side]
        lands = np.flatnonzero(~g.contact[:-1] & g.contact[1:])  # last swing sample before a landing
        assert len(lands) >= 1
        np.testing.assert_allclose(g.velocity[lands, 2], -0.2, atol=0.01)
        assert np.all(np.abs(f.velocity[lands, 2]) < 0.02)
        np.testing.assert_array_equal(f.contact, g.contact)


def test_stance_feet_lie_flat_on_their_tilted_boards(inclined: planner.Plan):
    from planner.rotations import matrix_from_quat

    for f in inclined.footholds:
        normal = matrix_from_quat(np.array(f.quat))[:, 2]
        np.testing.assert_allclose(normal, inclined.terrain.normal(f.position[0], f.position[1]), atol=1e-12)
        assert f.position[2] == pytest.approx(inclined.terrain.height_at(f.position[0], f.position[1]))


def test_plan_json_has_the_fixed_field_names(inclined: planner.Plan):
    d = json.loads(inclined.to_json())
    assert d["format"] == "footplace.plan/1" and d["complete"] is True
    for key in ("foot", "cop", "apex_time", "apex_velocity", "lateral_search"):
        assert key in d["steps"][1]
    assert set(d["steps"][1]["lateral_search"]) >= {"iterations", "residual"}
    assert d["steps"][0]["lateral_search"] is None
    assert set(d["transitions"][0]) >= {"com", "velocity", "time"}
    assert set(d["double_support"][0]) >= {"start", "end"}
    traj = d["trajectory"]
    for key in (
        "dt",
        "t",
        "com",
        "com_velocity",
        "com_acceleration",
        "left_foot",
        "right_foot",
        "left_foot_quat",
        "right_foot_quat",
        "left_contact",
        "right_contact",
    ):
        assert key in traj
    n = len(traj["t"])
    assert len(traj["com"]) == n and len(traj["left_contact"]) == n
    assert traj["dt"] == 0.001 and traj["t"][1] == pytest.approx(0.001)


def test_trajectory_arrays_are_read_only(inclined: planner.Plan):
    with pytest.raises(ValueError):
        inclined.trajectory.com[0, 0] = 1.0


def test_the_down_apex_share_is_a_checked_spec_field_written_only_off_its_default():
    from planner.spec import SpecError, spec_from_dict, spec_to_dict

    base = spec_to_dict(build_preset("flat"))
    assert "down_apex_share" not in base["swing"]
    late = spec_from_dict({**base, "swing": {**base["swing"], "down_apex_share": 0.7}})
    assert late.swing.down_apex_share == 0.7 and spec_from_dict(spec_to_dict(late)) == late
    with pytest.raises(SpecError, match=r"swing\.down_apex_share"):
        spec_from_dict({**base, "swing": {**base["swing"], "down_apex_share": 0.95}})


def test_a_swing_onto_a_board_that_slopes_down_from_its_riser_clears_the_riser():
    """Table I's board: a 0.45 m riser, then a 14.4 deg slope down to the foothold 0.255 m past it.
    The riser is no obstacle by the landing board's plane (it is that plane), but the sole's
    front reaches the board before the foot point does: the descent keeps the sole, tilted as
    planned, above the board by the clearance shrinking to zero at touchdown (without that rule
    the sole's front cut 13 mm into the riser's top, and the biped's foot caught on it)."""
    from planner.rotations import matrices_from_quats
    from planner.spec import SwingSpec
    from planner.swing import plan_swing
    from planner.terrain import Board, Terrain

    pitch = -math.atan2(0.45, 1.75)
    board = Board(0.3, 2.05, -0.35, 0.35, (0.3, 0.0, 0.45), pitch=pitch)
    terrain = Terrain((board,))
    settings = SwingSpec()
    p0 = np.array([-0.55, 0.1, 0.0])
    p1 = np.array([0.555, 0.1, float(board.plane_height(0.555, 0.1))])
    q0, q1 = np.array([1.0, 0.0, 0.0, 0.0]), terrain.foot_quat(0.555, 0.1)
    swing = plan_swing(p0, q0, p1, q1, 0.0, 0.63, terrain, settings)
    t = np.linspace(0.0, 0.63, 631)[1:-1]
    ev = swing.evaluate(t)
    rot = matrices_from_quats(ev["quat"])
    gx, gy = np.meshgrid(
        np.linspace(-0.5, 0.5, 27) * settings.sole_length, np.linspace(-0.5, 0.5, 5) * settings.sole_width
    )
    grid = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)])
    points = ev["position"][:, None, :] + np.einsum("nij,kj->nki", rot, grid)
    ground = terrain.height(points[..., 0], points[..., 1])
    assert np.min(points[..., 2] - ground) > 0.0  # the sole never meets the terrain in the air
    # over the board the descent keeps the clearance times what is left of the horizontal motion
    s, _, _ = swing._horizontal(t)
    descending = t > swing.descent_start * 0.63
    on = board.contains(points[..., 0], points[..., 1]) & descending[:, None]
    need = (settings.clearance * (1.0 - s))[:, None] * np.ones(points.shape[1])
    assert np.all((points[..., 2] - ground)[on] >= need[on] - 1e-3)  # to the planner's sampling
    front = (points[:, -1, 0] > 0.3) & (points[:, -1, 0] < 0.35)  # a front corner just past the riser
    assert np.any(front & descending)


def test_a_landing_share_keeps_the_sole_above_its_foothold_until_it_is_over_it():
    """swing.land_fraction b: the horizontal motion is complete at 1 - b of the swing, where the
    sole is at least clearance s(b / (1 - 1/2)) above the landing foothold (25 mm at b = 0.25 and
    5 cm of clearance over flat ground), and it then descends vertically; with b equal to the
    lift-off share the swing is the symmetric one, bitwise.
    """
    from planner.spec import SwingSpec
    from planner.swing import min_jerk, plan_swing
    from planner.terrain import Terrain

    p0, p1, q = np.array([0.0, 0.1, 0.0]), np.array([0.6, 0.1, 0.0]), np.array([1.0, 0.0, 0.0, 0.0])
    t = np.linspace(0.0, 0.5, 5001)
    terrain = Terrain(())
    late = plan_swing(p0, q, p1, q, 0.0, 0.5, terrain, SwingSpec(lift_fraction=0.0, land_fraction=0.25)).evaluate(t)
    early = plan_swing(p0, q, p1, q, 0.0, 0.5, terrain, SwingSpec(lift_fraction=0.0)).evaluate(t)
    over = t >= 0.375  # the last quarter: over the foothold, descending vertically
    np.testing.assert_allclose(late["position"][over, :2], np.broadcast_to(p1[:2], (over.sum(), 2)), atol=1e-12)
    assert late["position"][np.searchsorted(t, 0.375), 2] >= 0.05 * float(min_jerk(np.array([0.5]))[0][0]) - 1e-12
    assert late["position"][np.searchsorted(t, 0.375), 2] == pytest.approx(0.025, abs=1e-9)
    # the symmetric swing ends its horizontal motion at the landing: 3 cm short of the foothold
    # its sole is 14 mm up, the late one's 46 mm
    z_at = lambda ev, x: ev["position"][np.flatnonzero(ev["position"][:, 0] >= x)[0], 2]  # noqa: E731
    assert z_at(early, 0.57) < 0.015 and z_at(late, 0.57) > 0.045
    same = plan_swing(p0, q, p1, q, 0.0, 0.5, terrain, SwingSpec(lift_fraction=0.15, land_fraction=0.15)).evaluate(t)
    sym = plan_swing(p0, q, p1, q, 0.0, 0.5, terrain, SwingSpec(lift_fraction=0.15)).evaluate(t)
    for key in sym:
        np.testing.assert_array_equal(same[key], sym[key])


def test_the_land_fraction_is_a_checked_spec_field_written_only_when_given():
    from planner.spec import SpecError, spec_from_dict, spec_to_dict

    base = spec_to_dict(build_preset("flat"))
    assert "land_fraction" not in base["swing"] and build_preset("flat").swing.land_fraction is None
    late = spec_from_dict({**base, "swing": {**base["swing"], "land_fraction": 0.25}})
    assert late.swing.land_fraction == 0.25 and spec_from_dict(spec_to_dict(late)) == late
    with pytest.raises(SpecError, match=r"swing\.land_fraction"):
        spec_from_dict({**base, "swing": {**base["swing"], "land_fraction": 0.5}})


def test_a_swing_onto_a_higher_board_peaks_late_where_its_riser_is_far_and_early_where_it_is_near():
    """swing.up_apex_share: onto a higher board the apex is at the latest share up to it whose
    apex is within UP_APEX_TOLERANCE of the least apex over the shares tried. A riser far ahead
    of the lift-off (Table I's first swing) moves the apex late, so the foot is still low as it
    passes under the hip; a riser just ahead of it (the board's second swing) needs the foot up
    early: a mid-swing apex there is 0.2 m higher than an early one. Both clear the terrain."""
    from planner.spec import MIN_APEX_SHARE, SwingSpec
    from planner.swing import UP_APEX_TOLERANCE, _apex, plan_swing
    from planner.terrain import Board, Terrain

    board = Board(0.3, 2.0, -0.5, 0.5, (0.3, 0.0, 0.45), pitch=-math.atan2(0.45, 1.75))
    terrain = Terrain((board,))
    settings = SwingSpec(lift_fraction=0.0, up_apex_share=0.7)
    q = np.array([1.0, 0.0, 0.0, 0.0])
    q_board = terrain.foot_quat(0.55, 0.1)
    far = (np.array([-0.5, 0.1, 0.0]), np.array([0.55, 0.1, float(board.plane_height(0.55, 0.1))]))
    near = (np.array([0.0, -0.1, 0.0]), np.array([1.1, -0.1, float(board.plane_height(1.1, -0.1))]))
    t = np.linspace(0.0, 0.8, 8001)
    shares = {}
    for name, (p0, p1) in (("far", far), ("near", near)):
        ends = (tuple(p0), tuple(p1), tuple(q), tuple(q_board), 0.0, 0.8)
        least = min(_apex(ends, terrain, settings, a, a) for a in np.linspace(MIN_APEX_SHARE, 0.7, 11))
        swing = plan_swing(p0, q, p1, q_board, 0.0, 0.8, terrain, settings)
        assert swing.descent_start == swing.apex_share and swing.apex_height <= least + UP_APEX_TOLERANCE
        b = swing.evaluate(t)
        air = (t > 0.0) & (t < 0.8)
        assert np.all(b["position"][air, 2] >= terrain.height(b["position"][air, 0], b["position"][air, 1]) - 1e-9)
        np.testing.assert_allclose(b["position"][[0, -1]], [p0, p1], atol=1e-12)
        shares[name] = (swing.apex_share, swing.apex_height, _apex(ends, terrain, settings, 0.5, 0.5))
    assert shares["far"][0] > 0.6  # late
    assert shares["near"][0] < 0.5 and shares["near"][2] > shares["near"][1] + 0.2  # early, and much lower
    # without the option every swing peaks at mid-swing, as before
    mid = plan_swing(far[0], q, far[1], q_board, 0.0, 0.8, terrain, SwingSpec(lift_fraction=0.0))
    assert mid.apex_share == 0.5


def test_the_up_apex_share_and_a_steps_rocker_lead_are_checked_spec_fields_written_only_when_given():
    from planner.spec import SpecError, spec_from_dict, spec_to_dict

    base = spec_to_dict(build_preset("mocap_board", overrides={"reach.rolling": "true", "reach.rockers": "true"}))
    assert "up_apex_share" not in base["swing"] and all("rocker_lead" not in s for s in base["steps"])
    steps = [{**base["steps"][0], "rocker_lead": 0.1}, *base["steps"][1:]]
    given = spec_from_dict({**base, "swing": {**base["swing"], "up_apex_share": 0.7}, "steps": steps})
    assert given.swing.up_apex_share == 0.7 and given.steps[0].rocker_lead == 0.1
    assert given.steps[1].rocker_lead is None and spec_from_dict(spec_to_dict(given)) == given
    with pytest.raises(SpecError, match=r"swing\.up_apex_share"):
        spec_from_dict({**base, "swing": {**base["swing"], "up_apex_share": 0.9}})
    too_far = [{**base["steps"][0], "rocker_lead": 0.12}, *base["steps"][1:]]  # the sole's toe is 0.12 m ahead
    with pytest.raises(SpecError, match=r"steps\[0\]\.rocker_lead"):
        spec_from_dict({**base, "steps": too_far})
    flat = spec_to_dict(build_preset("flat"))  # flat feet: no rockers to lead
    with pytest.raises(SpecError, match=r"steps\[1\]\.rocker_lead.*reach\.rockers"):
        led = [flat["steps"][0], {**flat["steps"][1], "rocker_lead": 0.05}, *flat["steps"][2:]]
        spec_from_dict({**flat, "steps": led})
