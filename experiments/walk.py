"""``python -m experiments.walk``: plan -> IK -> whole-body QP + MuJoCo -> log -> metrics.

    python -m experiments.walk --preset slope [--seed N] [--set KEY=VALUE ...] [--robot DIR] --out DIR
    python -m experiments.walk --spec FILE --out DIR [--video] [--force]

The spec is resolved and planned first (a bad spec, robot, seed or size is refused with exit 2
before anything is written). Then DIR, which must be new or empty (``--force`` replaces a run
already there, removing every file of it first), receives as the run goes:

* ``manifest.json`` (the resolved configuration and its hash ``config_hash``, the run id, seed,
  git commit, package versions, machine, MuJoCo options), ``plan.json``, ``events.jsonl``
  (touchdowns, apex crossings, failures, interruptions; one JSON object a line, flushed as it
  happens, each with the run id), ``status.json`` (``running`` -> ``done`` | ``failed`` |
  ``interrupted``, written last);
* ``log.partial/part-*.npz`` every ``FLUSH_PERIOD`` s of simulated time (the rows since the last
  part), replaced at the end by ``log.npz`` (every tick: planned and simulated CoM and feet, contact
  wrenches, CoP, margins, slip, QP statistics);
* ``metrics.json`` (every key of :data:`experiments.metrics.METRIC_KEYS`, ``null`` where nothing
  was measured; ``failure`` is a record: kind, step, time, quantity, value, limit, joints), plots
  (``plots/*.png``), and with ``--video`` ``walk.mp4`` (``walk.partial.mp4`` if the run raised).

Every file is written atomically with ordinary permissions. Exit codes (one table for every
command, :mod:`planner.exitcodes`): 0 the walk met no failure (metrics.json says how well it went),
1 the walk failed (fell, controller failure, divergence, out of reach), 2 bad arguments, spec,
robot or a size above the memory limit, 3 planning failed, 4 the output directory cannot be used or
already holds a run, 70 internal error (traceback in ``traceback.txt``), 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import planner
from controllers.ik import solve_plan
from controllers.phases import step_at
from controllers.wbc import WholeBodyController
from experiments.budget import check_walk_size
from experiments.config import NOISE_CORRELATION, TAIL, Resolved, WalkConfig, resolve
from experiments.errors import ExperimentError
from experiments.exits import exit_for
from experiments.failure import Failure, FailureKind, from_exception
from experiments.manifest import build_manifest, sha256_bytes
from experiments.metrics import compute_metrics, empty_metrics
from experiments.progress import Progress
from experiments.records import write_json
from experiments.rundir import Interrupted, RunDir, RunStatus, interruptible, new_run_id
from experiments.walklog import EventDetector, TickLog, finish_log
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT
from planner import exitcodes
from planner.atomic import write_text
from planner.budget import samples
from planner.spec import parse_sets
from sim.measure import Meter
from sim.render import Recorder
from sim.scene import Scene, build_scene
from sim.simulator import Simulator
from sim.terrain import HeightNoise

FLUSH_PERIOD = 2.0  # s of simulated time between part files of the log
FALL_HEIGHT_SHARE = 0.55 / 0.97  # of the robot's leg length: a pelvis lower than this above its lower
# sole has fallen (0.55 m for models/biped's 0.97 m legs, as before robots other than it existed)
FALL_TILT_DEG = 45.0  # torso tilt beyond which the robot fell
FALL_TILT = math.radians(FALL_TILT_DEG)
NOISE_STREAM = 1  # spawn key of the terrain-noise stream under the run's seed


@dataclass(frozen=True)
class WalkResult:
    """What a walk produced.

    Attributes:
        metrics: the fixed metrics (``metrics.json``).
        out: the run directory.
        status: how the run ended.
        failure: why it failed (``None`` when it did not).
        config_hash: the resolved configuration's hash.
    """

    metrics: dict[str, Any]
    out: Path
    status: RunStatus
    failure: Failure | None
    config_hash: str

    @property
    def exit_code(self) -> int:
        """The process exit code of this result (:mod:`planner.exitcodes`)."""
        if self.status is RunStatus.INTERRUPTED:
            return exitcodes.INTERRUPTED
        if self.failure is None:
            return exitcodes.OK
        if self.failure.kind is FailureKind.PLANNER:
            return exitcodes.PLAN
        if self.failure.kind is FailureKind.INTERNAL:
            return exitcodes.INTERNAL
        return exitcodes.FAILED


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


def _manifest(resolved: Resolved, run_id: str) -> dict[str, Any]:
    walk = resolved.walk
    return build_manifest(
        {
            "walk": {
                "preset": walk.preset,
                "spec_path": str(walk.spec_path) if walk.spec_path else None,
                "overrides": dict(walk.overrides),
                "robot": str(walk.robot),
                "video": walk.video,
                "tail": walk.tail,
                "terrain_noise": walk.terrain_noise,
                "terrain_correlation": walk.terrain_correlation,
            },
            "resolved": dict(resolved.config),
            "spec": resolved.config["spec"],
        },
        seed=walk.seed,
        extra={
            "run": run_id,
            "config_hash": resolved.hash,
            "robot": {
                "name": resolved.robot.name,
                "path": str(resolved.robot.path),
                "summary": resolved.robot.summary(),
            },
            "body": {
                "leg_length": resolved.body.leg_length,
                "sole": [resolved.body.sole_length, resolved.body.sole_width],
            },
            "spec_file_sha256": sha256_bytes(resolved.spec_bytes) if resolved.spec_bytes else None,
            "spec_file": resolved.spec_bytes.decode() if resolved.spec_bytes else None,
        },
    )


def _plan(resolved: Resolved) -> tuple[planner.Plan | None, planner.PlanError | None]:
    """The plan, or the planning error (a size above the limit raises: nothing is written then).

    Raises:
        planner.SpecError: the plan would exceed the memory limit (``PlanTooLarge``).
        Interrupted: SIGINT or SIGTERM while planning.
    """
    with interruptible():
        try:
            return planner.plan(resolved.spec), None
        except planner.PlanError as exc:
            return None, exc


class _Loop:
    """The closed loop of one walk and what it recorded (kept when it stops early)."""

    def __init__(self) -> None:
        self.log: TickLog | None = None
        self.detector: EventDetector | None = None
        self.wall = 0.0


def _simulate(
    resolved: Resolved, plan: planner.Plan, run: RunDir, loop: _Loop, manifest: dict[str, Any], n_ticks: int
) -> Failure | None:
    """Scene, IK, controller and the tick loop (``n_ticks`` of them, as the memory check counted);
    returns the failure that ended the walk, if any.

    Raises:
        Interrupted: SIGINT or SIGTERM (what was recorded so far stays in ``loop``).
        Exception: the typed errors of the layers below (recorded by the caller).
    """
    walk = resolved.walk
    noise = HeightNoise(walk.terrain_noise, walk.terrain_correlation) if walk.terrain_noise > 0 else None
    rng = np.random.default_rng(np.random.SeedSequence(walk.seed, spawn_key=(NOISE_STREAM,)))
    scene = build_scene(plan, robot=walk.robot, noise=noise, rng=rng)
    data, robot = scene.data, scene.robot
    manifest["mujoco_options"] = mujoco_options(scene.model)
    manifest["robot_mass"] = scene.mass
    write_json(run.file("manifest.json"), manifest)
    # the walk starts in the scene's own start state (its stance, lowered so that every sole
    # contact exists at t = 0); the IK trajectory starts from that configuration
    jt = solve_plan(scene.model, plan, config=walk.ik, q_start=scene.data.qpos, robot=robot)
    controller = WholeBodyController(
        scene.model, plan, jt, walk.controller, friction=plan.terrain.friction, robot=robot
    )
    simulator = Simulator(scene)
    meter = Meter.for_scene(scene)
    dt = scene.model.opt.timestep
    loop.log = log = TickLog(n_ticks, plan)
    loop.detector = detector = EventDetector(plan)
    sites = {s: foot.site for s, foot in robot.feet.items()}
    corners = {s: foot.sole.corners for s, foot in robot.feet.items()}  # (4, 3), sole frame
    progress = Progress(n_ticks * dt, walk.out.name, enabled=None if walk.progress else False)
    next_flush = FLUSH_PERIOD
    failure: Failure | None = None
    with ExitStack() as stack:
        recorder = stack.enter_context(Recorder(scene, run.file("walk.mp4"))) if walk.video else None
        loop0 = time.perf_counter()
        try:
            for _ in range(n_ticks):
                tick = controller.compute(data)
                if controller.failed:
                    detail = controller.failure_detail
                    t = float(data.time)
                    message = f"controller failure at t = {t:.3f} s: {controller.failure}"
                    failure = Failure(
                        FailureKind.CONTROLLER,
                        message,
                        t,
                        step_at(plan, t)[0],
                        detail.quantity if detail else None,
                        detail.value if detail else None,
                        detail.limit if detail else None,
                        (detail.joint,) if detail and detail.joint else (),
                    )
                    run.event("controller_failure", time=t, failure=failure.to_json())
                    break
                simulator.step(tick.torque)
                m = meter.sample(data)
                log.record(tick, m, data, sites, robot.torso_body)
                soles = {s: data.site_xpos[i] for s, i in sites.items()}
                bottoms = {
                    s: float(np.min(soles[s][2] + corners[s] @ data.site_xmat[i].reshape(3, 3)[2]))
                    for s, i in sites.items()
                }
                for text in detector.update(float(data.time), m, soles, bottoms):
                    run.event("walk", time=float(data.time), text=text)
                if not tick.qp.success:
                    run.event("qp_failure", time=float(data.time), status=tick.qp.status, mode=tick.mode)
                failure = fall(scene, data)
                if failure is not None:
                    run.event("fell", time=float(data.time), failure=failure.to_json())
                    break
                if recorder is not None:
                    recorder.capture(data)
                if data.time >= next_flush:
                    log.flush(run.path)
                    next_flush += FLUSH_PERIOD
                progress.update(float(data.time))
        finally:
            loop.wall = time.perf_counter() - loop0
            progress.close()
    return failure


def _finish(
    run: RunDir,
    resolved: Resolved,
    plan: planner.Plan | None,
    loop: _Loop,
    failure: Failure | None,
    status: RunStatus,
    interrupted: str | None,
    wall0: float,
) -> dict[str, Any]:
    """Metrics (every fixed key), the whole log, plots, then the status: the run's last writes."""
    wall_time = time.perf_counter() - wall0
    log, detector = loop.log, loop.detector
    if plan is not None and log is not None and detector is not None and log.n > 0:
        arrays = log.view()
        finish_log(run.path, arrays)
        metrics = compute_metrics(
            plan,
            arrays,
            detector.events.touchdowns,
            detector.events.apexes,
            fell=failure is not None and failure.kind is FailureKind.FELL,
            failure=failure,
            wall_time=loop.wall,
        )
        try:
            from experiments.plots import plot_walk  # noqa: PLC0415 (matplotlib only when needed)

            plot_walk(plan, arrays, run.file("plots"))
        except (ValueError, RuntimeError) as exc:
            run.event("plot_error", error=str(exc))
    else:
        metrics = empty_metrics(plan, failure=failure, wall_time=loop.wall)
    metrics["interrupted"] = interrupted
    metrics["run_wall_time"] = wall_time
    write_json(run.file("metrics.json"), metrics)
    run.set_status(
        status,
        config_hash=resolved.hash,
        failure=None if failure is None else failure.to_json(),
        interrupted=interrupted,
    )
    run.close()
    return metrics


