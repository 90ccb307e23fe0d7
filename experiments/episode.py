"""One episode: spec -> plan -> IK -> whole-body QP + MuJoCo (with its perturbations) -> log ->
metrics, as a pure, seeded function of a frozen :class:`experiments.config.EpisodeConfig`.

:func:`run_episode` is the one home of the closed loop: ``experiments.walk`` (which adds the run
directory's bookkeeping through an :class:`Observer`), ``experiments.bench``,
``experiments.sweep``, the dm_env face (:mod:`experiments.env`) and the stability tests all run
through it or its :class:`Episode` stepper. Two calls with the same configuration give bitwise the
same result on the same machine (the noise streams are spawned from the seed:
``NOISE_STREAM`` for the terrain, ``SENSOR_STREAM`` for the sensors).

Failures of the walk are results (:attr:`EpisodeResult.failure`), not exceptions; bad input is an
exception of :func:`prepare` before anything runs.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np

import planner
from controllers.dynamic_filter import FilterReport, filter_plan
from controllers.ik import JointTrajectory, solve_plan
from controllers.phases import step_at
from controllers.step_adjust import Replan
from controllers.wbc import QPStats, TickResult, WholeBodyController
from experiments.budget import check_walk_size
from experiments.config import EpisodeConfig, Resolved, resolve
from experiments.failure import Failure, FailureKind, from_exception
from experiments.metrics import Metrics, compute_metrics, empty_metrics
from experiments.perturbations import push_times
from experiments.rundir import Interrupted
from experiments.walklog import EventDetector, TickLog, WalkEvents
from planner.budget import samples
from planner.side import Side
from sim.measure import Measurement, Meter
from sim.perturb import ControllerView, DelayLine, PushForces, SensorNoise, plant_scene
from sim.scene import Scene, build_scene
from sim.simulator import Simulator
from sim.terrain import HeightNoise

FALL_HEIGHT_SHARE = 0.55 / 0.97  # of the robot's leg length: a pelvis lower than this above its lower
# sole has fallen (0.55 m for models/biped's 0.97 m legs, as before robots other than it existed)
FALL_TILT_DEG = 45.0  # torso tilt beyond which the robot fell
FALL_TILT = math.radians(FALL_TILT_DEG)
NOISE_STREAM = 1  # spawn key of the terrain-noise stream under the run's seed
SENSOR_STREAM = 2  # spawn key of the sensor-noise stream


def mujoco_options(model: mujoco.MjModel) -> dict[str, Any]:
    """The options that shape the physics, for the manifest."""
    o = model.opt
    return {
        "timestep": o.timestep,
        "integrator": mujoco.mjtIntegrator(o.integrator).name,
        "cone": mujoco.mjtCone(o.cone).name,
        "impratio": o.impratio,
        "iterations": o.iterations,
        "noslip_iterations": o.noslip_iterations,
        "disableflags": int(o.disableflags),
    }


def fall(scene: Scene, data: mujoco.MjData) -> Failure | None:
    """Why the robot counts as fallen (pelvis too low above its lower sole, or torso tilted), or None."""
    robot = scene.robot
    t = float(data.time)
    base = min(float(data.site_xpos[foot.site][2]) for foot in robot.feet.values())
    height = float(data.qpos[robot.root_qpos + 2]) - base
    limit = FALL_HEIGHT_SHARE * robot.leg_length
    if height < limit:
        message = f"fell: pelvis {height:.3f} m above the lower sole at t = {t:.3f} s (limit {limit:.3f} m)"
        return Failure(FailureKind.FELL, message, t, step_at(scene.plan, t)[0], "pelvis height", height, limit)
    z_axis_z = float(data.xmat[robot.torso_body][8])  # world z of the torso's z axis (row-major R[2, 2])
    tilt = math.acos(max(-1.0, min(1.0, z_axis_z)))
    if tilt > FALL_TILT:
        message = f"fell: torso tilted {math.degrees(tilt):.1f} deg at t = {t:.3f} s (limit {FALL_TILT_DEG:.0f} deg)"
        return Failure(FailureKind.FELL, message, t, step_at(scene.plan, t)[0], "torso tilt", tilt, FALL_TILT)
    return None


@dataclass(frozen=True, eq=False)
class EpisodeLog:
    """The per-tick arrays of an episode (:mod:`experiments.walklog` names them)."""

    arrays: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return int(np.asarray(self.arrays["t"]).shape[0]) if "t" in self.arrays else 0

    def save(self, path: str | Path) -> None:
        """Write the arrays to ``path`` (compressed ``.npz``)."""
        arrays: dict[str, Any] = {k: np.asarray(v) for k, v in self.arrays.items()}
        np.savez_compressed(Path(path), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> EpisodeLog:
        """Read a log written by :meth:`save` (or a run's ``log.npz``)."""
        with np.load(Path(path)) as data:
            return cls({k: np.array(data[k]) for k in data.files})


@dataclass(frozen=True, eq=False)
class EpisodeResult:
    """What an episode produced.

    Attributes:
        config_hash: the resolved configuration's hash (:mod:`experiments.config`).
        metrics: the fixed metrics.
        failure: why it failed (``None`` when it did not).
        log: the per-tick arrays (``None`` when nothing was simulated).
        plan: the plan walked (``None`` when planning failed).
        partial_plan: what the planner produced before it failed, if anything.
        events: touchdowns and apex crossings seen in the simulation.
        interrupted: the signal that stopped it early, or ``None``.
        traceback: the traceback of a bug (``failure.kind`` internal), else ``None``.
        loop_wall_time: wall-clock time of the closed loop, in [s].
    """

    config_hash: str
    metrics: Metrics
    failure: Failure | None
    log: EpisodeLog | None
    plan: planner.Plan | None
    partial_plan: planner.Plan | None = None
    events: WalkEvents = field(default_factory=WalkEvents)
    interrupted: str | None = None
    traceback: str | None = None
    loop_wall_time: float = 0.0

    @property
    def survived(self) -> bool:
        """Every planned step completed, without a fall, a failure or an interruption."""
        return self.interrupted is None and self.metrics.walked


class Observer:
    """Hooks a caller can give :func:`run_prepared` (each a no-op here): the walk writes its run
    directory through them, a video recorder captures frames.
    """

    def started(self, plant: Scene, nominal: Scene) -> None:
        """The scene is built (``plant`` is what MuJoCo integrates) and the loop is about to start."""

    def event(self, kind: str, **fields: Any) -> None:
        """Something happened (``kind``: ``walk``, ``qp_failure``, ``controller_failure``, ``fell``)."""

    def tick(self, data: mujoco.MjData, log: TickLog) -> None:
        """One control tick was simulated (``data`` is the plant's)."""


@dataclass(frozen=True, eq=False)
class Prepared:
    """An episode resolved and planned, ready to simulate.

    Attributes:
        resolved: the resolved configuration.
        plan: the plan, or ``None`` when planning failed.
        plan_error: why planning failed, or ``None``.
        n_ticks: control ticks to simulate (the plan and the tail).
    """

    resolved: Resolved
    plan: planner.Plan | None
    plan_error: planner.PlanError | None
    n_ticks: int


def prepare(config: EpisodeConfig, *, video: bool = False) -> Prepared:
    """Resolve and plan an episode (nothing is simulated).

    Raises:
        planner.SpecError: an invalid spec, override or seed, or a plan above the memory limit.
        models.RobotError: the robot is missing or breaks the naming contract.
        experiments.errors.TooLarge: the walk would exceed the memory limit.
        Interrupted: SIGINT or SIGTERM while planning, when the caller installed
            :func:`experiments.rundir.interruptible`.
    """
    resolved = resolve(config, video=video)
    try:
        plan, plan_error = planner.plan(resolved.spec), None
    except planner.PlanError as exc:
        plan, plan_error = None, exc
    n_ticks = 0
    if plan is not None:
        n_ticks = check_walk_size(
            samples(plan.duration, plan.spec.dt), plan.duration, config.tail, resolved.robot.timestep
        )
    return Prepared(resolved, plan, plan_error, n_ticks)


def external_tick(t: float, torque: np.ndarray) -> TickResult:
    """The log record of a tick whose torques came from a controller other than the built-in one
    (no QP: its statistics are NaN, its forces zero, and the tick counts as applied).
    """
    nan3 = np.full(3, np.nan)
    return TickResult(
        time=t,
        torque=np.array(torque, dtype=float),
        mode="ok",
        qp=QPStats("external controller", True, 0, math.nan, math.nan, math.nan, math.nan),
        forces=MappingProxyType({s: np.zeros(3) for s in Side}),
        corner_forces=MappingProxyType({s: np.zeros((4, 3)) for s in Side}),
        friction_margin=MappingProxyType({s: np.full(4, np.nan) for s in Side}),
        stance=MappingProxyType(dict.fromkeys(Side, False)),
        com_reference=nan3,
        qdd=np.zeros(0),
        tick_time=math.nan,
        friction_slack=math.nan,
    )


class Episode:
    """The closed loop of one planned episode, tick by tick: the plant (with its perturbations),
    the measurement, the log and the event detector. A controller (the built-in IK + QP, or any
    other giving joint torques) supplies the torques; :meth:`step` applies them, or
    :meth:`apply`, a step of MuJoCo by the caller (the dm_env face), then :meth:`record`.

    Args:
        prepared: a planned episode (``prepared.plan`` not ``None``).

    Raises:
        The typed errors of the layers below (scene, terrain): the caller records them.
    """

    def __init__(self, prepared: Prepared):
        assert prepared.plan is not None
        config = prepared.resolved.episode
        pert = config.perturbations
        self.prepared = prepared
        self.plan = plan = prepared.plan
        noise = HeightNoise(pert.terrain_noise, pert.terrain_correlation) if pert.terrain_noise > 0 else None
        rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(NOISE_STREAM,)))
        self.nominal = build_scene(plan, robot=config.robot, noise=noise, rng=rng)
        self.plant = plant_scene(self.nominal, pert.model_error)
        self.data = self.plant.data
        self.robot = robot = self.nominal.robot
        self.simulator = Simulator(self.plant)
        self.dt = float(self.plant.model.opt.timestep)
        self.n_ticks = prepared.n_ticks
        self._push_list = push_times(plan, pert.pushes, pert.push_duration)
        self._sites = {s: foot.site for s, foot in robot.feet.items()}
        self._corners = {s: foot.sole.corners for s, foot in robot.feet.items()}  # (4, 3), sole frame
        self._start()

    def _start(self) -> None:
        """The per-episode state: measurement, pushes, sensor noise and delay from their seeds,
        an empty log, no events.
        """
        config = self.prepared.resolved.episode
        pert = config.perturbations
        self.meter = Meter.for_scene(self.plant)
        self.pushes = PushForces(self.plant.model, self.robot.torso_body, self._push_list)
        sensor = None
        if pert.sensor_noise > 0:
            stream = np.random.SeedSequence(config.seed, spawn_key=(SENSOR_STREAM,))
            sensor = SensorNoise(pert.sensor_noise, np.random.default_rng(stream))
        separate = sensor is not None or self.plant is not self.nominal
        self.view = ControllerView(self.nominal.model, sensor) if separate else None
        self.delay = DelayLine(pert.delay)
        self.log = TickLog(self.n_ticks, self.plan)
        self.detector = EventDetector(self.plan, config.controller.schedule.early_window)
        self.ticks = 0

    def reset(self) -> None:
        """Back to the start: the initial state, an empty log, the noise streams from their seeds
        (a reset episode runs bitwise as the first did).
        """
        self.data.xfrc_applied[:] = 0.0
        self.plant.reset()
        if self.plant is not self.nominal:
            self.nominal.reset()
        self.simulator = Simulator(self.plant)
        self._start()

    def observed(self) -> mujoco.MjData:
        """The state the controller reads now (the plant's own data when nothing perturbs the reading)."""
        return self.view.read(self.data) if self.view is not None else self.data

    def step(
        self, torque: np.ndarray, tick: TickResult | None = None, *, measure: bool = True
    ) -> tuple[Measurement | None, list[str]]:
        """Apply ``torque`` (through the delay line, with any push), simulate one tick, measure it
        and record it (with ``tick``, the built-in controller's result); returns the measurement
        and the events seen (short descriptions). ``measure=False`` only steps (for timing).

        Raises:
            sim.errors.ControlError, sim.errors.SimulationDiverged: from the guarded step.
        """
        self.apply(torque)
        self.simulator.step()
        if not measure:
            self.ticks += 1
            return None, []
        return self.record(tick)

    def apply(self, torque: np.ndarray) -> None:
        """Set the controls for the next step: ``torque`` through the delay line, and any push.

        Raises:
            sim.errors.ControlError: a wrongly shaped or non-finite torque (nothing is changed).
        """
        self.simulator.set_ctrl(self.delay(torque))
        self.pushes.apply(self.data)

    def record(self, tick: TickResult | None = None) -> tuple[Measurement, list[str]]:
        """Measure the step just taken, log it (with the built-in controller's ``tick``, else as
        an external controller's torques) and detect events; returns the measurement and the events.
        """
        data = self.data
        self.ticks += 1
        m = self.meter.sample(data)
        if self.ticks <= self.log.capacity:
            record = tick or external_tick(float(data.time) - self.dt, np.array(data.ctrl))
            self.log.record(record, m, data, self._sites, self.robot.torso_body)
        soles = {s: data.site_xpos[i] for s, i in self._sites.items()}
        bottoms = {
            s: float(np.min(soles[s][2] + self._corners[s] @ data.site_xmat[i].reshape(3, 3)[2]))
            for s, i in self._sites.items()
        }
        targets = tick.foothold_targets if tick is not None else None
        plan_time = tick.plan_time if tick is not None else None
        return m, self.detector.update(float(data.time), m, soles, bottoms, targets, plan_time)

    def fallen(self) -> Failure | None:
        """Why the robot counts as fallen now, or ``None``."""
        return fall(self.plant, self.data)

    def metrics(self, failure: Failure | None = None, wall_time: float = 0.0) -> Metrics:
        """The fixed metrics of what was simulated so far."""
        if self.log.n == 0:
            return Metrics.from_dict(empty_metrics(self.plan, failure=failure, wall_time=wall_time))
        events = self.detector.events
        raw = compute_metrics(
            self.plan,
            self.log.view(),
            events.touchdowns,
            events.apexes,
            fell=failure is not None and failure.kind is FailureKind.FELL,
            failure=failure,
            wall_time=wall_time,
        )
        return Metrics.from_dict(raw)


