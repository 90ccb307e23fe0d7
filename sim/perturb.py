"""Disturbances of the simulated robot that its controller does not know about.

The controller keeps the nominal model (the one the IK and the whole-body QP were built on); the
*plant* is what MuJoCo integrates. Each disturbance is off by default, and with all of them off
the plant is the nominal scene itself (the walk is bitwise the one without this module).

* **Model error** (:class:`ModelError`, :func:`plant_model`): every body of the robot has its mass
  and rotational inertia scaled by ``1 + mass_error`` (the terrain is not touched); the torso's
  centre of mass is moved by ``com_offset`` along the torso's own x axis (forward when standing);
  every actuator's ``ctrlrange`` and ``forcerange`` are scaled by ``torque_scale`` (the
  controller still believes the nominal limits, so a demand above the scaled ones is clipped by
  MuJoCo). ``mj_setConst`` then recomputes the model's derived constants.
* **Pushes** (:class:`Push`, :class:`PushForces`): a change ``dv`` of the whole robot's
  horizontal velocity, as an impulse spread over ``duration`` (``PUSH_DURATION``, 10 ticks at
  1 kHz) and *distributed by link mass*: every robot body i receives the force
  ``m_i dv / duration`` at its centre of mass (``xfrc_applied``), so that, contacts apart, every
  link's velocity changes by ``dv`` and no link is spun. The terrain's reaction during those
  ticks is physics, not part of the push.
* **Sensor noise** (:class:`SensorNoise`): the state the controller reads is the true one plus
  independent Gaussian noise drawn each tick: joint angles sigma [rad], joint velocities
  ``VELOCITY_NOISE_GAIN`` sigma [rad/s], the base orientation rotated by a random rotation vector
  of sigma [rad] per axis, the base's linear and angular velocity ``VELOCITY_NOISE_GAIN`` sigma
  [m/s, rad/s] per axis. The base position is read exactly (the harness does not model a state
  estimator's drift); contacts are what MuJoCo's collision finds at the state read.
* **Delay** (:class:`DelayLine`): the torques computed at tick i are applied at tick i + K; for
  the first K ticks the first command is held (the robot stood under it before t = 0).

:class:`ControllerView` is the controller's own ``MjData`` of the nominal model, filled each tick
from the plant's state as read (with noise, if any); the controller's ``mj_forward`` runs on it.
"""

from __future__ import annotations

import copy
import math
from collections import deque
from dataclasses import dataclass, replace

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.errors import SimError, describe
from sim.scene import Scene

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

DV_AXES = ("x", "y")  # a push's velocity change is horizontal
PUSH_DURATION = 0.01  # s over which a push's impulse is spread (10 ticks at 1 kHz)
VELOCITY_NOISE_GAIN = 10.0  # (rad/s or m/s) of velocity noise per rad of sensor-noise sigma
FREE_QPOS = 7  # the floating base's position (3) and quaternion (4)
FREE_DOFS = 6


class PerturbationError(SimError):
    """A disturbance that cannot be applied (a bad value or a robot without a floating base)."""


@dataclass(frozen=True)
class ModelError:
    """What the plant has that the controller's model does not.

    Attributes:
        mass_error: every robot body's mass and inertia scaled by ``1 + mass_error``, in (-1, inf).
        com_offset: the torso's centre of mass moved along its own x axis, in [m].
        torque_scale: actuator limits scaled by this, > 0.
    """

    mass_error: float = 0.0
    com_offset: float = 0.0
    torque_scale: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_error) and self.mass_error > -1.0):
            raise PerturbationError(describe("mass_error", self.mass_error, "a number > -1", "the mass scale is 1 + F"))
        if not math.isfinite(self.com_offset):
            raise PerturbationError(describe("com_offset", self.com_offset, "a finite distance, m"))
        if not (math.isfinite(self.torque_scale) and self.torque_scale > 0):
            raise PerturbationError(describe("torque_scale", self.torque_scale, "a number > 0"))

    @property
    def none(self) -> bool:
        """Whether the plant is the nominal model."""
        return self.mass_error == 0.0 and self.com_offset == 0.0 and self.torque_scale == 1.0


@dataclass(frozen=True)
class Push:
    """A change of the whole robot's horizontal velocity.

    Attributes:
        time: when it starts, simulated time, in [s].
        dv: (x, y) velocity change, world frame, in [m/s].
        duration: over how long the impulse is spread, in [s].
    """

    time: float
    dv: tuple[float, float]
    duration: float = PUSH_DURATION

    def __post_init__(self) -> None:
        if not (math.isfinite(self.time) and self.time >= 0):
            raise PerturbationError(describe("push time", self.time, "a number >= 0 s"))
        if len(self.dv) != len(DV_AXES) or not all(math.isfinite(v) for v in self.dv):
            raise PerturbationError(describe("push dv", self.dv, "two finite numbers (dvx, dvy), m/s"))
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise PerturbationError(describe("push duration", self.duration, "a number > 0 s"))


def robot_bodies(model: mujoco.MjModel, root_body: int) -> IntArray:
    """The bodies of the kinematic tree that ``root_body`` belongs to (the robot's, not the world's)."""
    root = int(model.body_rootid[root_body])
    if root == 0:
        raise PerturbationError(describe("robot root body", root_body, "a body below a free joint", "not the world"))
    return np.flatnonzero(model.body_rootid == root).astype(np.intp)


