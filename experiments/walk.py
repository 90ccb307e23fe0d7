"""``python -m experiments.walk``: plan -> IK -> whole-body QP + MuJoCo -> log -> metrics.

    python -m experiments.walk --preset slope [--seed N] [--set KEY=VALUE ...] [--robot DIR] --out DIR
    python -m experiments.walk --spec FILE --out DIR [--video] [--force]
        [--push T:DVX:DVY] [--push-phase STEP:FRACTION:DVX:DVY] [--mass-error F] [--com-offset DX]
        [--torque-scale S] [--sensor-noise SIGMA] [--delay K] [--terrain-noise M] [--terrain-correlation L]

The walk is one episode (:func:`experiments.episode.run_episode`); the perturbations
(:mod:`experiments.perturbations`, physics in :mod:`sim.perturb`) are recorded in the manifest and
the run hash.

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
import re
import sys
import time
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco

import planner
from controllers.dynamic_filter import MAX_PASSES
from controllers.wbc import MAX_REPLAN_GAIN, WBCConfig
from experiments.config import TAIL, EpisodeConfig, Resolved, WalkConfig
from experiments.episode import EpisodeResult, Observer, Prepared, mujoco_options, prepare, run_prepared
from experiments.errors import ConfigError, ExperimentError
from experiments.exits import exit_for
from experiments.failure import Failure, FailureKind
from experiments.manifest import build_manifest, sha256_bytes
from experiments.perturbations import NOISE_CORRELATION, Perturbations, parse_push, parse_push_phase, push_times
from experiments.progress import Progress
from experiments.records import write_json
from experiments.rundir import Interrupted, RunDir, RunStatus, interruptible, new_run_id, uninterrupted
from experiments.walklog import TickLog, finish_log
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT
from planner import exitcodes
from planner.atomic import write_text
from planner.spec import parse_sets
from sim.render import Recorder
from sim.scene import Scene

FLUSH_PERIOD = 2.0  # s of simulated time between part files of the log


@dataclass(frozen=True)
class WalkResult:
    """What a walk produced.

    Attributes:
        metrics: the fixed metrics (``metrics.json``).
        out: the run directory.
        status: how the run ended.
        failure: why it failed (``None`` when it did not).
        config_hash: the resolved configuration's hash.
        episode: the episode's own result (typed metrics, log, events).
    """

    metrics: dict[str, Any]
    out: Path
    status: RunStatus
    failure: Failure | None
    config_hash: str
    episode: EpisodeResult | None = None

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


def _manifest(resolved: Resolved, walk: WalkConfig, run_id: str) -> dict[str, Any]:
    episode = resolved.episode
    return build_manifest(
        {
            "walk": {
                "preset": episode.preset,
                "spec_path": str(episode.spec_path) if episode.spec_path else None,
                "overrides": dict(episode.overrides),
                "robot": str(episode.robot),
                "video": walk.video,
                "tail": episode.tail,
                "perturbations": episode.perturbations.to_json(),
            },
            "resolved": dict(resolved.config),
            "spec": resolved.config["spec"],
        },
        seed=episode.seed,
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


class _RunObserver(Observer):
    """Writes an episode into its run directory as it goes (events, log parts, video, progress)."""

    def __init__(self, run: RunDir, walk: WalkConfig, manifest: dict[str, Any], n_ticks: int, stack: ExitStack):
        self.run, self.walk, self.manifest, self.n_ticks, self.stack = run, walk, manifest, n_ticks, stack
        self.recorder: Recorder | None = None
        self.progress: Progress | None = None
        self.next_flush = FLUSH_PERIOD
        self.last_time: float | None = None

    def started(self, plant: Scene, nominal: Scene) -> None:
        self.manifest["mujoco_options"] = mujoco_options(plant.model)
        self.manifest["robot_mass"] = nominal.mass
        write_json(self.run.file("manifest.json"), self.manifest)
        if self.walk.video:
            self.recorder = self.stack.enter_context(Recorder(plant, self.run.file("walk.mp4")))
        dt = plant.model.opt.timestep
        self.progress = Progress(self.n_ticks * dt, self.walk.out.name, enabled=None if self.walk.progress else False)
        self.stack.callback(self.progress.close)

    def event(self, kind: str, **fields: Any) -> None:
        self.run.event(kind, **fields)

    def tick(self, data: mujoco.MjData, log: TickLog) -> None:
        t = float(data.time)
        self.last_time = t
        if self.recorder is not None:
            self.recorder.capture(data)
        if t >= self.next_flush:
            log.flush(self.run.path)
            self.next_flush += FLUSH_PERIOD
        if self.progress is not None:
            self.progress.update(t)


def _finish(run: RunDir, resolved: Resolved, result: EpisodeResult, status: RunStatus, wall0: float) -> dict[str, Any]:
    """Metrics (every fixed key), the whole log, plots, then the status: the run's last writes."""
    wall_time = time.perf_counter() - wall0
    plan, log = result.plan, result.log
    if plan is not None and log is not None and len(log) > 0:
        arrays = dict(log.arrays)
        finish_log(run.path, arrays)
        try:
            from experiments.plots import plot_walk  # noqa: PLC0415 (matplotlib only when needed)

            plot_walk(plan, arrays, run.file("plots"), result.events.touchdowns)
        except (ValueError, RuntimeError) as exc:
            run.event("plot_error", error=str(exc))
    metrics = result.metrics.to_dict()
    failure = _with_traceback(run, result)
    metrics["failure"] = None if failure is None else failure.to_json()
    metrics["interrupted"] = result.interrupted
    metrics["run_wall_time"] = wall_time
    write_json(run.file("metrics.json"), metrics)
    run.set_status(
        status,
        config_hash=resolved.hash,
        failure=None if failure is None else failure.to_json(),
        interrupted=result.interrupted,
    )
    run.close()
    return metrics


