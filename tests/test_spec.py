"""Step spec loading: round trips and every bad-input error."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from planner.errors import SpecError
from planner.presets import build_preset
from planner.side import Side
from planner.spec import load_spec, parse_spec_text, spec_to_dict, spec_to_toml

GOOD = """
name = "ok"
[initial]
com_y = -0.05
[[steps]]
x = 0.0
z = 0.0
y = -0.1
apex_velocity = 0.5
[[steps]]
x = 0.5
z = 0.05
apex_velocity = 0.5
roll_deg = 10.0
"""


def problems(text: str, json_format: bool = False) -> list[str]:
    with pytest.raises(SpecError) as info:
        parse_spec_text(text, json_format=json_format)
    return [str(p) for p in info.value.problems]


def test_good_spec_loads_with_defaults_and_radians():
    spec = parse_spec_text(GOOD, json_format=False)
    assert spec.gravity == 9.81
    assert spec.double_support_fraction == 0.25
    assert [s.foot for s in spec.steps] == [Side.RIGHT, Side.LEFT]
    assert spec.steps[1].y is None
    assert spec.steps[1].roll == pytest.approx(math.radians(10.0))


def test_toml_round_trip_gives_an_equal_spec():
    spec = build_preset("inclined", seed=3)
    again = parse_spec_text(spec_to_toml(spec), json_format=False)
    assert again == spec


def test_json_with_the_same_structure_is_accepted(tmp_path: Path):
    spec = build_preset("concave")
    path = tmp_path / "s.json"
    path.write_text(json.dumps(spec_to_dict(spec)))
    assert load_spec(path) == spec


def test_unknown_key_is_reported_with_a_suggestion():
    msgs = problems(GOOD.replace("apex_velocity = 0.5\nroll", "apex_velocty = 0.5\nroll"))
    assert any("steps[1].apex_velocty" in m and "apex_velocity" in m for m in msgs)
    assert any("steps[1].apex_velocity" in m and "missing" in m for m in msgs)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_non_finite_numbers_are_rejected(bad: str):
    msgs = problems(GOOD.replace("z = 0.05", f"z = {bad}"))
    assert any(m.startswith("steps[1].z: expected a finite number") for m in msgs)


def test_wrong_types_are_rejected():
    msgs = problems(
        GOOD.replace("apex_velocity = 0.5\nroll", 'apex_velocity = "fast"\nroll').replace('name = "ok"', "name = 3")
    )
    assert any(m.startswith("steps[1].apex_velocity: expected a number") and "'fast'" in m for m in msgs)
    assert any(m.startswith("name: expected a non-empty string") for m in msgs)


def test_booleans_are_not_numbers():
    msgs = problems(GOOD.replace("gravity", "x").replace('name = "ok"', 'name = "ok"\ngravity = true'))
    assert any(m.startswith("gravity: expected a number") for m in msgs)


def test_out_of_range_values_name_the_range():
    text = GOOD.replace("apex_velocity = 0.5\nroll", "apex_velocity = -0.5\nroll").replace(
        'name = "ok"', 'name = "ok"\ndouble_support_fraction = 1.0'
    )
    msgs = problems(text)
    assert any(m.startswith("steps[1].apex_velocity: expected a number in (0, 10] m/s, got -0.5") for m in msgs)
    assert any(m.startswith("double_support_fraction: expected a number in [0, 1), got 1.0") for m in msgs)


def test_all_problems_are_reported_at_once():
    text = GOOD.replace("z = 0.05", "z = nan").replace("x = 0.5", "x = -1.0").replace("y = -0.1", "")
    msgs = problems(text)
    assert len(msgs) >= 3
    assert any(m.startswith("steps[0].y") for m in msgs)
    assert any(m.startswith("steps[1].x") and "strictly increasing" in m for m in msgs)


def test_sides_must_alternate():
    msgs = problems(GOOD.replace("roll_deg = 10.0", 'roll_deg = 10.0\nfoot = "right"'))
    assert any(m.startswith("steps[1].foot") and "alternate" in m for m in msgs)


def test_explicit_terrain_forbids_step_heights():
    text = GOOD + "\n[[terrain]]\ncentre = [0.0, 0.0, 0.0]\nsize = [3.0, 1.0]\n"
    msgs = problems(text)
    assert any(m.startswith("steps[0].z") and "terrain" in m for m in msgs)
    assert any(m.startswith("steps[1].roll_deg") for m in msgs)


def test_terrain_board_fields_are_checked():
    text = GOOD.replace("z = 0.0\n", "").replace("z = 0.05\n", "").replace("roll_deg = 10.0\n", "")
    text += "\n[[terrain]]\ncentre = [0.0, 0.0]\nsize = [3.0, -1.0]\n"
    msgs = problems(text)
    assert any(m.startswith("terrain[0].centre: expected an array of 3") for m in msgs)
    assert any(m.startswith("terrain[0].size: expected an array of 2 positive") for m in msgs)


def test_surface_vertices_must_increase_and_be_two_or_more():
    msgs = problems(GOOD + "\n[[surface]]\nx = 1.0\nz = 1.0\n")
    assert any(m.startswith("surface:") and "at least 2" in m for m in msgs)
    msgs = problems(GOOD + "\n[[surface]]\nx = 1.0\nz = 1.0\n[[surface]]\nx = 0.5\nz = 1.0\n")
    assert any(m.startswith("surface[1].x") for m in msgs)


def test_step_width_range_must_be_ordered():
    msgs = problems(GOOD + "\n[lateral]\nstep_width_min = 0.5\nstep_width_max = 0.2\n")
    assert any(m.startswith("lateral.step_width_max") for m in msgs)


def test_stance_feet_must_lie_outside_the_steps():
    msgs = problems(GOOD + "\n[start]\nfoot_x = 0.2\n[stop]\nfoot_x = 0.4\n")
    assert any(m.startswith("start.foot_x") for m in msgs)
    assert any(m.startswith("stop.foot_x") for m in msgs)


def test_at_least_two_steps_are_required():
    msgs = problems('name = "one"\n[[steps]]\nx = 0.0\nz = 0.0\ny = -0.1\napex_velocity = 0.5\n')
    assert any(m.startswith("steps:") and "2 to 10000 [[steps]] entries" in m for m in msgs)


def test_integrator_method_is_checked():
    msgs = problems(GOOD + '\n[integrator]\nmethod = "rk4"\n')
    assert any(m.startswith("integrator.method") and "'exact'" in m for m in msgs)


def test_toml_syntax_errors_are_spec_errors():
    msgs = problems("name = \n")
    assert msgs[0].startswith("<syntax>: expected valid TOML")


def test_json_nan_and_duplicate_keys_are_rejected():
    assert problems('{"name": "a", "gravity": NaN}', json_format=True)[0].startswith("<syntax>")
    assert "duplicate key" in problems('{"name": "a", "name": "b"}', json_format=True)[0]


def test_empty_and_missing_files_are_clear(tmp_path: Path):
    empty = tmp_path / "empty.toml"
    empty.write_text("  \n")
    with pytest.raises(SpecError, match="the spec is empty"):
        load_spec(empty)
    with pytest.raises(SpecError, match="an existing spec file"):
        load_spec(tmp_path / "nope.toml")