def plant_model(model: mujoco.MjModel, torso_body: int, error: ModelError) -> mujoco.MjModel:
    """A copy of ``model`` with ``error`` applied (module docstring); ``model`` is not changed."""
    plant = copy.deepcopy(model)
    bodies = robot_bodies(plant, torso_body)
    scale = 1.0 + error.mass_error
    plant.body_mass[bodies] *= scale
    plant.body_inertia[bodies] *= scale
    plant.body_ipos[torso_body, 0] += error.com_offset
    plant.actuator_ctrlrange[:] *= error.torque_scale
    plant.actuator_forcerange[:] *= error.torque_scale
    mujoco.mj_setConst(plant, mujoco.MjData(plant))
    return plant


def plant_scene(scene: Scene, error: ModelError) -> Scene:
    """The scene MuJoCo integrates: ``scene`` itself without a model error, else a copy of it with
    the perturbed model and its own data in the same initial state.
    """
    if error.none:
        return scene
    model = plant_model(scene.model, scene.robot.torso_body, error)
    data = mujoco.MjData(model)
    plant = replace(scene, model=model, data=data)
    plant.reset()
    return plant


class PushForces:
    """Applies pushes as forces on the robot's bodies (module docstring).

    Args:
        model: the plant's model (its masses distribute the push).
        torso_body: any body of the robot.
        pushes: the pushes, in any order.
    """

    def __init__(self, model: mujoco.MjModel, torso_body: int, pushes: tuple[Push, ...]):
        self.pushes = tuple(sorted(pushes, key=lambda p: p.time))
        self._bodies = robot_bodies(model, torso_body)
        self._mass = np.array(model.body_mass[self._bodies])
        self._dt = float(model.opt.timestep)
        self._windows = [
            (round(p.time / self._dt), max(1, round(p.duration / self._dt)), np.array([*p.dv, 0.0]))
            for p in self.pushes
        ]
        self._active = False

    def apply(self, data: mujoco.MjData) -> bool:
        """Set ``data.xfrc_applied`` for the step about to be taken; returns whether a push acts."""
        if not self._windows:
            return False
        tick = round(float(data.time) / self._dt)
        force = np.zeros(3)
        for start, n, dv in self._windows:
            if start <= tick < start + n:
                force += dv / (n * self._dt)
        acting = bool(np.any(force))
        if acting or self._active:
            data.xfrc_applied[self._bodies, :3] = self._mass[:, None] * force
        self._active = acting
        return acting


class SensorNoise:
    """Gaussian noise on the state the controller reads (module docstring).

    Args:
        sigma: joint-angle noise standard deviation, in [rad] (velocities get
            ``VELOCITY_NOISE_GAIN`` times it), >= 0.
        rng: the generator the noise is drawn from.
    """

    def __init__(self, sigma: float, rng: np.random.Generator):
        if not (math.isfinite(sigma) and sigma >= 0):
            raise PerturbationError(describe("sensor_noise", sigma, "a number >= 0 rad"))
        self.sigma = sigma
        self._rng = rng

    def corrupt(self, qpos: FloatArray, qvel: FloatArray) -> None:
        """Add the noise to a floating-base ``qpos``/``qvel`` in place."""
        s, rng = self.sigma, self._rng
        if s == 0.0:
            return
        qpos[FREE_QPOS:] += rng.normal(0.0, s, qpos.size - FREE_QPOS)
        quat = np.array(qpos[3:7])
        mujoco.mju_quatIntegrate(quat, rng.normal(0.0, s, 3), 1.0)  # rotate by a random vector
        qpos[3:7] = quat
        qvel[:] += rng.normal(0.0, VELOCITY_NOISE_GAIN * s, qvel.size)


class ControllerView:
    """The controller's own copy of the state, on the nominal model (module docstring).

    Args:
        model: the nominal model the controller was built on.
        noise: sensor noise, or ``None`` to read the state exactly.
    """

    def __init__(self, model: mujoco.MjModel, noise: SensorNoise | None = None):
        self.model = model
        self.data = mujoco.MjData(model)
        self.noise = noise

    def read(self, plant: mujoco.MjData) -> mujoco.MjData:
        """The state as the controller reads it: time, qpos, qvel (and actuator state) of ``plant``."""
        d = self.data
        d.time = plant.time
        d.qpos[:] = plant.qpos
        d.qvel[:] = plant.qvel
        if self.model.na:
            d.act[:] = plant.act
        if self.noise is not None:
            self.noise.corrupt(d.qpos, d.qvel)
        return d


class DelayLine:
    """Torques computed at tick i applied at tick i + ``ticks`` (the first command held before)."""

    def __init__(self, ticks: int):
        if isinstance(ticks, bool) or not isinstance(ticks, int) or ticks < 0:
            raise PerturbationError(describe("delay", ticks, "an integer >= 0 ticks"))
        self.ticks = ticks
        self._queue: deque[FloatArray] = deque()

    def __call__(self, torque: ArrayLike) -> FloatArray:
        """The torque to apply now, given the one computed now."""
        tau = np.array(torque, dtype=float)
        if self.ticks == 0:
            return tau
        if not self._queue:
            self._queue.extend(tau.copy() for _ in range(self.ticks))
        self._queue.append(tau)
        return self._queue.popleft()
