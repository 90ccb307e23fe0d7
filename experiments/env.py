"""An episode as a ``dm_env.Environment`` (through ``dm_control.rl.control.Environment``): the same
scene, terrain, plan and perturbations as :func:`experiments.episode.run_episode`, for any
controller that gives joint torques.

    env = walk_env(EpisodeConfig(preset="flat", overrides={"n_steps": "4"}))
    policy = BuiltinPolicy(env)              # the harness's own IK + whole-body QP
    timestep = env.reset()
    while not timestep.last():
        timestep = env.step(policy(timestep))
    print(env.task.metrics().com_error_rms)

* **Physics**: a ``dm_control.mujoco.Physics`` wrapping the episode's plant (the perturbed model
  when there is a model error) with its own ``MjData``; MuJoCo's auto-reset is disabled
  (:class:`sim.simulator.Simulator`) and dm_control raises ``PhysicsError`` on any MuJoCo warning
  (divergence, dropped contacts). One environment step is one physics step (1 kHz).
* **Action**: (nu,) joint torques in actuator order [N m], bounded by the nominal model's
  ``ctrlrange`` (what a controller believes; with ``torque_scale`` the plant clips lower). Pushes
  and the delay line act on it as in :class:`experiments.episode.Episode`.
* **Observations** (the state as the controller reads it: with the episode's sensor noise):
  ``time`` (1,) s; ``base_position`` (3,) m; ``base_quaternion`` (4,) (w, x, y, z);
  ``base_linear_velocity`` (3,) m/s, world frame; ``base_angular_velocity`` (3,) rad/s, base
  frame (MuJoCo's free-joint convention); ``joint_position`` (nj,) rad; ``joint_velocity`` (nj,)
  rad/s; and the plan at this time: ``com_reference``, ``com_velocity_reference`` (3,) m, m/s;
  ``foot_reference`` (2, 3) m (left, right sole sites); ``planned_contact`` (2,) 1.0 where the foot
  is planned in contact.
* **Reward**: exp(-(e / ``REWARD_SCALE``)^2) with e the distance of the simulated CoM from the
  plan's (1 on the plan, 0.37 at 30 mm, the stability tests' rms target).
* **Termination**: a fall (:func:`experiments.episode.fall`) ends the episode with discount 0;
  the plan's end plus the tail ends it with discount 1 (the time limit).
* **Metrics**: :meth:`WalkTask.metrics` gives the same fixed metrics as ``run_episode`` (QP
  statistics are NaN for a controller other than the built-in one). The observations, the reward
  and the CoM error stay the planner's plan: with ``controller.dynamic_filter`` the built-in
  policy tracks the CoM the filter corrected (:mod:`controllers.dynamic_filter`, at most a few
  cm away), against which ``run_episode`` measures its CoM error instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import mujoco
import numpy as np
from dm_control.mujoco import Physics
from dm_control.mujoco.wrapper import MjData as DmMjData
from dm_control.rl import control
from dm_env import TimeStep, specs

from controllers.wbc import WholeBodyController
from experiments.config import EpisodeConfig
from experiments.episode import Episode, controller_on, prepare, tracked
from experiments.errors import ExperimentError
from experiments.failure import Failure
from experiments.metrics import Metrics
from planner.side import Side

REWARD_SCALE = 0.03  # m of CoM error at which the reward is 1/e
FREE_QPOS = 7
FREE_DOFS = 6
OBSERVATION_NAMES = (
    "time",
    "base_position",
    "base_quaternion",
    "base_linear_velocity",
    "base_angular_velocity",
    "joint_position",
    "joint_velocity",
    "com_reference",
    "com_velocity_reference",
    "foot_reference",
    "planned_contact",
)


class WalkTask(control.Task):
    """The task of a planned episode (module docstring)."""

    def __init__(self, episode: Episode):
        super().__init__()
        self.episode = episode
        self.failure: Failure | None = None
        model = episode.nominal.model
        self._low = np.array(model.actuator_ctrlrange[:, 0])
        self._high = np.array(model.actuator_ctrlrange[:, 1])
        tr = episode.plan.trajectory
        assert tr is not None
        self._trajectory = tr
        self._cache: tuple[tuple[int, int], dict[str, np.ndarray]] | None = None

    def initialize_episode(self, physics: Physics) -> None:
        """Back to the episode's start state (the same every reset)."""
        del physics
        self.episode.reset()
        self.failure = None

    def before_step(self, action: np.ndarray, physics: Physics) -> None:
        """The torques, through the delay line, and any push."""
        del physics
        self.episode.apply(np.asarray(action, dtype=float))

    def after_step(self, physics: Physics) -> None:
        """Measure, log, detect events and falls."""
        del physics
        self.episode.record()
        self.failure = self.failure or self.episode.fallen()

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """(nu,) joint torques within the nominal ``ctrlrange``."""
        del physics
        return specs.BoundedArray(self._low.shape, np.float64, self._low, self._high, name="joint_torque")

    def get_observation(self, physics: Physics) -> dict[str, np.ndarray]:
        """The named observations (module docstring), read once per physics step (the sensor
        noise is drawn once a tick, however often the observation is asked for).
        """
        del physics
        key = (id(self.episode.log), self.episode.ticks)
        if self._cache is None or self._cache[0] != key:
            self._cache = (key, self._observe())
        return {k: v.copy() for k, v in self._cache[1].items()}

    def _observe(self) -> dict[str, np.ndarray]:
        d = self.episode.observed()
        tr = self._trajectory
        k = min(max(round(float(d.time) / tr.dt), 0), len(tr.t) - 1)
        return {
            "time": np.array([d.time]),
            "base_position": np.array(d.qpos[:3]),
            "base_quaternion": np.array(d.qpos[3:FREE_QPOS]),
            "base_linear_velocity": np.array(d.qvel[:3]),
            "base_angular_velocity": np.array(d.qvel[3:FREE_DOFS]),
            "joint_position": np.array(d.qpos[FREE_QPOS:]),
            "joint_velocity": np.array(d.qvel[FREE_DOFS:]),
            "com_reference": np.array(tr.com[k]),
            "com_velocity_reference": np.array(tr.com_velocity[k]),
            "foot_reference": np.array([tr.feet[s].position[k] for s in (Side.LEFT, Side.RIGHT)]),
            "planned_contact": np.array([float(tr.feet[s].contact[k]) for s in (Side.LEFT, Side.RIGHT)]),
        }

    def get_reward(self, physics: Physics) -> float:
        """exp(-(CoM error / REWARD_SCALE)^2)."""
        del physics
        log = self.episode.log
        if log.n == 0:
            return 1.0
        e = float(np.linalg.norm(log.arrays["com_sim"][log.n - 1] - log.arrays["com_plan"][log.n - 1]))
        return math.exp(-((e / REWARD_SCALE) ** 2))

    def get_termination(self, physics: Physics) -> float | None:
        """0 on a fall, else ``None`` (the time limit ends the episode)."""
        del physics
        return 0.0 if self.failure is not None else None

    def metrics(self) -> Metrics:
        """The fixed metrics of the episode so far."""
        return self.episode.metrics(self.failure)