@contextmanager
def _uninterrupted(active: bool) -> Iterator[None]:
    """Ignore SIGINT inside the block when ``active`` (a second Ctrl-C must not lose the record)."""
    old = None
    if active:
        try:
            old = signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the main thread
            old = None
    try:
        yield
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)


def run_walk(config: WalkConfig) -> WalkResult:
    """Run one walk (see the module docstring). Failures of the walk are results, not exceptions.

    Raises:
        planner.SpecError: the spec, an override, the seed or the plan's size is invalid (nothing
            is written).
        models.RobotError: the robot is missing or breaks the naming contract (nothing is written).
        experiments.errors.TooLarge: the walk would exceed the memory limit (nothing is written).
        experiments.errors.RunDirError: the output directory cannot be used (``RunDirExists``: it
            holds a run and ``force`` is false).
        Interrupted: SIGINT or SIGTERM before the run directory was opened.
    """
    wall0 = time.perf_counter()
    resolved = resolve(config)
    plan, plan_error = _plan(resolved)
    n_ticks = 0
    if plan is not None:
        n_ticks = check_walk_size(
            samples(plan.duration, plan.spec.dt), plan.duration, config.tail, resolved.robot.timestep
        )
    run_id = new_run_id()
    run = RunDir(config.out, run_id, force=config.force)
    run.set_status(RunStatus.RUNNING, config_hash=resolved.hash)
    manifest = _manifest(resolved, run_id)
    write_json(run.file("manifest.json"), manifest)
    loop = _Loop()
    failure: Failure | None = None
    status, interrupted = RunStatus.DONE, None
    try:
        if plan_error is not None:
            if plan_error.partial is not None:
                write_text(run.file("plan.json"), plan_error.partial.to_json())
            failure = from_exception(plan_error)
            run.event("planner_failure", failure=failure.to_json())
        else:
            assert plan is not None
            write_text(run.file("plan.json"), plan.to_json())
            with interruptible():
                failure = _simulate(resolved, plan, run, loop, manifest, n_ticks)
    except Interrupted as exc:
        status, interrupted = RunStatus.INTERRUPTED, str(exc)
        t = float(loop.log.arrays["t"][loop.log.n - 1]) if loop.log is not None and loop.log.n else None
        run.event("interrupted", signal=interrupted, time=t)
    except (planner.PlannerError, RobotError, ExperimentError) as exc:
        failure = from_exception(exc)
        run.event("failure", failure=failure.to_json())
    except Exception as exc:  # the layers' typed errors and bugs: record them rather than lose the run
        failure = from_exception(exc)
        if failure.kind is FailureKind.INTERNAL:
            write_text(run.file("traceback.txt"), traceback.format_exc())
            failure = Failure(FailureKind.INTERNAL, f"{failure.message} (traceback in {run.file('traceback.txt')})")
        run.event("failure", failure=failure.to_json())
    if failure is not None and status is RunStatus.DONE:
        status = RunStatus.FAILED
    with _uninterrupted(interrupted is not None):  # an interrupted run's record takes seconds: let it finish
        metrics = _finish(run, resolved, plan, loop, failure, status, interrupted, wall0)
    return WalkResult(metrics, config.out, status, failure, resolved.hash)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m experiments.walk``."""
    p = argparse.ArgumentParser(prog="python -m experiments.walk", description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help="a planner preset (python -m planner presets)")
    src.add_argument("--spec", help="a step spec file (TOML or JSON)")
    p.add_argument("--seed", type=int, default=0, help="the preset's and the terrain noise's seed, >= 0")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="preset parameter or spec field")
    p.add_argument(
        "--robot",
        type=Path,
        default=DEFAULT_ROBOT,
        metavar="PATH",
        help="robot folder or scene XML (default models/biped)",
    )
    p.add_argument("--out", required=True, help="run directory (new or empty)")
    p.add_argument("--force", action="store_true", help="replace a run already in --out (its files are removed)")
    p.add_argument("--video", action="store_true", help="render walk.mp4 (offscreen)")
    p.add_argument(
        "--terrain-noise", type=float, default=0.0, metavar="M", help="heightfield noise std unknown to the planner"
    )
    p.add_argument(
        "--terrain-correlation", type=float, default=NOISE_CORRELATION, metavar="L", help="its smoothing length, m"
    )
    p.add_argument("--tail", type=float, default=TAIL, help="s simulated after the plan ends")
    p.add_argument("--no-progress", action="store_true")
    return p


def summary(metrics: Mapping[str, Any]) -> str:
    """A few lines of the headline metrics."""

    def fmt(v: Any, scale: float = 1.0, unit: str = "") -> str:
        return "n/a" if v is None else f"{v * scale:.3g}{unit}"

    m = metrics
    failure = m.get("failure")
    reason = failure["message"] if isinstance(failure, Mapping) else None
    if m.get("steps_planned") is None:
        return f"no walk: {reason or m.get('interrupted') or 'nothing was simulated'}"
    head = f"steps {m.get('steps_completed')}/{m.get('steps_planned')}, fell {m.get('fell')}, failure {reason}"
    if m.get("interrupted"):
        head += f", interrupted ({m['interrupted']})"
    lines = [
        head,
        f"CoM error rms {fmt(m.get('com_error_rms'), 1e3, ' mm')}, max {fmt(m.get('com_error_max'), 1e3, ' mm')}; "
        f"landing error max {fmt(m.get('landing_error_max'), 1e3, ' mm')}",
        f"slip events {m.get('slip_events')} (max {fmt(m.get('slip_max_speed'), 1e3, ' mm/s')}); touchdown skid max "
        f"{fmt(m.get('touchdown_skid_max_speed'), 1e3, ' mm/s')}; friction margin "
        f"p05 {fmt(m.get('friction_margin_p05'))}, min {fmt(m.get('friction_margin_min'))}, "
        f"QP min {fmt(m.get('friction_margin_qp_min'))}",
        f"QP failures {m.get('qp_failures')}, solve median {fmt(m.get('qp_solve_time_median'), 1e6, ' us')}, "
        f"p99 {fmt(m.get('qp_solve_time_p99'), 1e6, ' us')}; real-time factor {fmt(m.get('real_time_factor'))}",
    ]
    return "\n".join(lines)


def config_from_args(args: argparse.Namespace) -> WalkConfig:
    """The :class:`WalkConfig` of parsed arguments.

    Raises:
        planner.SpecError: a malformed ``--set``.
        experiments.errors.ConfigError: a value out of range.
    """
    return WalkConfig(
        out=Path(args.out),
        preset=args.preset,
        spec_path=Path(args.spec) if args.spec else None,
        seed=args.seed,
        overrides=parse_sets(args.set),
        video=args.video,
        terrain_noise=args.terrain_noise,
        terrain_correlation=args.terrain_correlation,
        tail=args.tail,
        progress=not args.no_progress,
        force=args.force,
        robot=args.robot,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (module docstring)."""
    args = build_parser().parse_args(argv)
    try:
        result = run_walk(config_from_args(args))
    except (planner.SpecError, RobotError, ExperimentError, Interrupted) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code
    print(summary(result.metrics))
    print(f"results in {result.out}")
    return result.exit_code


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # output piped into a closed reader (e.g. `| head`): the run itself is complete
        sys.stderr.close()
        sys.exit(exitcodes.OK)
