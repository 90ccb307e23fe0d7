"""The guarded simulator: divergence is never silent, bad controls never reach MuJoCo, and runs
are bitwise reproducible.
"""

import mujoco
import numpy as np
import pytest

import planner
from planner.presets import build_preset
from sim.errors import ControlError, SimulationDiverged
from sim.hold import JointHold
from sim.scene import STATE, build_scene
from sim.simulator import Simulator


@pytest.fixture(scope="module")
def plan():
    return planner.plan(build_preset("inclined"))


@pytest.fixture
def scene(plan):
    return build_scene(plan)


def test_auto_reset_is_disabled(scene):
    Simulator(scene)
    assert scene.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_AUTORESET


def test_an_injected_nan_raises_with_the_time_the_warning_and_the_last_good_state(scene):
    sim = Simulator(scene)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    for _ in range(20):
        sim.step(hold(scene.data))
    good = np.zeros(mujoco.mj_stateSize(scene.model, STATE))
    mujoco.mj_getState(scene.model, scene.data, good, STATE)
    ctrl = hold(scene.data)
    scene.data.qpos[scene.robot.actuators.qpos[3]] = np.nan
    with pytest.raises(SimulationDiverged, match="mjWARN_BADQPOS") as info:
        sim.step(ctrl)
    err = info.value
    assert err.kind == "mjWARN_BADQPOS"
    assert err.time == pytest.approx(0.020, abs=1e-9)
    assert np.array_equal(err.last_good_state, good)
    assert err.ctrl.shape == (scene.model.nu,)
    # not silently reset to qpos0: the NaN is still there
    assert np.isnan(scene.data.qpos).any()


def test_a_huge_velocity_raises_bad_qvel(scene):
    sim = Simulator(scene)
    scene.data.qvel[0] = 1e11  # above mjMAXVAL
    with pytest.raises(SimulationDiverged, match="mjWARN_BADQVEL"):
        sim.step()


def test_the_last_good_state_replays_to_the_same_point(scene):
    sim = Simulator(scene)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    sim.step(hold(scene.data), n=10)
    snapshot = sim.last_good_state
    ctrl = hold(scene.data)
    sim.step(ctrl, n=5)
    after = scene.data.qpos.copy()
    mujoco.mj_setState(scene.model, scene.data, snapshot, STATE)
    sim.step(ctrl, n=5)
    assert np.array_equal(scene.data.qpos, after)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_ctrl_is_refused_before_stepping(scene, bad):
    sim = Simulator(scene)
    ctrl = np.zeros(scene.model.nu)
    ctrl[4] = bad
    before = scene.data.qpos.copy()
    with pytest.raises(ControlError, match=scene.robot.actuators.names[4]):
        sim.step(ctrl)
    assert scene.data.time == 0.0
    assert np.array_equal(scene.data.qpos, before)
    assert np.all(np.isfinite(scene.data.ctrl))


def test_non_finite_ctrl_written_into_data_is_refused_too(scene):
    sim = Simulator(scene)
    scene.data.ctrl[0] = np.nan
    with pytest.raises(ControlError, match="left_hip_yaw"):
        sim.step()
    assert scene.data.time == 0.0


def test_a_wrongly_shaped_ctrl_is_refused(scene):
    with pytest.raises(ControlError, match=r"\(12,\)"):
        Simulator(scene).step(np.zeros(11))


def _trajectory(plan, seed, steps=400):
    scene = build_scene(plan)
    sim = Simulator(scene)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    rng = np.random.default_rng(seed)
    qpos = []
    for _ in range(steps):
        sim.step(hold(scene.data) + rng.normal(0.0, 5.0, scene.model.nu))
        qpos.append(scene.data.qpos.copy())
    return np.array(qpos)


def test_the_same_inputs_give_a_bitwise_identical_trajectory(plan):
    a, b = _trajectory(plan, seed=7), _trajectory(plan, seed=7)
    assert np.array_equal(a, b)
    c = _trajectory(plan, seed=8)
    assert not np.array_equal(a, c)  # and the test can tell trajectories apart


def test_reset_restores_the_initial_state_and_the_guard(scene):
    sim = Simulator(scene)
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    sim.step(hold(scene.data), n=30)
    sim.reset()
    assert scene.data.time == 0.0
    assert np.array_equal(sim.last_good_state, scene.initial_state)