def _controller_failure(controller: WholeBodyController, plan: planner.Plan, t: float) -> Failure:
    detail = controller.failure_detail
    return Failure(
        FailureKind.CONTROLLER,
        f"controller failure at t = {t:.3f} s: {controller.failure}",
        t,
        step_at(plan, t)[0],
        detail.quantity if detail else None,
        detail.value if detail else None,
        detail.limit if detail else None,
        (detail.joint,) if detail and detail.joint else (),
    )


@dataclass(frozen=True)
class Tracked:
    """What the whole-body controller tracks: the plan (the episode's, or its CoM corrected by
    the dynamic filter, :mod:`controllers.dynamic_filter`), the IK along it, and the filter's
    report (``None`` without the filter).
    """

    plan: planner.Plan
    jt: JointTrajectory
    report: FilterReport | None = None


def ik_trajectory(episode: Episode) -> JointTrajectory:
    """The IK over the whole plan, on the nominal model, from the episode's start state.

    Raises:
        controllers.errors.UnreachablePlan: the IK cannot follow the plan.
    """
    config = episode.prepared.resolved.episode
    nominal = episode.nominal
    return solve_plan(nominal.model, episode.plan, config=config.ik, q_start=nominal.data.qpos, robot=episode.robot)


def tracked(episode: Episode) -> Tracked:
    """The IK over the whole plan and, with ``controller.dynamic_filter`` passes, the plan's CoM
    corrected by the dynamic filter and the IK along it.

    Raises:
        controllers.errors.UnreachablePlan: the IK cannot follow the plan (or the corrected CoM).
    """
    jt = ik_trajectory(episode)
    config = episode.prepared.resolved.episode
    passes = config.controller.dynamic_filter
    if passes == 0:
        return Tracked(episode.plan, jt)
    nominal = episode.nominal
    plan, jt, report = filter_plan(nominal.model, episode.plan, jt, passes, config.ik, nominal.data.qpos, episode.robot)
    return Tracked(plan, jt, report)


