"""Property tests (hypothesis): the spec parser over generated specs, and the planner's invariants
over generated gaits (step lengths, heights, tilts and apex velocities drawn from walkable ranges).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import planner
from planner.errors import SpecError
from planner.spec import apply_overrides, parse_spec_text, spec_from_dict, spec_to_dict, spec_to_toml

FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
PLANS = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def raw_specs(draw: st.DrawFn, max_steps: int = 8) -> dict[str, Any]:
    """A valid spec as plain data: increasing footholds, heights, tilts, apex velocities."""
    n = draw(st.integers(2, max_steps))
    gaps = draw(st.lists(st.floats(0.2, 0.45), min_size=n - 1, max_size=n - 1))
    xs = [0.0, *np.cumsum(gaps).tolist()]
    steps = []
    for k, x in enumerate(xs):
        step: dict[str, Any] = {
            "x": round(x, 6),
            "z": draw(st.floats(-0.03, 0.03)),
            "apex_velocity": draw(st.floats(0.3, 0.7)),
            "roll_deg": draw(st.floats(-8.0, 8.0)),
            "pitch_deg": draw(st.floats(-5.0, 5.0)),
        }
        if k == 0:
            step["y"] = -0.1
        steps.append(step)
    return {
        "name": "generated",
        "com_height": draw(st.floats(0.85, 0.95)),
        "surface_blend": draw(st.floats(0.0, 0.1)),
        "double_support_fraction": draw(st.floats(0.0, 0.4)),
        "initial": {"com_y": -0.1 + 0.03, "com_vy": 0.0},
        "steps": steps,
    }


@FAST
@given(raw_specs())
def test_a_spec_survives_toml_and_plain_data_round_trips(raw: dict[str, Any]) -> None:
    spec = spec_from_dict(raw)
    assert parse_spec_text(spec_to_toml(spec), json_format=False) == spec
    assert spec_from_dict(spec_to_dict(spec)) == spec


@FAST
@given(raw_specs(), st.floats(0.3, 0.7), st.integers(0, 7))
def test_an_indexed_override_changes_that_field_and_nothing_else(raw: dict[str, Any], v: float, k: int) -> None:
    spec = spec_from_dict(raw)
    k = k % len(spec.steps)
    changed = spec_from_dict(apply_overrides(spec_to_dict(spec), {f"steps[{k}].apex_velocity": repr(v)}, _raise))
    assert changed.steps[k].apex_velocity == v
    assert [s for i, s in enumerate(changed.steps) if i != k] == [s for i, s in enumerate(spec.steps) if i != k]


def _raise(problem: object) -> None:
    raise SpecError([problem])  # type: ignore[list-item]


@FAST
@given(st.text(max_size=60))
def test_arbitrary_text_is_a_spec_or_a_spec_error(text: str) -> None:
    try:
        parse_spec_text(text, json_format=False)
    except SpecError as exc:
        assert exc.problems and all(p.path for p in exc.problems)


@FAST
@given(
    raw_specs(),
    st.sampled_from([("x", -1e9), ("apex_velocity", -1.0), ("roll_deg", 90.0), ("z", math.nan), ("x", math.inf)]),
)
def test_a_bad_number_is_named_by_its_path(raw: dict[str, Any], case: tuple[str, float]) -> None:
    key, bad = case
    raw["steps"][-1][key] = bad
    with pytest.raises(SpecError) as info:
        spec_from_dict(raw)
    assert any(p.path == f"steps[{len(raw['steps']) - 1}].{key}" for p in info.value.problems)


@PLANS
@given(raw_specs(max_steps=5))
def test_every_generated_gait_plans_with_the_papers_invariants(raw: dict[str, Any]) -> None:
    spec = spec_from_dict(raw)
    try:
        plan = planner.plan(spec)
    except planner.PlanError:
        return  # some random gaits have no transition or too narrow a step: a named error is fine
    steps = plan.steps
    # apexes in time order at their footholds; transitions between consecutive apexes
    assert all(a.apex_time < b.apex_time for a, b in itertools.pairwise(steps))
    for tr, a, b in zip(plan.transitions, steps, steps[1:], strict=False):
        assert a.cop[0] < tr.com[0] < b.cop[0] and a.apex_time < tr.time < b.apex_time
        assert tr.velocity[0] > 0  # the CoM keeps moving forward through the switch
    # the searched lateral footholds cancel the lateral velocity at the next apex (Eq. 18)
    for s in steps:
        if s.lateral_search is not None:
            assert abs(s.apex_velocity[1]) <= spec.lateral.tolerance
    # the sampled CoM is continuous and starts and ends at rest
    t = plan.trajectory
    assert np.all(np.isfinite(t.com)) and np.all(np.isfinite(t.com_velocity))
    assert np.abs(np.diff(t.com, axis=0)).max() < 1.0 * t.dt * 10  # under 10 m/s between samples
    assert np.linalg.norm(t.com_velocity[0]) < 1e-9 and np.linalg.norm(t.com_velocity[-1]) < 1e-9
    # the feet alternate: never both in the air
    assert np.all(t.feet[planner.Side.LEFT].contact | t.feet[planner.Side.RIGHT].contact)
