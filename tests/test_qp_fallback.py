"""controllers.qp_fallback: a failed OSQP tick solved again, exactly or with the stance rows relaxed."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

from controllers.policy import MODE_HOLD, MODE_OK
from controllers.qp_backend import QPSettings, QPSolution, SparseQP
from controllers.qp_fallback import STAGE_EXACT, STAGE_NONE, STAGE_RELAXED, FallbackConfig, QPFallback
from controllers.wbc import WBCConfig, WholeBodyController
from experiments.config import EpisodeConfig
from experiments.episode import run_episode
from experiments.failure import FailureKind
from planner.side import Side

FORCE_TOL = 2.0  # N: OSQP at eps 1e-4 against DAQP's exact forces


def test_the_exact_stage_solves_a_feasible_problem_to_its_kkt_point() -> None:
    rng = np.random.default_rng(3)
    m = rng.normal(size=(5, 5))
    p = m @ m.T + np.eye(5)
    q = rng.normal(size=5)
    a = rng.normal(size=(2, 5))
    b = rng.normal(size=2)
    # equality-constrained minimum from the KKT system
    kkt = np.block([[p, a.T], [a, np.zeros((2, 2))]])
    x_kkt = np.linalg.solve(kkt, np.concatenate([-q, b]))[:5]
    a_all = np.vstack([a, np.eye(5)])
    lower = np.concatenate([b, np.full(5, -np.inf)])
    upper = np.concatenate([b, np.full(5, np.inf)])
    result = QPFallback().solve(np.triu(p), q, a_all, lower, upper, np.zeros(7, dtype=bool))
    assert result.success and result.stage == STAGE_EXACT and result.slack == 0.0
    assert result.x is not None
    np.testing.assert_allclose(result.x, x_kkt, atol=1e-9)


def test_an_infeasible_problem_relaxes_only_the_relaxable_rows_and_reports_the_slack() -> None:
    # x0 = 1 (relaxable) against the hard bound x0 <= 0.25; x1 = 2 (relaxable, and compatible)
    p = np.diag([1e-2, 1e-2])
    q = np.zeros(2)
    a = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    lower = np.array([1.0, 2.0, -np.inf])
    upper = np.array([1.0, 2.0, 0.25])
    relaxable = np.array([True, True, False])
    result = QPFallback(FallbackConfig(slack_weight=1e6)).solve(p, q, a, lower, upper, relaxable)
    assert result.success and result.stage == STAGE_RELAXED and result.x is not None
    assert result.x[0] <= 0.25 + 1e-9  # the hard row holds
    np.testing.assert_allclose(result.x[1], 2.0, atol=1e-6)  # the satisfiable relaxed row is met
    assert result.slack == pytest.approx(0.75, abs=1e-3)
    # a hard conflict no relaxable row can resolve fails, and hands nothing back
    hard = QPFallback().solve(p, q, a, lower, upper, np.zeros(3, dtype=bool))
    assert not hard.success and hard.x is None and hard.stage == STAGE_NONE
    assert "infeasible" in hard.status


class _FailingSolver(SparseQP):
    """OSQP that reports ``maximum iterations reached`` from solve number ``start`` on."""

    def __init__(self, wbc: WholeBodyController, start: int):
        super().__init__(wbc.p_mask, wbc.a_mask, QPSettings())
        self.calls, self.start = 0, start
        self.last: QPSolution | None = None

    def solve(self, *args: np.ndarray) -> QPSolution:
        self.calls += 1
        sol = super().solve(*args)
        self.last = sol
        if self.calls >= self.start:
            return replace(sol, status="maximum iterations reached", status_val=2, success=False, x=None, y=None)
        return sol


def test_a_failed_tick_takes_the_exact_solution_instead_of_holding() -> None:
    model = flat_model()
    plan, jt = walkable_plan(), walkable_trajectory()
    data = {k: mujoco.MjData(model) for k in ("held", "fallback")}
    ctl = {
        "held": WholeBodyController(model, plan, jt, WBCConfig(qp_fallback=0)),
        "fallback": WholeBodyController(model, plan, jt, WBCConfig(qp_fallback=1)),
    }
    solvers = {}
    for k, wbc in ctl.items():
        solvers[k] = wbc.qp = _FailingSolver(wbc, start=10)
        data[k].qpos[:] = jt.q[0]
        mujoco.mj_forward(model, data[k])
    for tick in range(12):
        out = {}
        for k, wbc in ctl.items():
            out[k] = wbc.compute(data[k])
            data[k].ctrl[:] = out[k].torque
            mujoco.mj_step(model, data[k])
        if tick < 9:
            np.testing.assert_array_equal(out["held"].torque, out["fallback"].torque)  # bitwise until a failure
            assert out["fallback"].qp.fallback == STAGE_NONE
    r, osqp_sol = out["fallback"], solvers["fallback"].last
    assert out["held"].mode == MODE_HOLD and not out["held"].qp.success
    assert r.mode == MODE_OK and r.qp.success and r.qp.fallback == STAGE_EXACT and r.qp.stance_slack == 0.0
    assert r.qp.status == "exact fallback (maximum iterations reached)"  # OSQP's own verdict stays in the record
    # DAQP's forces agree with what OSQP (really solved underneath) found for the same tick
    assert osqp_sol is not None and osqp_sol.x is not None
    fb = ctl["fallback"]
    for i, side in enumerate(Side):
        osqp_force = (fb._cur_corner_map[i] @ osqp_sol.x[fb._c_w[i]]).reshape(4, 3) @ fb._r_force[i].T
        np.testing.assert_allclose(r.corner_forces[side], osqp_force, atol=FORCE_TOL)


@pytest.mark.slow
def test_slope_at_mu_half_ends_in_a_fall_not_a_controller_failure_with_the_fallback() -> None:
    """Measured: held, the QP fails at t = 1.976 s (primal infeasible after max-iteration ticks);
    with the fallback every tick applies a solution, 12 of them relaxed, and the walk ends only
    when physics does (the torso at 45 deg at t = 2.033 s).
    """
    base = EpisodeConfig(preset="slope", overrides={"friction": "0.5"}, controller=WBCConfig(qp_fallback=0))
    held = run_episode(base)
    assert held.failure is not None and held.failure.kind is FailureKind.CONTROLLER
    assert held.metrics.qp_fallback_ticks == 0
    fallback = run_episode(replace(base, controller=WBCConfig(qp_fallback=1)))
    m = fallback.metrics
    assert m.qp_failures == 0
    assert m.qp_fallback_ticks is not None and m.qp_fallback_ticks > 0
    assert m.qp_relaxed_ticks is not None and m.qp_relaxed_ticks > 0
    assert m.qp_stance_slack_max is not None and m.qp_stance_slack_max > 0
    assert fallback.failure is None or fallback.failure.kind is not FailureKind.CONTROLLER
    # the log carries the stage and the slack per tick, and the metrics are what it says
    assert fallback.log is not None
    log = fallback.log.arrays
    assert int(np.count_nonzero(log["qp_fallback"])) == m.qp_fallback_ticks
    assert int(np.count_nonzero(log["qp_fallback"] == 2)) == m.qp_relaxed_ticks
    assert float(np.nanmax(log["qp_stance_slack"])) == m.qp_stance_slack_max


def test_the_logged_stage_numbers_are_the_fallback_stages() -> None:
    from experiments.metrics import LOG_STAGE_RELAXED
    from experiments.walklog import FALLBACK_STAGES

    assert FALLBACK_STAGES.index(STAGE_RELAXED) == LOG_STAGE_RELAXED
    assert FALLBACK_STAGES.index(STAGE_NONE) == 0


def test_the_fallback_is_given_the_problem_osqp_solves_with_the_soft_friction_pyramid() -> None:
    """P and A reach the fallback as OSQP reads them (their structural masks, nothing else): with
    the soft pyramid's slack columns, one cost per slack (a diagonal), not a coupled block; and on
    that tick DAQP's forces are OSQP's to its tolerances.
    """
    model = flat_model()
    plan, jt = walkable_plan(), walkable_trajectory()
    data = mujoco.MjData(model)
    data.qpos[:] = jt.q[0]
    mujoco.mj_forward(model, data)
    wbc = WholeBodyController(model, plan, jt, WBCConfig(friction_hard=0.85, qp_fallback=1))
    solver = wbc.qp = _FailingSolver(wbc, start=40)
    assert wbc._fallback is not None
    seen = []
    real = wbc._fallback.solve

    def spy(p, q, a, lower, upper, relaxable):
        seen.append((p.copy(), a.copy()))
        return real(p, q, a, lower, upper, relaxable)

    wbc._fallback.solve = spy  # type: ignore[method-assign]
    for _ in range(40):
        r = wbc.compute(data)
        data.ctrl[:] = r.torque
        mujoco.mj_step(model, data)
    assert r.qp.fallback == STAGE_EXACT and len(seen) == 1
    p, a = seen[0]
    assert not np.any(p[~wbc.p_mask]) and not np.any(a[~wbc.a_mask])
    for c in wbc._c_s:
        block = p[c, c]
        assert np.count_nonzero(block) == block.shape[0]  # the diagonal only
    np.testing.assert_array_equal(p[wbc.p_mask], wbc._P[wbc.p_mask])
    osqp_sol = solver.last
    assert osqp_sol is not None and osqp_sol.x is not None
    for i, side in enumerate(Side):
        osqp_force = (wbc._cur_corner_map[i] @ osqp_sol.x[wbc._c_w[i]]).reshape(4, 3) @ wbc._r_force[i].T
        np.testing.assert_allclose(r.corner_forces[side], osqp_force, atol=FORCE_TOL)