def controller_on(episode: Episode, tracking: Tracked) -> WholeBodyController:
    """A fresh whole-body QP controller tracking ``tracking`` on the nominal model."""
    config = episode.prepared.resolved.episode
    plan = tracking.plan
    return WholeBodyController(
        episode.nominal.model, plan, tracking.jt, config.controller, friction=plan.terrain.friction, robot=episode.robot
    )


def builtin_controller(episode: Episode, observer: Observer | None = None) -> WholeBodyController:
    """The built-in controller of an episode: the IK over the whole plan (and the dynamic filter,
    whose report goes to ``observer`` as a ``dynamic_filter`` event), then the whole-body QP,
    both on the nominal model.

    Raises:
        controllers.errors.UnreachablePlan: the IK cannot follow the plan.
    """
    tracking = tracked(episode)
    if tracking.report is not None and observer is not None:
        observer.event("dynamic_filter", **tracking.report.to_json())
    return controller_on(episode, tracking)


def replan_record(r: Replan) -> dict[str, Any]:
    """A foothold replan as plain data (``events.jsonl``): the coordinates are along ``axis``
    (``"y"`` lateral, ``"x"`` sagittal), in [m] and [m/s].
    """
    return {
        "time": r.time,
        "step": r.step,
        "side": r.side.value,
        "axis": r.axis,
        "com": r.com[0],
        "com_velocity": r.com[1],
        "deviation": r.deviation[0],
        "deviation_velocity": r.deviation[1],
        "planned": r.planned,
        "old": r.old,
        "new": r.new,
        "clamped": r.clamped,
    }


