"""controllers.clock: the plan's time re-timed from the measured sagittal CoM."""

import mujoco
import numpy as np
import pytest
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

from controllers.clock import ClockConfig, PlanClock
from controllers.wbc import WBCConfig, WholeBodyController

DT = 0.001


def _plan_x(plan, tau: float) -> float:
    tr = plan.trajectory
    return float(np.interp(tau, tr.t, tr.com[:, 0]))


def _plan_xd(plan, tau: float) -> float:
    tr = plan.trajectory
    return float(np.interp(tau, tr.t, tr.com_velocity[:, 0]))


def test_a_com_on_the_plan_keeps_the_clock_at_simulation_time() -> None:
    plan = walkable_plan()
    clock = PlanClock(plan, 5.0)
    for i in range(1500):
        t = i * DT
        tau = clock.update(t, _plan_x(plan, t), _plan_xd(plan, t))
    assert tau == pytest.approx(t, abs=2e-3)
    assert clock.rate == pytest.approx(1.0, abs=0.05)


def test_a_com_held_behind_the_plan_slows_the_clock_until_the_reference_waits_for_it() -> None:
    """The CoM stops at x_stop: τ converges to where the plan is at x_stop (time constant 1/k,
    no steady lag); a CoM far ahead runs the clock at most at the largest rate.
    """
    plan = walkable_plan()
    tr = plan.trajectory
    t_stop = 2.0
    x_stop = _plan_x(plan, t_stop)
    cfg = ClockConfig(rate_min=0.0 + 1e-6, rate_max=2.0)
    clock = PlanClock(plan, 5.0, cfg)
    for i in range(3500):
        t = i * DT
        clock.update(t, _plan_x(plan, min(t, t_stop)), _plan_xd(plan, t) if t < t_stop else 0.0)
    assert _plan_x(plan, clock.tau) == pytest.approx(x_stop, abs=2e-3)
    assert clock.lag() < -1.4  # the plan waited
    fast = PlanClock(plan, 5.0, ClockConfig(rate_max=1.5))
    for i in range(500):
        fast.update(i * DT, float(tr.com[-1, 0]), 0.0)  # far ahead
    assert fast.rate == pytest.approx(1.5)
    assert fast.tau == pytest.approx(1.5 * 499 * DT, rel=1e-9)


def test_the_clock_never_runs_past_the_plan_and_rejects_bad_settings() -> None:
    plan = walkable_plan()
    clock = PlanClock(plan, 5.0)
    end = float(plan.trajectory.t[-1])
    for i in range(int((end + 1.0) / DT)):
        clock.update(i * DT, float(plan.trajectory.com[-1, 0]) + 1.0, 1.0)
    assert clock.tau == pytest.approx(end)
    with pytest.raises(ValueError, match="rate_min"):
        ClockConfig(rate_min=1.5)
    with pytest.raises(ValueError, match="retime"):
        WBCConfig(retime=-1.0)


def test_without_retime_the_controller_reads_the_plan_at_simulation_time() -> None:
    """retime 0 has no clock and no plan_time; retime k > 0 reports the plan time it used."""
    model = flat_model()
    plan, jt = walkable_plan(), walkable_trajectory()
    for retime, expect_clock in ((0.0, False), (5.0, True)):
        data = mujoco.MjData(model)
        data.qpos[:] = jt.q[0]
        mujoco.mj_forward(model, data)
        wbc = WholeBodyController(model, plan, jt, WBCConfig(retime=retime))
        for _ in range(30):
            r = wbc.compute(data)
            data.ctrl[:] = r.torque
            mujoco.mj_step(model, data)
        assert (wbc.clock is not None) is expect_clock
        assert (r.plan_time is not None) is expect_clock
        assert r.time == pytest.approx(29 * model.opt.timestep)


def test_retime_and_sagittal_replanning_are_exclusive() -> None:
    with pytest.raises(ValueError, match="retime and sagittal_replan"):
        WBCConfig(retime=2.0, sagittal_replan=1.0)


@pytest.mark.slow
def test_a_backward_push_the_clock_cannot_ride_out_is_walked_re_timed() -> None:
    """slope, Δv_x = -0.3 m/s at 5/8 of step 2's single support: by the simulation clock the CoM
    falls behind a reference that does not wait and the walk falls (measured: t = 4.68 s, 7 of 10
    steps; published in the robustness section, so not walked again here); with the clock re-timed
    (k = 2 1/s) every step is walked, the plan waiting for the CoM (a clock kept at rate 1 fails this).
    """
    from experiments.config import EpisodeConfig
    from experiments.episode import run_episode
    from experiments.perturbations import Perturbations, PushSpec

    push = Perturbations(pushes=(PushSpec((-0.3, 0.0), step=2, fraction=0.625),))

    def walk(retime: float):
        return run_episode(EpisodeConfig(preset="slope", perturbations=push, controller=WBCConfig(retime=retime)))

    retimed = walk(2.0)  # by the clock (walk(0.0)) it falls: the robustness section's same trial
    assert retimed.survived, retimed.failure
    assert retimed.log is not None
    lag = retimed.log.arrays["plan_time"] - retimed.log.arrays["t"]
    assert lag.min() < -0.1  # the plan waited for the pushed-back CoM
    assert retimed.metrics.com_error_rms is not None and retimed.metrics.com_error_rms < 0.03
