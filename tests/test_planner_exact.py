"""The planner against exact solutions: sharp surfaces have closed forms; blended surfaces are
checked against an independent high-accuracy ODE solve of the general Eq. 10 / Eq. 13."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import planner
from planner.bench import transition_errors
from tests.conftest import lipm_spec
from tests.tolerances import EXACT

G = 9.81


def test_transitions_match_the_closed_form_on_a_sharp_flat_surface():
    vs = [0.5, 0.7, 0.45, 0.6, 0.55]
    spec = lipm_spec(n=5, ys=[-0.1, 0.1, -0.1, 0.1, -0.1]).with_changes(
        steps=[{"x": 0.5 * k, "z": 0.0, "y": (-0.1, 0.1)[k % 2], "apex_velocity": v} for k, v in enumerate(vs)]
    )
    p = planner.plan(spec)
    om2 = G / 0.9
    for tr in p.transitions:
        xa, xb, va, vb = 0.5 * tr.index, 0.5 * (tr.index + 1), vs[tr.index], vs[tr.index + 1]
        x = (vb**2 - va**2 + om2 * (xb**2 - xa**2)) / (2 * om2 * (xb - xa))
        assert tr.com[0] == pytest.approx(x, abs=EXACT)
        assert tr.velocity[0] == pytest.approx(math.sqrt(va**2 + om2 * (x - xa) ** 2), abs=EXACT)
        assert tr.velocity[2] == 0.0


def test_lateral_footholds_and_timing_match_the_closed_form():
    vs = [0.5, 0.6, 0.5, 0.45, 0.55, 0.5]
    spec = lipm_spec(n=6, com_y=-0.06).with_changes(
        steps=[
            {"x": 0.5 * k, "z": 0.0, "apex_velocity": v, **({"y": -0.1} if k == 0 else {})} for k, v in enumerate(vs)
        ]
    )
    p = planner.plan(spec)
    om = math.sqrt(G / 0.9)
    y, e, vy = -0.1, -0.06 + 0.1, 0.0  # foothold, CoM offset from it, lateral velocity at apex 0
    t = p.steps[0].apex_time
    for k, tr in enumerate(p.transitions):
        xa, xb = 0.5 * k, 0.5 * (k + 1)
        tau_a = math.asinh(om * (tr.com[0] - xa) / vs[k]) / om
        tau_b = math.asinh(om * (xb - tr.com[0]) / vs[k + 1]) / om
        e_s = e * math.cosh(om * tau_a) + vy / om * math.sinh(om * tau_a)
        vy_s = e * om * math.sinh(om * tau_a) + vy * math.cosh(om * tau_a)
        y_s = y + e_s
        y_next = y_s + vy_s / (om * math.tanh(om * tau_b))
        e = (y_s - y_next) * math.cosh(om * tau_b) + vy_s / om * math.sinh(om * tau_b)
        vy, y = 0.0, y_next
        t += tau_a + tau_b
        step = p.steps[k + 1]
        assert tr.com[1] == pytest.approx(y_s, abs=EXACT)
        assert tr.velocity[1] == pytest.approx(vy_s, abs=EXACT)
        assert step.cop[1] == pytest.approx(y_next, abs=EXACT)
        assert step.apex_com[1] == pytest.approx(y_next + e, abs=EXACT)
        assert step.apex_time == pytest.approx(t, abs=EXACT)
        assert abs(step.apex_velocity[1]) <= spec.lateral.tolerance


def test_rolled_footholds_use_the_cop_height_at_the_searched_lateral_position():
    spec = lipm_spec(n=2)
    raw = planner.spec_to_dict(spec)
    for k, s in enumerate(raw["steps"]):
        s["roll_deg"] = 10.0 if k % 2 else -10.0
        s["z"] = 0.05 * k
    p = planner.plan(planner.spec_from_dict(raw))
    for s in p.steps:
        roll = math.radians(10.0 if s.index % 2 else -10.0)
        assert s.cop[2] == pytest.approx(0.05 * s.index + s.cop[1] * math.tan(roll), abs=1e-12)
        if s.lateral_search is not None:
            assert s.lateral_search.residual <= spec.lateral.tolerance
            assert s.lateral_search.iterations >= 1


def test_sharp_inclined_preset_transitions_are_exact_to_the_required_precision():
    paper_surface = {"surface_blend": "0", "com_surface": '"fixed"'}  # the closed form is for its surface
    p = planner.plan(planner.presets.build_preset("inclined", seed=2, overrides=paper_surface))
    ex, ev = transition_errors(p)
    assert ex < EXACT and ev < EXACT


def test_symmetric_flat_gait_is_periodic():
    p = planner.plan(lipm_spec(n=8, blend=0.1, ds=0.25, com_y=-0.05))
    ys = [s.cop[1] for s in p.steps]
    np.testing.assert_allclose(ys[2:], ys[:-2], atol=EXACT)
    apex_y = [s.apex_com[1] for s in p.steps]
    np.testing.assert_allclose(apex_y[2:], apex_y[:-2], atol=EXACT)
    dt = np.diff([s.apex_time for s in p.steps])
    np.testing.assert_allclose(dt, dt[0], atol=EXACT)
    vx = [tr.velocity[0] for tr in p.transitions]
    np.testing.assert_allclose(vx, vx[0], atol=EXACT)
    # mirror symmetry about the gait's centre line
    centre = (ys[0] + ys[1]) / 2
    np.testing.assert_allclose(np.array(apex_y[1::2]) - centre, -(np.array(apex_y[0:-1:2]) - centre), atol=EXACT)


def _ode_until(m_spec, x_target, forward):
    """Integrate the general Eq. 10 of one step from its apex to x_target (independent check)."""
    surface, xc, zc, v0 = m_spec

    def f(_t, s):
        x, v = s
        z = float(surface.z(x))
        dz = float(surface.dz(x))
        ddz = float(surface.ddz(x))
        return [v, (x - xc) * (G + ddz * v * v) / (z - zc - dz * (x - xc))]

    def hit(_t, s):
        return s[0] - x_target

    hit.terminal = True
    span = [0.0, 5.0] if forward else [0.0, -5.0]
    sol = solve_ivp(f, span, [xc, v0], method="DOP853", rtol=1e-12, atol=1e-14, events=hit, max_step=0.002)
    return sol.t_events[0][0], sol.y_events[0][0][1]


def test_blended_surface_transitions_agree_with_an_independent_ode_solve():
    p = planner.plan(lipm_spec(n=4, v=0.55, blend=0.2, z=[0.0, 0.1, 0.05, 0.2], com_y=-0.06))
    for tr in p.transitions:
        a, b = p.steps[tr.index], p.steps[tr.index + 1]
        ta, va = _ode_until((p.surface, a.cop[0], a.cop[2], a.apex_velocity[0]), tr.com[0], True)
        tb, vb = _ode_until((p.surface, b.cop[0], b.cop[2], b.apex_velocity[0]), tr.com[0], False)
        assert va == pytest.approx(tr.velocity[0], abs=1e-8)
        assert vb == pytest.approx(tr.velocity[0], abs=1e-8)
        assert a.apex_time + ta == pytest.approx(tr.time, abs=1e-8)
        assert b.apex_time + tb == pytest.approx(tr.time, abs=1e-8)


def test_lateral_motion_on_blended_surface_agrees_with_an_independent_solve():
    p = planner.plan(lipm_spec(n=3, v=0.55, blend=0.2, z=[0.0, 0.1, 0.05], com_y=-0.06, ds=0.0))
    tr = p.trajectory
    s0, s1 = p.steps[0], p.steps[1]
    # from apex 0 to the transition over foot 0, then to apex 1 over foot 1, with Omega^2 = xddot/u
    i0 = round(s0.apex_time / tr.dt)
    i1 = round(s1.apex_time / tr.dt)
    t = tr.t[i0 : i1 + 1]
    x = tr.com[i0 : i1 + 1, 0]
    t_s = p.transitions[0].time

    def f(tt, s):
        xi = np.interp(tt, t, x)
        foot = s0 if tt < t_s else s1
        z, dz, ddz = (float(v) for v in (p.surface.z(xi), p.surface.dz(xi), p.surface.ddz(xi)))
        v = float(np.interp(tt, t, tr.com_velocity[i0 : i1 + 1, 0]))
        om2 = (G + ddz * v * v) / (z - foot.cop[2] - dz * (xi - foot.cop[0]))
        return [s[1], om2 * (s[0] - foot.cop[1])]

    y0 = tr.com[i0, 1]
    vy0 = tr.com_velocity[i0, 1]
    sol = solve_ivp(f, [t[0], t[-1]], [y0, vy0], method="DOP853", rtol=1e-10, atol=1e-12, max_step=1e-3)
    # the check is limited by the 1 ms interpolation of x(t), not by the planner
    assert sol.y[0, -1] == pytest.approx(tr.com[i1, 1], abs=2e-5)
    assert sol.y[1, -1] == pytest.approx(tr.com_velocity[i1, 1], abs=2e-4)


def test_paper_integrator_converges_at_first_order():
    base = lipm_spec(n=3, ys=[-0.1, 0.1, -0.1])  # asymmetric: equal steps would hide the error
    base = base.with_changes(
        steps=[
            {"x": x, "z": 0.0, "y": y, "apex_velocity": v}
            for x, y, v in ((0.0, -0.1, 0.5), (0.45, 0.1, 0.7), (1.0, -0.1, 0.4))
        ]
    )
    errors = []
    epsilons = [4e-3, 2e-3, 1e-3, 5e-4]
    for eps in epsilons:
        p = planner.plan(base.with_changes(integrator={"method": "paper", "epsilon": eps}))
        errors.append(transition_errors(p))
    exact = transition_errors(planner.plan(base))
    assert max(exact) < EXACT
    for j in range(2):  # position and velocity errors
        e = np.array([err[j] for err in errors])
        order = np.log2(e[:-1] / e[1:])
        assert np.all(e[1:] < e[:-1]), e
        assert np.all((order > 0.7) & (order < 1.4)), order


def test_search_without_roll_lands_in_one_newton_step_and_with_roll_in_a_few():
    vs = [0.5, 0.6, 0.5, 0.45, 0.55, 0.5]
    spec = lipm_spec(n=6, com_y=-0.06).with_changes(
        steps=[
            {"x": 0.5 * k, "z": 0.0, "apex_velocity": v, **({"y": -0.1} if k == 0 else {})} for k, v in enumerate(vs)
        ]
    )
    p = planner.plan(spec)
    for s in p.steps[1:]:
        assert s.lateral_search.method == "secant"
        assert s.lateral_search.iterations <= 1  # v_y(end) is affine in the foothold
        assert s.lateral_search.residual < 1e-12
    assert any(s.lateral_search.iterations == 1 for s in p.steps[1:])
    rolled = planner.plan(planner.presets.build_preset("inclined", seed=3))
    assert max(s.lateral_search.iterations for s in rolled.steps[1:]) <= 3