def _with_traceback(run: RunDir, result: EpisodeResult) -> Failure | None:
    """The result's failure; a bug's traceback goes to ``traceback.txt`` and its message says so."""
    failure = result.failure
    if failure is not None and failure.kind is FailureKind.INTERNAL and result.traceback:
        write_text(run.file("traceback.txt"), result.traceback)
        return Failure(FailureKind.INTERNAL, f"{failure.message} (traceback in {run.file('traceback.txt')})")
    return failure


def _prepare(config: WalkConfig) -> Prepared:
    with interruptible():
        return prepare(config.episode, video=config.video)


def run_walk(config: WalkConfig) -> WalkResult:
    """Run one walk (see the module docstring). Failures of the walk are results, not exceptions.

    Raises:
        planner.SpecError: the spec, an override, the seed or the plan's size is invalid (nothing
            is written).
        models.RobotError: the robot is missing or breaks the naming contract (nothing is written).
        experiments.errors.TooLarge: the walk would exceed the memory limit (nothing is written).
        experiments.errors.ConfigError: a perturbation placed on a step the plan does not have.
        experiments.errors.RunDirError: the output directory cannot be used (``RunDirExists``: it
            holds a run and ``force`` is false).
        Interrupted: SIGINT or SIGTERM before the run directory was opened.
    """
    wall0 = time.perf_counter()
    prepared = _prepare(config)
    resolved = prepared.resolved
    if prepared.plan is not None:
        push_times(prepared.plan, config.episode.perturbations.pushes)  # a bad push step: refused now
    run_id = new_run_id()
    run = RunDir(config.out, run_id, force=config.force)
    run.set_status(RunStatus.RUNNING, config_hash=resolved.hash)
    manifest = _manifest(resolved, config, run_id)
    write_json(run.file("manifest.json"), manifest)
    if prepared.plan_error is not None:
        if prepared.plan_error.partial is not None:
            write_text(run.file("plan.json"), prepared.plan_error.partial.to_json())
    else:
        assert prepared.plan is not None
        write_text(run.file("plan.json"), prepared.plan.to_json())
    observer: _RunObserver | None = None
    with ExitStack() as stack:
        observer = _RunObserver(run, config, manifest, prepared.n_ticks, stack)
        if prepared.plan_error is not None:
            result = run_prepared(prepared, observer)
            run.event("planner_failure", failure=result.failure.to_json() if result.failure else None)
        else:
            with interruptible():
                result = run_prepared(prepared, observer)
    status = RunStatus.DONE
    if result.interrupted is not None:
        status = RunStatus.INTERRUPTED
        run.event("interrupted", signal=result.interrupted, time=observer.last_time if observer else None)
    elif result.failure is not None:
        status = RunStatus.FAILED
    with uninterrupted():
        metrics = _finish(run, resolved, result, status, wall0)
    failure = None if metrics["failure"] is None else Failure.from_json(metrics["failure"])
    return WalkResult(metrics, config.out, status, failure, resolved.hash, result)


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
    add_perturbation_arguments(p)
    p.add_argument(
        "--lateral-replan",
        type=float,
        default=0.0,
        metavar="GAIN",
        help="replan lateral footholds from the measured CoM state (controllers.step_adjust): 0 off, 1 the full "
        f"Eq. 18 correction, at most {MAX_REPLAN_GAIN:g}",
    )
    p.add_argument(
        "--sagittal-replan",
        type=float,
        default=0.0,
        metavar="GAIN",
        help="replan sagittal footholds from the measured CoM state (the next apex velocity restored after a "
        f"push): 0 off, 1 the full correction, at most {MAX_REPLAN_GAIN:g}",
    )
    p.add_argument(
        "--retime",
        type=float,
        default=0.0,
        metavar="K",
        help="re-time the plan's clock from the measured sagittal CoM (controllers.clock), gain in 1/s: 0 off "
        "(the simulation clock), e.g. 5",
    )
    p.add_argument(
        "--qp-fallback",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="solve a failed QP tick again (controllers.qp_fallback: DAQP exactly, then with the stance rows "
        "relaxed; the default); --no-qp-fallback holds the last torques instead",
    )
    p.add_argument(
        "--dynamic-filter",
        type=int,
        default=0,
        metavar="PASSES",
        help="correct the plan's CoM so that the whole body's ZMP, not the point mass's, is on the plan's pivot "
        f"(controllers.dynamic_filter), with PASSES IK passes along it: 0 off, at most {MAX_PASSES}",
    )
    p.add_argument(
        "--corner-sensing",
        action="store_true",
        help="in double support, push a flat stance foot only on the sole corners that touch (their contact "
        "switches closed): no rocking of a four-corner sole on uneven ground",
    )
    p.add_argument("--tail", type=float, default=TAIL, help="s simulated after the plan ends")
    p.add_argument("--no-progress", action="store_true")
    return p