def drive(episode: Episode, controller: WholeBodyController, observer: Observer, clock: list[float]) -> Failure | None:
    """``controller`` (the built-in one) driving ``episode`` to its end; returns the failure that
    ended it and appends the loop's wall time to ``clock``.
    """
    plan = episode.plan
    observer.started(episode.plant, episode.nominal)
    data = episode.data
    t0 = time.perf_counter()
    try:
        for _ in range(episode.n_ticks):
            tick = controller.compute(episode.observed())
            if controller.failed:
                stopped = _controller_failure(controller, plan, float(data.time))
                observer.event("controller_failure", time=float(data.time), failure=stopped.to_json())
                return stopped
            _, events = episode.step(tick.torque, tick)
            for text in events:
                observer.event("walk", time=float(data.time), text=text)
            if len(controller.replans) > len(episode.detector.events.replans):
                for r in controller.replans[len(episode.detector.events.replans) :]:
                    episode.detector.events.replans.append(r)
                    observer.event("replan", **replan_record(r))
            if not tick.qp.success:
                observer.event("qp_failure", time=float(data.time), status=tick.qp.status, mode=tick.mode)
            failure = episode.fallen()
            if failure is not None:
                observer.event("fell", time=float(data.time), failure=failure.to_json())
                return failure
            observer.tick(data, episode.log)
    finally:
        clock.append(time.perf_counter() - t0)
    return None


