"""The whole-body QP's soft friction pyramid (controllers.wbc.WBCConfig.friction_hard): opt-in,
exact where it does not bind, and what lets the 10 deg slope be walked at mu 0.7."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from _controllers_common import flat_model, walkable_plan, walkable_trajectory

from controllers.contacts import CORNERS
from controllers.wbc import WBCConfig, WholeBodyController
from experiments.config import EpisodeConfig
from experiments.episode import run_episode


def _start(config: WBCConfig | None = None) -> tuple[WholeBodyController, mujoco.MjData]:
    model = flat_model()
    data = mujoco.MjData(model)
    data.qpos[:] = walkable_trajectory().q[0]
    mujoco.mj_forward(model, data)
    return WholeBodyController(model, walkable_plan(), walkable_trajectory(), config), data


def test_the_soft_pyramid_adds_a_slack_per_corner_and_costs_nothing_where_it_does_not_bind() -> None:
    hard, data = _start()
    soft, _ = _start(WBCConfig(friction_hard=0.95))
    assert (soft.n, soft.m) == (hard.n + 2 * CORNERS, hard.m + 4 * CORNERS)
    a, b = hard.compute(data), soft.compute(data)
    assert a.qp.success and b.qp.success
    assert b.friction_slack == pytest.approx(0.0, abs=1e-3)  # standing: far inside 0.7 mu
    for s in a.forces:
        assert np.allclose(a.forces[s], b.forces[s], atol=0.5)  # N, the same solve within OSQP's tolerance
    assert a.friction_slack == 0.0


@pytest.mark.slow
def test_the_slope_at_mu_0_7_falls_with_the_hard_pyramid_and_walks_with_the_soft_one() -> None:
    base = EpisodeConfig(preset="slope", overrides={"friction": "0.7"})
    hard = run_episode(base)
    assert hard.metrics.fell is True and hard.metrics.qp_friction_slack_max == 0.0
    soft = run_episode(
        EpisodeConfig(preset="slope", overrides={"friction": "0.7"}, controller=WBCConfig(friction_hard=0.95))
    )
    m = soft.metrics
    assert soft.survived and m.steps_completed == 10 and m.slip_events == 0, soft.failure
    assert m.qp_friction_slack_max is not None and m.qp_friction_slack_max > 1.0  # it used the margin
    assert m.com_error_rms is not None and m.com_error_rms < 0.03
