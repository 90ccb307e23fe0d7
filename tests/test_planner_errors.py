"""Planning failures: typed errors that name the step and what to change, with partial plans."""

from __future__ import annotations

import json

import pytest

import planner
from planner.errors import LateralSearchError, NoTransitionError, StanceError, StepWidthError, SurfaceError
from tests.conftest import lipm_spec


def _steps(vs: list[float], step: float = 0.5) -> list[dict[str, object]]:
    return [{"x": step * k, "z": 0.0, "apex_velocity": v, **({"y": -0.1} if k == 0 else {})} for k, v in enumerate(vs)]


def test_incompatible_apex_velocities_have_no_transition_and_keep_a_partial_plan():
    spec = lipm_spec(n=4).with_changes(steps=_steps([0.5, 0.5, 2.5, 0.5]))
    with pytest.raises(NoTransitionError) as info:
        planner.plan(spec)
    err = info.value
    assert "steps[1] and steps[2]" in str(err) and "apex_velocity" in str(err)
    assert err.step == 2
    partial = err.partial
    assert partial is not None and partial.complete is False
    assert len(partial.steps) == 2 and len(partial.transitions) == 1
    d = json.loads(partial.to_json())
    assert d["complete"] is False and d["trajectory"] is None and "steps[1] and steps[2]" in d["failure"]


def test_a_too_slow_follower_has_no_transition():
    spec = lipm_spec(n=3).with_changes(steps=_steps([2.0, 0.2, 0.5]))
    with pytest.raises(NoTransitionError, match="raise steps\\[1\\].apex_velocity"):
        planner.plan(spec)


def test_a_searched_foothold_that_crosses_the_other_foot_is_an_error():
    # the CoM starts far outside the first foot with a velocity towards the outside
    spec = lipm_spec(n=4, com_y=-0.2).with_changes(initial={"com_y": -0.2, "com_vy": -0.3})
    with pytest.raises(StepWidthError) as info:
        planner.plan(spec)
    assert "steps[1]" in str(info.value) and ("crosses" in str(info.value) or "width" in str(info.value))
    assert info.value.partial is not None


def test_a_searched_foothold_outside_the_width_range_is_an_error():
    spec = lipm_spec(n=4, com_y=0.0)  # CoM 0.1 m inside the first foot: very wide steps
    with pytest.raises(StepWidthError, match="step_width_min..max"):
        planner.plan(spec.with_changes(lateral={"step_width_max": 0.3}))


def test_an_unreachable_tolerance_is_a_search_error():
    spec = lipm_spec(n=3, z=[0.0, 0.05, 0.1]).with_changes(lateral={"tolerance": 1e-30})
    raw = planner.spec_to_dict(spec)
    for s in raw["steps"]:
        s["roll_deg"] = 10.0  # nonlinear in y: the secant does not land exactly
    with pytest.raises(LateralSearchError, match="lateral.tolerance"):
        planner.plan(planner.spec_from_dict(raw))


def test_a_surface_too_close_to_the_feet_is_rejected():
    spec = lipm_spec(n=3).with_changes(surface=[{"x": -2.0, "z": 0.9}, {"x": 0.7, "z": 0.9}, {"x": 1.2, "z": 0.02}])
    with pytest.raises(SurfaceError, match="above the CoP"):
        planner.plan(spec)


def test_a_curved_surface_that_would_need_a_pulling_leg_is_rejected():
    # a sharp CoM-surface peak between two feet, rounded over only 5 cm: g + z'' xdot^2 < 0
    surface = [{"x": -2.0, "z": 0.9}, {"x": 0.25, "z": 1.0}, {"x": 0.5, "z": 0.9}, {"x": 3.0, "z": 0.9}]
    spec = lipm_spec(n=3, v=0.8, blend=0.05).with_changes(surface=surface)
    with pytest.raises(SurfaceError, match="leave the ground"):
        planner.plan(spec)


def test_a_start_duration_too_long_is_rejected():
    spec = lipm_spec(n=3).with_changes(start={"duration": 30.0})
    with pytest.raises(StanceError, match="start.duration") as info:
        planner.plan(spec)
    # its partial plan has no timed step yet, and it is still valid JSON (it once held a NaN time)
    partial = info.value.partial
    assert partial is not None and partial.steps == ()
    assert json.loads(partial.to_json())["complete"] is False


def test_a_foothold_next_to_a_riser_cannot_be_swung_from():
    from planner.errors import SwingError

    steps = [{"x": 0.3 * k, "apex_velocity": 0.45, **({"y": -0.1125} if k == 0 else {})} for k in range(4)]
    # a 10 cm block starting 5 cm in front of steps[1] (under its 0.26 m swing.sole_length)
    terrain = [
        {"centre": [0.0, 0.0, 0.0], "size": [4.0, 2.0]},
        {"centre": [0.35 + 0.5, 0.0, 0.1], "size": [1.0, 2.0]},
    ]
    spec = planner.spec_from_dict(
        {"name": "riser", "com_height": 0.95, "initial": {"com_y": -0.06}, "steps": steps, "terrain": terrain}
    )
    with pytest.raises(SwingError, match="sole_length"):
        planner.plan(spec)
