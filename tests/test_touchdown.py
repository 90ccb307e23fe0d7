"""Soft touchdown (``swing.touchdown_speed``): a swing that lands descending meets ground the
planner does not know at about height / speed from its planned time, not the tens of ms a swing
arriving at rest is early by; the controller keeps descending past the plan until contact.
"""

from __future__ import annotations

import numpy as np
import pytest

import planner
from controllers.ik import solve_plan
from controllers.wbc import WBCConfig, WholeBodyController
from experiments.config import EpisodeConfig
from experiments.episode import EpisodeResult, run_episode
from experiments.perturbations import Perturbations
from planner.presets import build_preset
from tests._controllers_common import flat_model

NOISE = Perturbations(terrain_noise=0.005, terrain_correlation=0.05)  # unknown to the planner


def _walk(speed: float) -> EpisodeResult:
    overrides = {"n_steps": "6", "swing.touchdown_speed": str(speed)}
    return run_episode(EpisodeConfig(preset="flat", overrides=overrides, perturbations=NOISE))


def test_the_late_descent_continues_at_the_plans_touchdown_speed() -> None:
    plan = planner.plan(build_preset("flat", overrides={"n_steps": "2", "swing.touchdown_speed": "0.3"}))
    assert plan.spec.swing.touchdown_speed == pytest.approx(0.3)
    model, ik = flat_model(), solve_plan(flat_model(), plan)
    assert WholeBodyController(model, plan, ik, WBCConfig(late_descent_speed=0.1)).late_descent_speed == 0.3
    assert WholeBodyController(model, plan, ik, WBCConfig(late_descent_speed=0.5)).late_descent_speed == 0.5


@pytest.mark.slow
def test_a_soft_touchdown_lands_nearer_its_planned_time_on_unknown_bumps() -> None:
    at_rest, soft = _walk(0.0), _walk(0.25)
    assert at_rest.survived and soft.survived, (at_rest.failure, soft.failure)
    early = {
        name: np.array([td.time - td.planned_time for td in r.events.touchdowns])
        for name, r in (("rest", at_rest), ("soft", soft))
    }
    assert len(early["soft"]) == len(early["rest"]) >= 6
    # 5 mm of noise: at rest the foot lands ~40 ms early; at 0.25 m/s about 5 mm / 0.25 m/s = 20 ms
    assert np.median(np.abs(early["rest"])) > 0.03
    assert np.median(np.abs(early["soft"])) < 0.6 * np.median(np.abs(early["rest"]))
    assert soft.metrics.landing_error_max is not None and soft.metrics.landing_error_max < 0.01


def test_a_start_stance_on_a_bump_is_where_the_foot_stood_so_its_unload_is_no_touchdown() -> None:
    """The detector once measured the first lift from the plan's foothold height: a foot that
    started on an 11 mm bump of unknown terrain was 'airborne' as soon as it unloaded for its
    lift-off, and its reload 14 ms later a touchdown 0.6 m short of its foothold."""
    from types import SimpleNamespace

    from experiments.walklog import LIFT_HEIGHT, EventDetector
    from planner.side import Side

    plan = planner.plan(build_preset("flat", overrides={"n_steps": "2"}))
    first = next(f for f in plan.footholds if f.lift_time is not None)
    side, t_lift = first.foot, float(first.lift_time)
    bump = first.position[2] + 2 * LIFT_HEIGHT

    def sample(loaded: bool) -> SimpleNamespace:
        feet = {s: SimpleNamespace(loaded=(s is not side) or loaded) for s in Side}
        return SimpleNamespace(feet=feet, com=np.array([-1.0, 0.0, 1.0]), com_velocity=np.zeros(3))

    det = EventDetector(plan)
    sole = {s: np.array(first.position) for s in Side}
    lows = {s: bump for s in Side}  # both soles stand on the bump
    det.update(0.0, sample(True), sole, lows)
    det.update(t_lift + 0.005, sample(False), sole, lows)  # unloaded for its lift-off, still on the bump
    det.update(t_lift + 0.014, sample(True), sole, lows)  # loaded again: not a landing
    assert det.events.touchdowns == []
    lows[side] = bump + 2 * LIFT_HEIGHT  # it really lifts
    det.update(t_lift + 0.1, sample(False), sole, lows)
    det.update(first.lift_time + 0.4, sample(True), sole, lows)
    assert len(det.events.touchdowns) == 1


def test_a_scuff_just_after_lift_off_is_not_the_landing() -> None:
    """A swinging sole that catches a bump of unknown terrain just after lift-off was taken for
    the landing, 0.6 m short of its foothold (flat, 10 mm of noise); like the controller's
    schedule, the detector now counts a reload only from early_window before the planned landing."""
    from types import SimpleNamespace

    from experiments.walklog import LIFT_HEIGHT, EventDetector
    from planner.side import Side

    plan = planner.plan(build_preset("flat", overrides={"n_steps": "2"}))
    first = next(f for f in plan.footholds if f.lift_time is not None)
    side = first.foot
    landing = next(f for f in plan.footholds if f.foot is side and f.land_time > first.land_time)

    def sample(loaded: bool) -> SimpleNamespace:
        feet = {s: SimpleNamespace(loaded=(s is not side) or loaded) for s in Side}
        return SimpleNamespace(feet=feet, com=np.array([-1.0, 0.0, 1.0]), com_velocity=np.zeros(3))

    det = EventDetector(plan, early_window=0.08)
    ground = first.position[2]
    sole = {s: np.array(first.position) for s in Side}
    det.update(0.0, sample(True), sole, {s: ground for s in Side})
    up = {s: ground for s in Side} | {side: ground + 2 * LIFT_HEIGHT}
    det.update(first.lift_time + 0.02, sample(False), sole, up)  # airborne
    det.update(first.lift_time + 0.03, sample(True), sole, up)  # the toe catches a bump: a scuff
    assert det.events.touchdowns == []
    det.update(first.lift_time + 0.05, sample(False), sole, up)
    there = sole | {side: np.array(landing.position)}
    det.update(landing.land_time - 0.01, sample(True), there, {s: ground for s in Side})
    assert [td.foothold for td in det.events.touchdowns] == [plan.footholds.index(landing)]
    assert det.events.touchdowns[0].error < 1e-9
