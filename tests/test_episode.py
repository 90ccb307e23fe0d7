"""One typed episode (experiments.episode) and its dm_env face (experiments.env)."""

from __future__ import annotations

import dataclasses
import unittest
from pathlib import Path

import numpy as np
import pytest
from dm_env import test_utils

from experiments.config import EpisodeConfig
from experiments.env import OBSERVATION_NAMES, BuiltinPolicy, walk_env
from experiments.episode import EpisodeLog, EpisodeResult, run_episode
from experiments.failure import FailureKind
from experiments.metrics import METRIC_KEYS, Metrics

SHORT = EpisodeConfig(preset="flat", overrides={"n_steps": "3"})


@pytest.fixture(scope="module")
def short_episode() -> EpisodeResult:
    return run_episode(SHORT)


def test_the_typed_metrics_hold_exactly_the_fixed_names() -> None:
    assert tuple(f.name for f in dataclasses.fields(Metrics)) == METRIC_KEYS


def test_an_episode_is_a_typed_result_with_its_log(short_episode: EpisodeResult, tmp_path: Path) -> None:
    r = short_episode
    assert r.survived and r.failure is None and r.interrupted is None
    assert isinstance(r.metrics, Metrics) and r.metrics.steps_completed == r.metrics.steps_planned == 3
    assert r.metrics.com_error_rms is not None and r.metrics.com_error_rms < 0.03
    assert r.log is not None and len(r.log) == r.log.arrays["t"].shape[0] > 3000
    r.log.save(tmp_path / "log.npz")
    back = EpisodeLog.load(tmp_path / "log.npz")
    assert back.arrays.keys() == r.log.arrays.keys()
    for k, v in r.log.arrays.items():
        assert np.array_equal(back.arrays[k], v, equal_nan=True), k
    assert Metrics.from_dict(r.metrics.to_dict()) == r.metrics


def test_a_spec_that_cannot_be_planned_is_a_planner_failure_not_an_exception() -> None:
    # a 5 m/s apex between 0.45 m/s ones: the phase curves of steps 2 and 3 never meet
    config = EpisodeConfig(preset="flat", overrides={"n_steps": "4", "steps[2].apex_velocity": "5"})
    r = run_episode(config)
    assert r.failure is not None and r.failure.kind is FailureKind.PLANNER, r.failure
    assert not r.survived and r.log is None and r.plan is None and r.partial_plan is not None


def test_the_dm_env_face_with_the_builtin_policy_is_the_episode_bitwise(short_episode: EpisodeResult) -> None:
    env = walk_env(SHORT)
    policy = BuiltinPolicy(env)
    assert short_episode.log is not None
    for _ in range(2):  # a reset episode, with the same policy, is the first one again
        timestep = env.reset()
        assert set(timestep.observation) == set(OBSERVATION_NAMES)
        rewards = []
        while not timestep.last():
            timestep = env.step(policy(timestep))
            rewards.append(timestep.reward)
        assert timestep.discount == 1.0  # the time limit, not a fall
        m = env.walk_task.metrics()
        assert m.steps_completed == 3 and m.fell is False
        assert np.array_equal(env.episode.log.view()["com_sim"], short_episode.log.arrays["com_sim"])
        assert m.com_error_rms == short_episode.metrics.com_error_rms
        assert min(rewards) > np.exp(-1.0)  # the CoM error stays below 30 mm throughout


def test_the_dm_env_face_ends_a_fall_with_discount_zero() -> None:
    env = walk_env(SHORT)
    timestep = env.reset()
    zero = np.zeros(env.action_spec().shape)
    while not timestep.last():
        timestep = env.step(zero)  # no torques: the robot collapses
    assert timestep.discount == 0.0
    assert env.walk_task.failure is not None and env.walk_task.failure.kind is FailureKind.FELL
    assert env.walk_task.metrics().fell is True


class WalkEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own conformance tests (random torques within the action spec)."""

    def make_object_under_test(self):  # type: ignore[no-untyped-def]
        return walk_env(EpisodeConfig(preset="flat", overrides={"n_steps": "2"}))


def test_asking_for_the_observation_spec_does_not_move_the_sensor_noise() -> None:
    from experiments.perturbations import Perturbations

    config = EpisodeConfig(preset="flat", overrides={"n_steps": "2"}, perturbations=Perturbations(sensor_noise=0.001))
    logs = []
    for ask in (False, True):
        env = walk_env(config)
        policy = BuiltinPolicy(env)
        timestep = env.reset()
        for i in range(300):
            if ask and i % 50 == 0:
                env.observation_spec()
                timestep.observation  # noqa: B018 (read again)
            timestep = env.step(policy(timestep))
        logs.append(env.episode.log.view()["com_sim"].copy())
    assert np.array_equal(logs[0], logs[1])