def run_prepared(prepared: Prepared, observer: Observer | None = None) -> EpisodeResult:
    """Simulate a prepared episode with the built-in controller (module docstring). A SIGINT or
    SIGTERM turned into :class:`experiments.rundir.Interrupted` by the caller ends it early with
    ``interrupted`` set; what was recorded is kept.
    """
    obs = observer or Observer()
    plan = prepared.plan
    config_hash = prepared.resolved.hash
    failure: Failure | None = None
    if plan is None:
        assert prepared.plan_error is not None
        failure = from_exception(prepared.plan_error)
        metrics = Metrics.from_dict(empty_metrics(None, failure=failure, wall_time=0.0))
        return EpisodeResult(config_hash, metrics, failure, None, None, partial_plan=prepared.plan_error.partial)
    interrupted: str | None = None
    trace: str | None = None
    episode: Episode | None = None
    clock: list[float] = []
    try:
        episode = Episode(prepared)
        failure = drive(episode, builtin_controller(episode, obs), obs, clock)
    except Interrupted as exc:
        interrupted = str(exc)
    except Exception as exc:  # the layers' typed errors and bugs: record them rather than lose the run
        failure = from_exception(exc)
        if failure.kind is FailureKind.INTERNAL:
            trace = traceback.format_exc()
    wall = clock[0] if clock else 0.0
    metrics = Metrics.from_dict(empty_metrics(plan, failure=failure, wall_time=wall))
    log, events = None, WalkEvents()
    if episode is not None:
        log = EpisodeLog(episode.log.view()) if episode.log.n else None
        events = episode.detector.events
        try:
            metrics = episode.metrics(failure, wall)
        except Exception as exc:  # a bug in the metrics: the record says so, the run is not lost
            if failure is None:
                failure = from_exception(exc)
                trace = traceback.format_exc()
            metrics = Metrics.from_dict(empty_metrics(plan, failure=failure, wall_time=wall))
    if failure is not None and interrupted is None:
        try:
            obs.event("failure", failure=failure.to_json())
        except Exception:  # an observer that cannot write loses the event, not the result
            pass
    return EpisodeResult(
        config_hash,
        metrics,
        failure,
        log,
        plan,
        events=events,
        interrupted=interrupted,
        traceback=trace,
        loop_wall_time=wall,
    )


def run_episode(config: EpisodeConfig, observer: Observer | None = None) -> EpisodeResult:
    """Plan and simulate one episode (module docstring).

    Raises:
        The errors of :func:`prepare` (bad input; nothing ran).
    """
    return run_prepared(prepare(config), observer)
