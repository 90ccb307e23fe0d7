"""Presets: every one plans, each is reproducible per seed, overrides are validated."""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
from planner.errors import SpecError
from planner.presets import PRESETS, build_preset


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_preset_plans_completely(name: str):
    p = planner.plan(build_preset(name, seed=1))
    assert p.complete and p.trajectory is not None
    for s in p.steps[1:]:
        assert s.lateral_search is not None and s.lateral_search.residual <= p.spec.lateral.tolerance
    # human scale: the CoM stays 0.7-1.1 m above the stance foothold at every apex
    for s in p.steps:
        assert 0.7 <= s.apex_com[2] - s.cop[2] <= 1.1


@pytest.mark.parametrize("name", list(PRESETS))
def test_presets_are_reproducible_per_seed(name: str):
    assert build_preset(name, seed=5) == build_preset(name, seed=5)


def test_inclined_differs_between_seeds_and_matches_the_paper():
    a, b = build_preset("inclined", seed=1), build_preset("inclined", seed=2)
    assert a != b
    z = np.array([s.z for s in a.steps])
    assert len(a.steps) == 25
    assert np.abs(np.diff(z)).max() <= 0.2
    assert {round(math.degrees(abs(s.roll)), 9) for s in a.steps} == {10.0}
    p = planner.plan(a)
    avg = (p.steps[-1].cop[0] - p.steps[0].cop[0]) / (p.steps[-1].apex_time - p.steps[0].apex_time)
    assert 0.75 <= avg <= 0.85  # the paper's 0.8 m/s average


def test_mocap_board_follows_table_one():
    spec = build_preset("mocap_board")
    assert len(spec.steps) == 7
    assert spec.steps[-1].x - spec.steps[0].x == pytest.approx(3.31)
    (board,) = spec.terrain
    assert board.size == (1.75, 0.7)
    p = planner.plan(spec)
    assert p.terrain.height_at(board.centre[0] - 0.875 + 1e-9, 0.0) == pytest.approx(0.45)


def test_concave_and_convex_are_lateral_v_and_roof():
    for name, sign in (("concave", 1.0), ("convex", -1.0)):
        p = planner.plan(build_preset(name))
        for s in p.steps:
            assert sign * s.cop[2] > 0  # the V rises (roof falls) away from y = 0
            assert s.cop[2] == pytest.approx(sign * abs(s.cop[1]) * math.tan(math.radians(10.0)), abs=1e-12)


def test_parameter_and_spec_path_overrides():
    spec = build_preset(
        "flat", overrides={"n_steps": "12", "lateral.tolerance": "1e-8", "double_support_fraction": "0.5"}
    )
    assert len(spec.steps) == 12 and spec.lateral.tolerance == 1e-8 and spec.double_support_fraction == 0.5


def test_bad_overrides_are_spec_errors():
    with pytest.raises(SpecError, match="n_steps"):
        build_preset("flat", overrides={"n_steps": "1.5"})
    with pytest.raises(SpecError, match="no_such_key"):
        build_preset("flat", overrides={"no_such_key": "1"})
    with pytest.raises(SpecError, match="preset"):
        build_preset("moon")


def test_indexed_spec_path_overrides_address_one_list_element():
    spec = build_preset(
        "flat", overrides={"steps[3].apex_velocity": "0.5", "steps[-1].roll_deg": "4", "steps[0].y": "-0.12"}
    )
    velocities = [s.apex_velocity for s in spec.steps]
    assert velocities[3] == 0.5 and velocities.count(0.45) == len(velocities) - 1
    assert spec.steps[-1].roll == pytest.approx(math.radians(4.0)) and spec.steps[-2].roll == 0.0
    assert spec.steps[0].y == -0.12


@pytest.mark.parametrize(
    ("key", "expected"),
    [
        ("steps[10].apex_velocity", r"an index of steps in \[-10, 10\)"),
        ("steps.3.apex_velocity", r"dotted keys and \[k\] indices"),
        ("steps[x].y", r"dotted keys and \[k\] indices"),
        ("lateral[0]", "a list at lateral"),
        ("steps[2].apex_velocity", r"steps\[2\]\.apex_velocity: expected a finite number"),
    ],
)
def test_bad_indexed_overrides_name_the_path_and_what_was_expected(key: str, expected: str):
    with pytest.raises(SpecError, match=expected):
        build_preset("flat", overrides={key: "nan" if key.endswith("apex_velocity") and "[2]" in key else "0.5"})
