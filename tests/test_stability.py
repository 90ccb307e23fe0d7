"""The user's stability checks: 10-step closed-loop walks on flat, sloped (10 deg), concave and
convex terrain, plan -> IK -> whole-body QP + MuJoCo, at the presets' defaults (0.3 m steps, about
0.52 m/s average, terrain mu = 1), on both bipeds (the presets fitted to ``biped_160`` by dynamic
similarity: planner/presets.py)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import models
from experiments.config import EpisodeConfig
from experiments.walk import WalkConfig, run_walk

MODELS = Path(models.__file__).resolve().parent
TARGETS = {
    "com_error_rms": 0.03,  # m
    "com_error_max": 0.06,  # m
    "landing_error_max": 0.02,  # m
}
MIN_MARGIN_P05 = 0.2  # friction-cone margin of MuJoCo's loaded contacts, 5th percentile
SPEED = (0.5, 0.6)  # m/s, the planned average first to last apex for models/biped (0.97 m legs)
SPEED_TOLERANCE = 0.05  # the simulated average within 5 % of the planned one
CASES = [
    ("flat", None),
    ("slope", None),
    ("concave", None),
    ("convex", None),
    # the slope once walked only with 0.25-0.35 of each step in double support
    ("slope", "0"),
    ("slope", "0.5"),
]


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["biped", "biped_160"])
@pytest.mark.parametrize(("preset", "double_support"), CASES)
def test_the_biped_walks_ten_steps_within_the_targets(
    robot: str, preset: str, double_support: str | None, tmp_path: Path
) -> None:
    overrides = {} if double_support is None else {"double_support_fraction": double_support}
    out = tmp_path / preset
    episode = EpisodeConfig(preset=preset, overrides=overrides, robot=MODELS / robot)
    result = run_walk(WalkConfig(out=out, episode=episode, progress=False))
    m = result.metrics
    assert m["fell"] is False and m["failure"] is None, m["failure"]
    assert m["steps_planned"] == 10 and m["steps_completed"] == 10
    plan = json.loads((out / "plan.json").read_text())
    distance = plan["steps"][-1]["cop"][0] - plan["steps"][0]["cop"][0]
    planned = distance / (plan["steps"][-1]["apex_time"] - plan["steps"][0]["apex_time"])
    froude = math.sqrt(models.load_robot(MODELS / robot).leg_length / 0.97)  # equal Froude number
    assert SPEED[0] * froude <= planned <= SPEED[1] * froude, planned
    steps = m["per_step"]
    simulated = distance / (steps[-1]["apex_time"] - steps[0]["apex_time"])  # simulated apex crossings
    assert simulated == pytest.approx(planned, rel=SPEED_TOLERANCE)
    for key, limit in TARGETS.items():
        assert m[key] <= limit, (key, m[key])
    assert m["qp_failures"] == 0
    assert m["slip_events"] == 0
    assert m["friction_margin_p05"] >= MIN_MARGIN_P05
