"""The user's stability checks: 10-step closed-loop walks on flat, sloped (10 deg), concave and
convex terrain (issue 4 section 3), plan -> IK -> whole-body QP + MuJoCo, at the presets'
defaults (0.3 m steps, ~0.52 m/s average, terrain mu = 1)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from experiments.walk import WalkConfig, run_walk

TARGETS = {
    "com_error_rms": 0.03,  # m
    "com_error_max": 0.06,  # m
    "landing_error_max": 0.02,  # m
}
MIN_MARGIN_P05 = 0.2  # friction-cone margin of MuJoCo's loaded contacts, 5th percentile
SPEED = (0.5, 0.6)  # m/s, average first to last apex


@pytest.mark.parametrize(
    ("preset", "double_support"),
    [
        ("flat", None),
        ("slope", None),
        ("concave", None),
        ("convex", None),
        # the slope once walked only with 0.25-0.35 of each step in double support
        ("slope", "0"),
        ("slope", "0.5"),
    ],
)
def test_the_biped_walks_ten_steps_within_the_targets(preset: str, double_support: str | None, tmp_path: Path) -> None:
    overrides = {} if double_support is None else {"double_support_fraction": double_support}
    result = run_walk(WalkConfig(out=tmp_path / preset, preset=preset, overrides=overrides, progress=False))
    m = result.metrics
    assert m["fell"] is False and m["failure"] is None, m["failure"]
    assert m["steps_planned"] == 10 and m["steps_completed"] == 10
    plan = json.loads((tmp_path / preset / "plan.json").read_text())
    distance = plan["steps"][-1]["cop"][0] - plan["steps"][0]["cop"][0]
    steps = m["per_step"]
    speed = distance / (steps[-1]["apex_time"] - steps[0]["apex_time"])  # simulated apex crossings
    assert SPEED[0] <= speed <= SPEED[1], speed
    for key, limit in TARGETS.items():
        assert m[key] <= limit, (key, m[key])
    assert m["qp_failures"] == 0
    assert m["slip_events"] == 0
    assert m["friction_margin_p05"] >= MIN_MARGIN_P05