def add_perturbation_arguments(p: argparse.ArgumentParser) -> None:
    """The perturbation options (:mod:`experiments.perturbations`) of ``walk`` and ``sweep``."""
    g = p.add_argument_group("perturbations (unknown to the planner and the controller)")
    g.add_argument("--push", action="append", default=[], metavar="T:DVX:DVY", help="velocity change at time T")
    g.add_argument(
        "--push-phase",
        action="append",
        default=[],
        metavar="STEP:FRACTION:DVX:DVY",
        help="velocity change at FRACTION of step STEP's single support",
    )
    g.add_argument("--mass-error", type=float, default=0.0, metavar="F", help="simulated masses x (1 + F)")
    g.add_argument("--com-offset", type=float, default=0.0, metavar="DX", help="simulated torso CoM moved DX m forward")
    g.add_argument("--torque-scale", type=float, default=1.0, metavar="S", help="simulated actuator limits x S")
    g.add_argument(
        "--sensor-noise", type=float, default=0.0, metavar="SIGMA", help="noise on the state read, rad (10x on rates)"
    )
    g.add_argument("--delay", type=int, default=0, metavar="K", help="ticks between computing and applying torques")
    g.add_argument(
        "--terrain-noise", type=float, default=0.0, metavar="M", help="heightfield noise std unknown to the planner"
    )
    g.add_argument(
        "--terrain-correlation", type=float, default=NOISE_CORRELATION, metavar="L", help="its smoothing length, m"
    )


