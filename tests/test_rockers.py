"""The sole's rockers: the single-support pivot on the heel edge after a heel strike and on the toe
edge once the heel lifts (planner.motion.Rocker, reach.rockers)."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

import planner
from controllers.wbc import WBCWeights
from planner.motion import Rocker, StepMotion
from planner.plan import ContactMode
from planner.presets import build_preset
from planner.rotations import matrices_from_quats
from planner.side import Side
from planner.spec import SpecError, spec_from_dict, spec_to_dict
from planner.surface import CoMSurface
from tests.tolerances import EXACT

G = 9.81
H = 0.9  # m, a level surface above a foot at z = 0
TOE = 0.12  # m


def _level(toe: Rocker | None = None, heel: Rocker | None = None) -> StepMotion:
    surface = CoMSurface.build([(-2.0, H), (2.0, H)], 0.0)
    return StepMotion(surface, 0.0, 0.0, 0.6, G, -0.4, 0.5, heel=heel, toe=toe)


def test_past_the_toe_edge_the_pendulum_turns_about_the_toe_and_the_velocity_stays_continuous():
    m = _level(toe=Rocker(TOE, TOE, 0.0))
    plain = _level()
    w = G / H
    # behind the edge: the sole centre's orbital energy (Eq. 10 on a level surface)
    for x in (-0.3, 0.05, 0.11):
        assert m.w(x) == pytest.approx(0.36 + w * x * x, abs=EXACT)
        assert m.w(x) == pytest.approx(plain.w(x), abs=EXACT)
    # past it: the toe's, continuous at the edge
    w_edge = 0.36 + w * TOE**2
    for x in (0.2, 0.45):
        assert m.w(x) == pytest.approx(w_edge + w * (x - TOE) ** 2, abs=EXACT)
    assert m.accel(TOE - 1e-9) == pytest.approx(w * TOE, abs=1e-6)
    assert m.accel(TOE + 1e-9) == pytest.approx(0.0, abs=1e-6)
    # the forward half is slower than without the rocker, the backward one unchanged
    assert m.duration(0.0, 0.45) > plain.duration(0.0, 0.45) + 0.01
    assert m.duration(-0.4, 0.0) == pytest.approx(plain.duration(-0.4, 0.0), abs=EXACT)
    # samples follow the same curve: x, xdot, xddot consistent with the phase curve
    tau = np.linspace(0.0, m.duration(0.0, 0.45), 40)
    s = m.sample(0.0, 0.45, tau, (0.05, 0.0))
    np.testing.assert_allclose(s["xd"] ** 2, [m.w(x) for x in s["x"]], atol=1e-9)
    past = s["x"] > TOE
    np.testing.assert_allclose(s["xdd"][past], w * (s["x"][past] - TOE), atol=1e-9)


def test_heel_and_toe_rockers_mirror_each_other_so_both_halves_of_a_step_take_as_long():
    m = _level(toe=Rocker(TOE, TOE, 0.0), heel=Rocker(-TOE, -TOE, 0.0))
    assert m.duration(-0.35, 0.0) == pytest.approx(m.duration(0.0, 0.35), abs=EXACT)
    # on a level surface Eq. 13's map depends only on the time taken: the same for both halves
    np.testing.assert_allclose(m.lateral_map(-0.35, 0.0), m.lateral_map(0.0, 0.35), atol=1e-12)
    # behind the heel edge the pivot is the heel's
    assert m.accel(-0.3) == pytest.approx(G / H * (-0.3 + TOE), abs=1e-9)
    with pytest.raises(ValueError, match="toe rocker"):
        _level(toe=Rocker(-0.1, -0.1, 0.0))


_LONG = {
    "step_length": "0.5",
    "com_height": "1.0",
    "reach.rolling": "true",
    "com_surface": '"reach"',
}


def _plan(**extra: str) -> planner.Plan:
    return planner.plan(build_preset("flat", overrides={**_LONG, **extra}))


def test_with_rockers_the_stance_foot_is_on_its_heel_then_flat_then_on_its_toe_and_the_gait_stays_periodic():
    p = _plan(**{"reach.rockers": "true"})
    tr = p.trajectory
    assert tr is not None
    inner = p.steps[1:-2]  # the first and last steps have one rocker each (and the stop its own surface)
    widths = [abs(a.cop[1] - b.cop[1]) for a, b in itertools.pairwise(inner)]
    assert max(widths) - min(widths) < 1e-6  # the lateral gait of Eq. 18 stays periodic
    assert p.steps[0].heel_rocker is None and p.steps[-1].toe_rocker is None
    for k, step in enumerate(p.steps[:-1]):
        assert step.toe_rocker is not None
        t_toe, edge = step.toe_rocker
        assert edge[0] == pytest.approx(step.cop[0] + p.spec.reach.toe, abs=1e-12)
        hold = next(f for f in p.footholds if f.step == k)
        assert hold.lift_time is not None
        foot = tr.feet[step.foot]
        other = tr.feet[step.foot.other]
        i0, i1 = int(np.searchsorted(tr.t, t_toe)) + 1, int(np.searchsorted(tr.t, hold.lift_time))
        assert np.all(foot.mode[i0:i1] == ContactMode.TOE)
        assert not np.all(other.contact[i0:i1])  # the heel lifts in single support
        # the CoM there follows the pendulum about the toe edge (Eq. 10 about the new pivot)
        ss = np.arange(i0, i1)[~other.contact[i0:i1]]
        om2 = p.spec.gravity / (float(p.surface.z(edge[0])) - edge[2])
        np.testing.assert_allclose(tr.com_acceleration[ss, 0], om2 * (tr.com[ss, 0] - edge[0]), atol=1e-6)
        if k > 0:
            assert step.heel_rocker is not None
            t_heel, _ = step.heel_rocker
            j0, j1 = int(np.searchsorted(tr.t, hold.land_time)) + 1, int(np.searchsorted(tr.t, t_heel))
            assert np.all(foot.mode[j0:j1] == ContactMode.HEEL)
            assert foot.mode[j1 + 1] == ContactMode.FLAT
    d = json.loads(p.to_json())
    assert set(d["steps"][1]["toe_rocker"]) == {"time", "cop"} and d["steps"][0]["heel_rocker"] is None


def test_without_rockers_the_single_support_foot_is_flat():
    p = _plan()
    tr = p.trajectory
    assert tr is not None
    assert all(s.heel_rocker is None and s.toe_rocker is None for s in p.steps)
    for side in Side:
        single = ~tr.feet[side.other].contact & tr.feet[side].contact
        assert np.all(tr.feet[side].mode[single] == ContactMode.FLAT)


def test_rockers_need_rolling_and_the_exact_integrator():
    base = spec_to_dict(build_preset("flat", overrides=_LONG))
    with pytest.raises(SpecError, match=r"reach\.rockers"):
        spec_from_dict({**base, "reach": {**base["reach"], "rockers": True, "rolling": False}})
    with pytest.raises(SpecError, match=r"reach\.rockers"):
        spec_from_dict({**base, "reach": {**base["reach"], "rockers": True}, "integrator": {"method": "paper"}})
    with pytest.raises(SpecError, match=r"reach\.rocker_min_deg"):
        spec_from_dict({**base, "reach": {**base["reach"], "rockers": True, "rocker_min_deg": 40.0}})
    with pytest.raises(SpecError, match=r"reach\.rockers"):
        spec_from_dict({**base, "reach": {**base["reach"], "rockers": "yes"}})
    ok = spec_from_dict({**base, "reach": {**base["reach"], "rockers": True}})
    assert ok.reach is not None and ok.reach.rockers
    assert spec_from_dict(spec_to_dict(ok)) == ok


# -- the band fit of the reach surface (planner.reach_band) -----------------------------------


def test_the_blended_surface_is_linear_in_its_vertex_heights():
    from planner.reach_band import surface_basis

    rng = np.random.default_rng(3)
    vx = np.array([0.0, 0.3, 0.6, 0.9, 1.2, 1.5])
    x = np.linspace(0.0, 1.5, 301)
    basis = surface_basis(vx, 0.1, x)
    for _ in range(3):
        v = 1.0 + 0.1 * rng.normal(size=len(vx))
        z = CoMSurface.build(list(zip(vx.tolist(), v.tolist(), strict=True)), 0.1).z(x)
        np.testing.assert_allclose(basis @ v, z, atol=1e-12)


def test_the_band_fit_is_as_high_as_the_band_allows_and_inside_it():
    from planner.reach_band import fit_heights

    vx = np.linspace(0.0, 2.4, 9)
    x = np.linspace(0.0, 2.4, 241)
    hi = np.where(np.abs(x - 1.2) < 0.3, 0.85, np.inf)  # a dip the surface must go under
    lo = np.full(len(x), 0.8)
    v = fit_heights(vx, np.full(9, 0.7), np.full(9, 1.0), x, lo, hi, 0.05)
    z = CoMSurface.build(list(zip(vx.tolist(), v.tolist(), strict=True)), 0.05).z(x)
    assert np.all(z <= hi + 1e-9) and np.all(z >= lo - 1e-9)
    assert v[0] == pytest.approx(1.0) and v[-1] == pytest.approx(1.0)  # as high as allowed away from it
    assert np.max(z[np.abs(x - 1.2) < 0.3]) == pytest.approx(0.85, abs=1e-9)  # and touching it there
    # an empty band takes the least violation: here the middle of the two bounds is as good as any
    v2 = fit_heights(vx, np.full(9, 0.7), np.full(9, 1.0), x, np.where(np.abs(x - 1.2) < 0.3, 0.9, 0.8), hi, 0.05)
    assert np.all(np.isfinite(v2))


def test_the_band_edges_are_where_a_leg_or_an_ankle_reaches_its_limit():
    from planner.reach import ankles, hips, leg
    from planner.reach_band import BAND_MARGIN, bands

    p = _plan(**{"reach.rockers": "true", "reach.surface_fit": '"band"'})
    tr = p.trajectory
    r = p.spec.reach
    assert tr is not None and r is not None
    x, lo, _ = bands(tr, [], r, stride=50)
    idx = np.arange(0, len(tr.t), 50)
    checked = 0
    for i, k in enumerate(idx):
        feet = [s for s in Side if tr.feet[s].mode[k] == ContactMode.FLAT]
        if len(feet) != 1 or not np.isfinite(lo[i]) or tr.feet[feet[0].other].mode[k] != ContactMode.SWING:
            continue
        side = feet[0]
        foot = tr.feet[side]
        rot = matrices_from_quats(foot.quat[k : k + 1])
        com = tr.com[k : k + 1].copy()
        com[0, 2] = lo[i] - BAND_MARGIN  # at the band's lower edge the flat stance ankle is at its limit
        _, dorsi = leg(hips(com, side, r), ankles(foot.position[k : k + 1], rot, r), rot, r)
        assert dorsi[0] == pytest.approx(r.dorsiflexion - r.ankle_margin, abs=2e-3)
        checked += 1
    assert checked > 3
    assert np.all(x == tr.com[idx, 0])


def test_on_the_paper_terrain_the_band_fit_with_rockers_leaves_fewer_steps_out_of_reach():
    overrides = {"reach.rockers": "true", "reach.rocker_lead": "0.06"}
    lowered = planner.plan(build_preset("inclined", seed=0, overrides=overrides))
    band = planner.plan(build_preset("inclined", seed=0, overrides={**overrides, "reach.surface_fit": '"band"'}))
    out = [sum(not x.ok for x in q.reach) for q in (lowered, band)]
    assert out[1] < out[0] / 2, out


def test_the_band_fit_and_the_rocker_lead_are_checked_spec_fields():
    base = spec_to_dict(build_preset("flat", overrides=_LONG))
    with pytest.raises(SpecError, match=r"reach\.surface_fit"):
        spec_from_dict({**base, "reach": {**base["reach"], "surface_fit": "taut"}})
    with pytest.raises(SpecError, match=r"reach\.rocker_lead"):
        spec_from_dict({**base, "reach": {**base["reach"], "rocker_lead": 0.2}})
    ok = spec_from_dict({**base, "reach": {**base["reach"], "surface_fit": "band", "rocker_lead": 0.05}})
    assert ok.reach is not None and ok.reach.surface_fit == "band" and ok.reach.rocker_lead == 0.05
    assert spec_from_dict(spec_to_dict(ok)) == ok


# -- the ZMP and toe-offs timed by it (planner.zmp, planner.rolling.Support) ---------------------


def test_the_zmp_of_a_point_mass_and_its_margin_in_a_support_polygon():
    from planner.zmp import hull_margin, zmp

    com = np.array([[0.1, 0.2, 1.0], [0.0, 0.0, 1.0]])
    acc = np.array([[0.0, 0.0, 0.0], [0.981, -0.4905, 0.0]])
    p = zmp(com, acc, np.zeros(2), G)
    np.testing.assert_allclose(p, [[0.1, 0.2], [-0.1, 0.05]], atol=1e-12)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    assert hull_margin(np.array([0.5, 0.2]), square) == pytest.approx(0.2)
    assert hull_margin(np.array([1.3, 0.5]), square) == pytest.approx(-0.3)
    edge = np.array([[0.0, -0.05], [0.0, 0.05]])  # a toe edge alone: a segment
    assert hull_margin(np.array([0.02, 0.0]), edge) == pytest.approx(-0.02)


def _support_margins(p: planner.Plan, side: Side, t0: float, t1: float) -> np.ndarray:
    """The ZMP's margin in the feet at the plan's samples in [t0, t1] (planner.zmp)."""
    from planner.zmp import hull_margin, zmp

    tr = p.trajectory
    assert tr is not None
    half = 0.05
    out = []
    for i in np.flatnonzero((tr.t >= t0) & (tr.t <= t1)):
        corners = []
        for s in Side:
            f = tr.feet[s]
            if f.mode[i] == ContactMode.SWING:
                continue
            rot = matrices_from_quats(f.quat[i : i + 1])[0]
            xs = {ContactMode.FLAT: (0.12, -0.12), ContactMode.TOE: (0.12,), ContactMode.HEEL: (-0.12,)}[
                ContactMode(f.mode[i])
            ]
            corners += [f.position[i] + rot @ np.array([x, y, 0.0]) for x in xs for y in (half, -half)]
        c = np.array(corners)
        z = zmp(tr.com[i : i + 1], tr.com_acceleration[i : i + 1], np.array([c[:, 2].mean()]), p.spec.gravity)[0]
        out.append(hull_margin(z, c[:, :2]))
    return np.array(out)


def test_with_rockers_the_start_foot_rolls_onto_its_toe_only_once_the_zmp_allows():
    from planner.rolling import ZMP_MARGIN

    overrides = {
        "step_length": "0.6",
        "apex_velocity": "0.63",
        "com_height": "1.0",
        "n_steps": "4",
        "reach.rolling": "true",
        "com_surface": '"reach"',
        "reach.rockers": "true",
        "start.foot_x": "-0.45",
        "start.duration": "0.65",
        "double_support_fraction": "0",
    }
    p = planner.plan(build_preset("flat", overrides=overrides))
    tr = p.trajectory
    assert tr is not None and p.start is not None
    start_foot = p.start.foot
    toe = np.flatnonzero((tr.feet[start_foot].mode == ContactMode.TOE) & (tr.t <= p.start.junction_time))
    assert len(toe) > 0  # it does roll before lift-off
    margins = _support_margins(p, start_foot, tr.t[toe[0]], p.start.junction_time - 1e-3)
    assert margins.min() >= ZMP_MARGIN - 1e-3


def test_without_rockers_a_small_strike_cap_is_still_valid_and_the_new_fields_are_not_written():
    base = spec_to_dict(build_preset("flat", overrides=_LONG))
    assert not {"rockers", "rocker_min_deg", "rocker_lead", "surface_fit"} & set(base["reach"])  # hashes as before
    small = spec_from_dict({**base, "reach": {**base["reach"], "strike_max_deg": 8.0}})
    assert small.reach is not None and not small.reach.rockers
    with pytest.raises(SpecError, match=r"reach\.rocker_min_deg"):
        spec_from_dict({**base, "reach": {**base["reach"], "strike_max_deg": 8.0, "rockers": True}})
    with pytest.raises(SpecError, match=r"reach\.surface_fit"):
        spec_from_dict({**base, "com_surface": "fixed", "reach": {**base["reach"], "surface_fit": "band"}})


def test_a_strike_whose_need_no_pitch_covers_ends_as_early_as_the_rest_allows():
    """A landing leg that needs more than the strike cap in the air (before touchdown) leaves
    that need uncovered whatever the strike's end; the strike then ends at the first end that
    covers the rest, not at the window's bound (it held ``inclined``'s stop foot on its heel edge
    to the end of the plan, the plan's ZMP up to 21 mm outside the support).
    """
    from planner.plan import Foothold
    from planner.rolling import Roll, _fit

    cap = np.radians(15.0)
    land, bound = 1.0, 3.0
    t = np.linspace(0.8, bound, 2201)
    need = np.where(
        t < land, np.radians(20.0) * (t - 0.8) / 0.2, np.radians(12.0) * np.clip(1.0 - (t - land) / 0.3, 0, 1)
    )
    hold = Foothold(Side.LEFT, (0.0, 0.1, 0.0), (1.0, 0.0, 0.0, 0.0), land, None, None)
    template = Roll(Side.LEFT, "strike", -0.12, -1.0, 0.8, land, bound, hold)
    ends = np.linspace(land + 0.3, bound, 12)
    strike = _fit(need, t, cap, ends, bound, template, "t_end")
    assert strike is not None and strike.pitch == pytest.approx(-cap)
    after = t >= land
    pitch = np.abs(strike.profile(t)[0])
    assert np.all(pitch[after] >= need[after] - 1e-9)  # what can be covered is
    assert strike.t_end < 1.6  # and the foot is flat long before the bound


def _com_weights(p: planner.Plan, seconds: float) -> tuple[dict[str, set[float]], WBCWeights]:
    """The QP's CoM task weights seen in double support and in single support on an edge or a
    flat sole, walking plan ``p`` in MuJoCo for ``seconds``."""
    import mujoco

    from tests._controllers_common import standing_on

    tr = p.trajectory
    assert tr is not None
    model, data, wbc = standing_on(p)
    seen: dict[str, set[float]] = {"edge": set(), "flat": set(), "double": set()}
    for _ in range(int(seconds / model.opt.timestep)):
        result = wbc.compute(data)
        k = wbc.ref.index(data.time)
        stance = [s for s in (Side.LEFT, Side.RIGHT) if result.stance[s]]
        key = ""
        if len(stance) == 2:
            key = "double"
        elif len(stance) == 1:
            key = "edge" if tr.feet[stance[0]].mode[k] in (ContactMode.TOE, ContactMode.HEEL) else "flat"
        if key:
            seen[key].update(float(w) for w in wbc._w[0:3])
        data.ctrl[:] = result.torque
        mujoco.mj_step(model, data)
    return seen, wbc.weights


def test_on_rockers_the_qp_weighs_the_com_more_in_every_single_support():
    """A plan on rockers: every single support (on an edge or the flat sole between) has
    ``WBCWeights.com_rockers``, double support ``com_double_support``; without rockers single
    support has ``com``; walked in MuJoCo over the first 2 s."""
    seen, w = _com_weights(_plan(**{"reach.rockers": "true"}), 2.0)
    assert w.com_rockers > w.com
    assert seen == {"edge": {w.com_rockers}, "flat": {w.com_rockers}, "double": {w.com_double_support}}
    seen, w = _com_weights(_plan(), 2.0)
    assert seen["flat"] == {w.com} and seen["double"] == {w.com_double_support}
