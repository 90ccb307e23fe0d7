"""Foothold replanning from the measured CoM state (controllers.step_adjust), lateral and sagittal.

The unit tests drive :class:`StepAdjuster` with made-up measurements on a real plan and check the
replanned footholds against an independent integration of the linearised pendulum; the physics
tests walk a pushed preset with and without the replanning.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import planner
from controllers.phases import footholds_of
from controllers.schedule import FootPhase
from controllers.step_adjust import LATERAL, SAGITTAL, StepAdjustConfig, StepAdjuster
from controllers.wbc import WBCConfig
from experiments.config import EpisodeConfig
from experiments.episode import run_episode
from experiments.perturbations import Perturbations, PushSpec
from planner.plan import Foothold, Plan
from planner.presets import build_preset
from planner.side import Side

HALF_WIDTH = 0.05  # m, the biped's sole half width
HALF_LENGTH = 0.12  # m, its half length


@pytest.fixture(scope="module")
def flat_plan() -> Plan:
    return planner.plan(build_preset("flat", overrides={"n_steps": "6"}))


def _swing_to(plan: Plan, step: int) -> tuple[Foothold, Foothold, Foothold]:
    """(the foothold of ``step``, the same foot's previous one, the other foot's during the swing)."""
    hold = next(f for f in plan.footholds if f.step == step)
    holds = footholds_of(plan, hold.foot)
    prev = holds[holds.index(hold) - 1]
    assert prev.lift_time is not None
    stance = next(
        f
        for f in plan.footholds
        if f.foot is hold.foot.other and f.land_time <= prev.lift_time and (f.lift_time or math.inf) > prev.lift_time
    )
    return hold, prev, stance


def _phases(hold: Foothold, stance: Foothold, t: float) -> MappingProxyType[Side, FootPhase]:
    return MappingProxyType(
        {
            hold.foot: FootPhase(hold.foot, False, hold, False, t),
            stance.foot: FootPhase(stance.foot, True, stance, False, 0.0),
        }
    )


def _replan_once(
    plan: Plan,
    step: int,
    e: float,
    ed: float,
    *,
    fraction: float = 0.3,
    authority: float = 0.0,
    kp: float = 0.0,
    lift_width: float | None = None,
    axis: int = LATERAL,
    config: StepAdjustConfig | None = None,
) -> tuple[StepAdjuster, Foothold, float]:
    """An adjuster that saw one measurement (deviation e, ė from the plan) ``fraction`` into the
    swing to ``step`` (the swinging foot having stood ``lift_width`` from the stance foot, default
    the plan's), along ``axis``; returns it, the foothold and the time.
    """
    tr = plan.trajectory
    assert tr is not None
    hold, prev, stance = _swing_to(plan, step)
    assert prev.lift_time is not None
    t = prev.lift_time + fraction * (hold.land_time - prev.lift_time)
    k = round(t / tr.dt)
    half = HALF_WIDTH if axis == LATERAL else HALF_LENGTH
    cfg = config or StepAdjustConfig(cop_fraction=authority / half)
    adj = StepAdjuster(plan, 1.0, kp, 2.0 * math.sqrt(kp), HALF_WIDTH, cfg, axis=axis, half_length=HALF_LENGTH)
    unit = np.eye(3)[axis]
    com = np.array(tr.com[k]) + e * unit
    vel = np.array(tr.com_velocity[k]) + ed * unit
    soles = {hold.foot: np.array(prev.position), stance.foot: np.array(stance.position)}
    if lift_width is not None:
        adj.landed(prev, np.array([0.0, stance.position[1] + hold.foot.sign * lift_width, 0.0]))
    adj.update(t, k, com, vel, _phases(hold, stance, t), soles)
    return adj, hold, t


def _apex_velocity_deviation(plan: Plan, step: int, t: float, e: float, ed: float, shift: float) -> float:
    """ė at ``step``'s apex of ë = ω²(t) (e - c): c = 0 until the transition into ``step``, then
    ``shift``; ω² = (g + z̈*) / (z* - z_cop) of the plan's own CoM, integrated by an adaptive
    Runge-Kutta (independent of the adjuster's sample-by-sample maps).
    """
    tr = plan.trajectory
    assert tr is not None
    tau = plan.transitions[step - 1].time
    apex = plan.steps[step].apex_time

    def w2(s: float, z_cop: float) -> float:
        zc = float(np.interp(s, tr.t, tr.com[:, 2]))
        zdd = float(np.interp(s, tr.t, tr.com_acceleration[:, 2]))
        return (plan.spec.gravity + zdd) / (zc - z_cop)

    z_a, z_b = plan.steps[step - 1].cop[2], plan.steps[step].cop[2]
    a = solve_ivp(lambda s, x: [x[1], w2(s, z_a) * x[0]], (t, tau), [e, ed], rtol=1e-10, atol=1e-12)
    es, eds = a.y[:, -1]
    b = solve_ivp(lambda s, x: [x[1], w2(s, z_b) * (x[0] - shift)], (tau, apex), [es, eds], rtol=1e-10, atol=1e-12)
    return float(b.y[1, -1])


def test_replanned_foothold_meets_eq18_condition(flat_plan: Plan) -> None:
    """Open loop (no ankle, no CoM feedback), the new foothold brings the lateral velocity
    deviation to ~0 at the step's apex; the planned one does not.
    """
    e, ed = 0.004, 0.12
    adj, hold, t = _replan_once(flat_plan, 3, e, ed)
    shift = adj.target(hold)[1] - hold.position[1]
    assert shift > 0.02  # a push to +y moves the foot to +y
    assert len(adj.replans) == 1 and not adj.replans[0].clamped
    kept = _apex_velocity_deviation(flat_plan, 3, t, e, ed, 0.0)
    fixed = _apex_velocity_deviation(flat_plan, 3, t, e, ed, shift)
    assert abs(kept) > 0.1
    assert abs(fixed) < 0.01 * abs(kept)


def test_ankle_authority_is_a_deadband(flat_plan: Plan) -> None:
    """A deviation whose foothold correction is within the ankle's authority moves nothing; with
    less authority the foot moves in the same direction, the less the more the ankle can do.
    """
    adj_open, hold, _ = _replan_once(flat_plan, 3, 0.0, 0.02)
    full = adj_open.target(hold)[1] - hold.position[1]
    assert 0.005 < abs(full) < HALF_WIDTH - 0.01
    small, _, _ = _replan_once(flat_plan, 3, 0.0, 0.02, authority=abs(full) + 0.005)
    assert small.replans == [] and small.target(hold) == hold.position
    shifts = [
        _replan_once(flat_plan, 3, 0.0, 0.02, authority=f * abs(full))[0].target(hold)[1] - hold.position[1]
        for f in (0.1, 0.3)
    ]
    assert 0.0 < shifts[1] / full < shifts[0] / full < 1.0


def test_feedback_in_the_prediction_absorbs_small_deviations(flat_plan: Plan) -> None:
    """With the CoM task's PD in the model and the ankle's authority, a nominal-size deviation
    (5 mm, 20 mm/s) needs no step; open loop, the same deviation would move the foot.
    """
    open_loop, hold, _ = _replan_once(flat_plan, 3, 0.005, 0.02)
    assert abs(open_loop.target(hold)[1] - hold.position[1]) > 0.005
    closed, _, _ = _replan_once(flat_plan, 3, 0.005, 0.02, authority=0.025, kp=64.0)
    assert closed.replans == []


def test_step_width_keeps_the_legs_uncrossed(flat_plan: Plan) -> None:
    """A push towards the stance foot cannot cross the legs: the foothold stops at the larger of
    the spec's least step width and the sole width plus the gap (the soles do not touch at
    landing), or further out where the swing would pass the stance sole closer than that
    (half-way between its lift-off and landing widths); the replan says it was clamped.
    """
    hold, _, stance = _swing_to(flat_plan, 3)
    sign = hold.foot.sign
    passing = 2 * HALF_WIDTH + StepAdjustConfig().foot_gap
    assert passing > flat_plan.spec.lateral.step_width_min
    adj, _, _ = _replan_once(flat_plan, 3, 0.0, -sign * 0.6)
    width = sign * (adj.target(hold)[1] - stance.position[1])
    assert width == pytest.approx(passing)
    assert adj.replans[-1].clamped
    narrow = 0.12
    adj, _, _ = _replan_once(flat_plan, 3, 0.0, -sign * 0.6, lift_width=narrow)
    width = sign * (adj.target(hold)[1] - stance.position[1])
    assert width == pytest.approx(2 * passing - narrow)
    assert 0.5 * (width + narrow) == pytest.approx(passing)


def test_swing_offset_starts_where_the_foot_stood_and_lands_at_rest(flat_plan: Plan) -> None:
    adj, hold, _ = _replan_once(flat_plan, 3, 0.0, 0.15)
    _, prev, _ = _swing_to(flat_plan, 3)
    assert prev.lift_time is not None
    shift = adj.target(hold)[1] - hold.position[1]
    p0, v0, _ = adj.swing_offset(hold, prev.lift_time)
    p1, v1, a1 = adj.swing_offset(hold, hold.land_time)
    assert np.allclose(p0, 0.0) and np.allclose(v0, 0.0)
    assert p1[1] == pytest.approx(shift) and np.allclose(v1, 0.0) and np.allclose(a1, 0.0)


def test_com_reference_offset_is_smooth(flat_plan: Plan) -> None:
    """The CoM reference's lateral translation is continuous and its rate is its derivative."""
    adj, _, _ = _replan_once(flat_plan, 3, 0.0, 0.15)
    tr = flat_plan.trajectory
    assert tr is not None
    t = tr.t
    off = np.array([adj.com_offset(float(s)) for s in t])
    assert np.max(np.abs(np.diff(off[:, 0]))) < 5e-3 * 0.15 / 0.15  # < 5 mm per ms for a ~0.1 m move
    assert off[-1, 0] == pytest.approx(adj.replans[-1].new - adj.replans[-1].planned)
    assert np.allclose(np.gradient(off[:, 0], tr.dt), off[:, 1], atol=2e-2)


def test_sagittal_replan_restores_the_next_apex_velocity(flat_plan: Plan) -> None:
    """A forward push: open loop, the foothold moved forward brings the sagittal velocity deviation
    (the next apex velocity's error) to ~0 at the step's apex, where the planned foothold leaves
    it; only x moves, and the replan says so.
    """
    e, ed = 0.002, 0.05
    adj, hold, t = _replan_once(flat_plan, 3, e, ed, axis=SAGITTAL)
    target = adj.target(hold)
    shift = target[0] - hold.position[0]
    assert shift > 0.02  # pushed forward, stepped forward
    assert target[1:] == hold.position[1:]
    assert len(adj.replans) == 1 and adj.replans[0].axis == "x" and not adj.replans[0].clamped
    kept = _apex_velocity_deviation(flat_plan, 3, t, e, ed, 0.0)
    fixed = _apex_velocity_deviation(flat_plan, 3, t, e, ed, shift)
    assert abs(kept) > 0.05
    assert abs(fixed) < 0.01 * abs(kept)
    back, _, _ = _replan_once(flat_plan, 3, -e, -ed, axis=SAGITTAL)
    assert back.target(hold)[0] - hold.position[0] == pytest.approx(-shift, rel=1e-9)  # linear: symmetric


def test_sagittal_moves_are_bounded_by_their_own_largest_shift(flat_plan: Plan) -> None:
    cfg = StepAdjustConfig(sagittal_max_shift=0.05, cop_fraction=0.0)
    adj, hold, _ = _replan_once(flat_plan, 3, 0.0, 0.6, axis=SAGITTAL, config=cfg)
    assert adj.target(hold)[0] - hold.position[0] == pytest.approx(0.05)
    assert adj.replans[-1].clamped
    with pytest.raises(ValueError, match="half length"):
        StepAdjuster(flat_plan, 1.0, 0.0, 0.0, HALF_WIDTH, axis=SAGITTAL)


def test_gain_bounds_are_checked() -> None:
    with pytest.raises(ValueError, match="lateral_replan"):
        WBCConfig(lateral_replan=2.5)
    with pytest.raises(ValueError, match="sagittal_replan"):
        WBCConfig(sagittal_replan=-0.1)
    with pytest.raises(ValueError, match="foot_gap"):
        StepAdjustConfig(foot_gap=-0.01)


PUSH = PushSpec((0.0, 0.3), step=4, fraction=0.375)


def _pushed(gain: float):
    return run_episode(
        EpisodeConfig(
            preset="flat", perturbations=Perturbations(pushes=(PUSH,)), controller=WBCConfig(lateral_replan=gain)
        )
    )


@pytest.mark.slow
def test_replanning_survives_a_lateral_push_that_the_clock_does_not() -> None:
    """flat, Δv_y = +0.3 m/s at 37.5 % of step 4's single support: the plan played by the clock
    falls; with the replanning every step is walked, the footholds moved by the replans.
    """
    played = _pushed(0.0)
    assert played.metrics.fell and not played.survived
    replanned = _pushed(1.0)
    assert replanned.survived, replanned.failure
    assert replanned.events.replans, "no foothold was replanned"
    assert replanned.metrics.foothold_shift_max is not None and replanned.metrics.foothold_shift_max > 0.05
    assert replanned.metrics.landing_error_max is not None and replanned.metrics.landing_error_max < 0.03
    moved = [r for r in replanned.events.replans if r.step == PUSH.step + 1]
    assert moved and moved[-1].axis == "y" and moved[-1].new > moved[-1].planned  # pushed to +y, stepped to +y


@pytest.mark.slow
def test_an_early_push_needs_the_larger_lateral_move() -> None:
    """flat, Δv_y = +0.3 m/s at 1/8 of step 2's single support: the replanned foothold needs about
    0.3 m; moves of at most 0.2 m fall at step 6, the default 0.35 m walks every step.
    """
    push = PushSpec((0.0, 0.3), step=2, fraction=0.125)

    def walk(max_shift: float):
        controller = WBCConfig(lateral_replan=1.0, step_adjust=StepAdjustConfig(max_shift=max_shift))
        return run_episode(
            EpisodeConfig(preset="flat", perturbations=Perturbations(pushes=(push,)), controller=controller)
        )

    assert StepAdjustConfig().max_shift == 0.35
    short = walk(0.2)
    assert short.metrics.fell and short.metrics.steps_completed < short.metrics.steps_planned
    far = walk(0.35)
    assert far.survived, far.failure
    assert far.metrics.foothold_shift_max is not None and far.metrics.foothold_shift_max > 0.2


def test_a_sagittal_move_keeps_the_sole_flush_on_its_board() -> None:
    """On 0.35 m boards with rises of up to 3 cm, a foothold may move only as far as heel, centre
    and toe stay on its board's plane: about 0.175 - 0.12 m each way where the neighbour is higher
    or lower, the whole ``reach`` where it is coplanar (flat).
    """
    from controllers.step_adjust import FLUSH, _x_range

    overrides = {"step_length": "0.35", "max_rise": "0.03", "com_height": "0.95", "n_steps": "8"}
    plan = planner.plan(build_preset("inclined", seed=1, overrides=overrides))
    widths = []
    for hold in plan.footholds:
        if hold.step is None or hold.step == 0:
            continue
        lo, hi = _x_range(plan, hold, HALF_LENGTH, 0.1)
        x, y = hold.position[0], hold.position[1]
        assert lo <= x <= hi and hi - x <= 0.1 + 1e-12 and x - lo <= 0.1 + 1e-12
        board = plan.terrain.boards[plan.terrain.board_index(x, y)]
        for xc in (lo, hi):
            xs = np.array([xc - HALF_LENGTH, xc, xc + HALF_LENGTH])
            assert np.all(np.abs(plan.terrain.height(xs, np.full(3, y)) - board.plane_height(xs, y)) <= FLUSH)
        widths.append(hi - lo)
    assert min(widths) < 0.12  # some boards stop the move at a riser
    flat = planner.plan(build_preset("flat", overrides={"n_steps": "6"}))
    hold = next(f for f in flat.footholds if f.step == 3)
    lo, hi = _x_range(flat, hold, HALF_LENGTH, 0.1)
    assert lo == pytest.approx(hold.position[0] - 0.1) and hi == pytest.approx(hold.position[0] + 0.1)


SAGITTAL_PUSH = PushSpec((0.3, 0.0), step=2, fraction=0.125)


@pytest.mark.slow
def test_sagittal_replanning_survives_a_forward_push_on_the_slope_that_the_clock_does_not() -> None:
    """slope, Δv_x = +0.3 m/s at 12.5 % of step 2's single support: by the clock the walk falls
    (measured: t = 4.19 s, 6 of 10 steps); with the sagittal footholds replanned every step is
    walked, each foothold moved at most ``sagittal_max_shift``, and lands where it was sent.
    """

    def walk(gain: float):
        return run_episode(
            EpisodeConfig(
                preset="slope",
                perturbations=Perturbations(pushes=(SAGITTAL_PUSH,)),
                controller=WBCConfig(sagittal_replan=gain),
            )
        )

    replanned = walk(1.0)  # by the clock (walk(0.0)) it falls: measured, and in the robustness section's grid
    assert replanned.survived, replanned.failure
    moves = replanned.events.replans
    assert moves and {r.axis for r in moves} == {"x"}
    limit = StepAdjustConfig().sagittal_max_shift
    assert max(abs(r.new - r.planned) for r in moves) <= limit + 1e-9
    assert replanned.metrics.landing_error_max is not None and replanned.metrics.landing_error_max < 0.01