def perturbations_from_args(args: argparse.Namespace) -> Perturbations:
    """The :class:`Perturbations` of parsed arguments.

    Raises:
        experiments.errors.ConfigError: a malformed or out-of-range value.
    """
    pushes = tuple(parse_push(t) for t in args.push) + tuple(parse_push_phase(t) for t in args.push_phase)
    return Perturbations(
        pushes=pushes,
        mass_error=args.mass_error,
        com_offset=args.com_offset,
        torque_scale=args.torque_scale,
        sensor_noise=args.sensor_noise,
        delay=args.delay,
        terrain_noise=args.terrain_noise,
        terrain_correlation=args.terrain_correlation,
    )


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
        f"QP failures {m.get('qp_failures')} (fallback ticks {m.get('qp_fallback_ticks')}, relaxed "
        f"{m.get('qp_relaxed_ticks')}, stance slack max {fmt(m.get('qp_stance_slack_max'))}), "
        f"solve median {fmt(m.get('qp_solve_time_median'), 1e6, ' us')}, "
        f"p99 {fmt(m.get('qp_solve_time_p99'), 1e6, ' us')}; real-time factor {fmt(m.get('real_time_factor'))}",
    ]
    return "\n".join(lines)


CONTROLLER_FLAGS = ("lateral_replan", "sagittal_replan", "retime", "qp_fallback", "corner_sensing", "dynamic_filter")
"""The whole-body controller settings ``walk`` has an option for (``--lateral-replan`` ...)."""


def controller_from_args(args: argparse.Namespace) -> WBCConfig:
    """The whole-body controller's settings of parsed arguments (the defaults but ``--lateral-replan``,
    ``--sagittal-replan``, ``--retime``, ``--qp-fallback``, ``--corner-sensing`` and
    ``--dynamic-filter``).

    Raises:
        experiments.errors.ConfigError: a gain out of range, or options that exclude each other
            (``WBCConfig``'s own checks, with its message and hint).
    """
    try:
        return WBCConfig(
            lateral_replan=float(getattr(args, "lateral_replan", 0.0)),
            sagittal_replan=float(getattr(args, "sagittal_replan", 0.0)),
            retime=float(getattr(args, "retime", 0.0)),
            qp_fallback=int(getattr(args, "qp_fallback", True)),
            corner_sensing=int(getattr(args, "corner_sensing", False)),
            dynamic_filter=int(getattr(args, "dynamic_filter", 0)),
        )
    except ValueError as exc:
        message = str(exc)
        for name in CONTROLLER_FLAGS:  # name the option the user typed
            flag = f"--{name.replace('_', '-')}"
            message = re.sub(rf"(?<![.\w]){name}\b", flag, message)
            message = message.replace(f"WBCConfig.{name}", f"{flag} (WBCConfig.{name})")
        raise ConfigError(f"controller options: {message}") from None


def config_from_args(args: argparse.Namespace) -> WalkConfig:
    """The :class:`WalkConfig` of parsed arguments.

    Raises:
        planner.SpecError: a malformed ``--set``.
        experiments.errors.ConfigError: a value out of range.
    """
    episode = EpisodeConfig(
        preset=args.preset,
        spec_path=Path(args.spec) if args.spec else None,
        seed=args.seed,
        overrides=parse_sets(args.set),
        robot=args.robot,
        tail=args.tail,
        perturbations=perturbations_from_args(args),
        controller=controller_from_args(args),
    )
    return WalkConfig(
        out=Path(args.out), episode=episode, video=args.video, progress=not args.no_progress, force=args.force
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