class WalkEnvironment(control.Environment):
    """``control.Environment`` with its :class:`WalkTask` at hand."""

    @property
    def episode(self) -> Episode:
        """The episode being stepped."""
        return self.task.episode

    @property
    def walk_task(self) -> WalkTask:
        """The task (typed)."""
        task: WalkTask = self.task
        return task


def walk_env(config: EpisodeConfig) -> WalkEnvironment:
    """The dm_env environment of an episode (module docstring).

    Raises:
        The errors of :func:`experiments.episode.prepare` (bad input), and
        ``ExperimentError`` when the spec cannot be planned.
    """
    prepared = prepare(config)
    if prepared.plan is None:
        raise ExperimentError(f"the episode cannot be planned: {prepared.plan_error}")
    episode = Episode(prepared)
    physics = Physics(DmMjData(episode.data))
    task = WalkTask(episode)
    time_limit = episode.n_ticks * episode.dt
    return WalkEnvironment(physics, task, time_limit=time_limit, n_sub_steps=1, legacy_step=False)


class BuiltinPolicy:
    """The harness's IK + whole-body QP as a policy of :func:`walk_env`: it reads only the
    observations (the state is rebuilt from them on the nominal model). The IK runs once; a new
    episode (a ``FIRST`` time step after the first) starts a fresh controller on it.

    Raises:
        controllers.errors.UnreachablePlan: the IK cannot follow the plan.
    """

    def __init__(self, env: WalkEnvironment):
        self.env = env
        self._tracking = tracked(env.episode)
        self.controller: WholeBodyController = controller_on(env.episode, self._tracking)
        self._fresh = True
        self._model = env.episode.nominal.model
        self._data = mujoco.MjData(self._model)

    def __call__(self, timestep: TimeStep) -> np.ndarray:
        """The torques for this observation (the stand torques once the controller has failed)."""
        if timestep.first() and not self._fresh:
            self.controller = controller_on(self.env.episode, self._tracking)
        self._fresh = False
        obs: Mapping[str, np.ndarray] = timestep.observation
        d = self._data
        d.time = float(obs["time"][0])
        d.qpos[:3] = obs["base_position"]
        d.qpos[3:FREE_QPOS] = obs["base_quaternion"]
        d.qpos[FREE_QPOS:] = obs["joint_position"]
        d.qvel[:3] = obs["base_linear_velocity"]
        d.qvel[3:FREE_DOFS] = obs["base_angular_velocity"]
        d.qvel[FREE_DOFS:] = obs["joint_velocity"]
        tick = self.controller.compute(d)
        return np.array(tick.torque)
