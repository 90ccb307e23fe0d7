"""``python -m experiments.walk``: plan -> IK -> whole-body QP + MuJoCo -> log -> metrics.

    python -m experiments.walk --preset slope [--seed N] [--set KEY=VALUE ...] --out DIR [--video]
    python -m experiments.walk --spec FILE --out DIR [--video]

Writes into DIR, as the run goes (a crash leaves a usable partial record marked as failed):

* ``manifest.json`` first (resolved spec, seed, git commit, package versions, machine, MuJoCo
  options), ``plan.json``, ``events.jsonl`` (touchdowns, apex crossings, failures; flushed as they
  happen), ``status.json`` (``running`` -> ``done`` | ``failed`` | ``interrupted``, written last);
* ``log.npz`` (every tick: planned and simulated CoM and feet, contact wrenches, CoP, margins, slip,
  QP statistics), rewritten every ``FLUSH_PERIOD`` s of simulated time and at the end;
* ``metrics.json`` (the fixed keys of :mod:`experiments.metrics`), plots (``plots/*.png``), and with
  ``--video`` ``walk.mp4`` (a partial video is kept as ``walk.partial.mp4`` if the run fails).

Exit codes: 0 the walk met no failure (see metrics.json for how well it went), 1 the walk failed
(fell, controller failure, divergence, unreachable plan), 2 bad arguments or spec, 130 interrupted.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import traceback
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import planner
from controllers.errors import ControllerError
from controllers.ik import solve_plan
from controllers.wbc import WBCConfig, WholeBodyController
from experiments.errors import ConfigError, ExperimentError
from experiments.manifest import build_manifest, sha256_bytes
from experiments.metrics import compute_metrics
from experiments.progress import Progress
from experiments.rundir import (
    STATUS_DONE,
    STATUS_FAILED,
    STATUS_INTERRUPTED,
    STATUS_RUNNING,
    Interrupted,
    RunDir,
    interruptible,
    write_json,
    write_npz,
)
from experiments.walklog import EventDetector, TickLog
from planner.presets import build_preset
from planner.spec import spec_to_dict
from sim.errors import SimError
from sim.measure import Meter
from sim.render import Recorder
from sim.scene import Scene, build_scene
from sim.simulator import Simulator
from sim.terrain import HeightNoise

FLUSH_PERIOD = 2.0  # s of simulated time between partial writes of log.npz
TAIL = 0.5  # s simulated after the plan's end (standing still)
FALL_PELVIS_HEIGHT = 0.55  # m of pelvis above the lower sole: below it the robot fell
FALL_TILT_DEG = 45.0  # torso tilt beyond which the robot fell
FALL_TILT = math.radians(FALL_TILT_DEG)
EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
NOISE_CORRELATION = 0.1  # m, smoothing length of the terrain noise
MAX_NOISE = 0.05  # m
NOISE_STREAM = 1  # spawn key of the terrain-noise stream under the run's seed


@dataclass(frozen=True)
class WalkConfig:
    """One walk.

    Attributes:
        out: the run directory.
        preset: a preset name, or ``None`` with ``spec_path``.
        spec_path: a step spec file, or ``None`` with ``preset``.
        seed: the preset's seed (and of any terrain noise).
        overrides: ``KEY=VALUE`` preset parameters or spec paths.
        video: also render ``walk.mp4``.
        terrain_noise: standard deviation of heightfield noise the planner does not know about, m
            (0: none), spatially correlated over ``NOISE_CORRELATION`` and drawn from ``seed``.
        tail: simulated time after the plan's end, s.
        controller: the whole-body controller's settings.
        progress: draw a progress bar on a terminal.
    """

    out: Path
    preset: str | None = None
    spec_path: Path | None = None
    seed: int = 0
    overrides: Mapping[str, str] = field(default_factory=dict)
    video: bool = False
    terrain_noise: float = 0.0
    tail: float = TAIL
    controller: WBCConfig = field(default_factory=WBCConfig)
    progress: bool = True

    def __post_init__(self) -> None:
        if (self.preset is None) == (self.spec_path is None):
            raise ConfigError("give exactly one of --preset NAME or --spec FILE")
        if not (math.isfinite(self.tail) and self.tail >= 0):
            raise ConfigError(f"tail: expected a finite number >= 0 s, got {self.tail!r}")
        if not (math.isfinite(self.terrain_noise) and 0 <= self.terrain_noise <= MAX_NOISE):
            raise ConfigError(f"terrain_noise: expected a number in [0, {MAX_NOISE}] m, got {self.terrain_noise!r}")


@dataclass(frozen=True)
class WalkResult:
    """What a walk produced: its metrics and where its files are."""

    metrics: dict[str, Any]
    out: Path
    status: str


def load_spec(config: WalkConfig) -> tuple[planner.GaitSpec, bytes | None]:
    """The spec of a walk (and the spec file's bytes, for the manifest)."""
    if config.preset is not None:
        return build_preset(config.preset, seed=config.seed, overrides=dict(config.overrides)), None
    assert config.spec_path is not None
    spec = planner.load_spec(config.spec_path)
    if config.overrides:
        spec = planner.spec_from_dict(
            planner.spec.apply_overrides(spec_to_dict(spec), dict(config.overrides), _raise_problem),
            source=str(config.spec_path),
        )
    return spec, Path(config.spec_path).read_bytes()


def _raise_problem(p: planner.SpecProblem) -> None:
    raise planner.SpecError([p])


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


def _fell(scene: Scene, data: mujoco.MjData) -> str | None:
    """Why the robot counts as fallen (pelvis too low above its lower sole, or torso tilted), or None."""
    base = min(float(data.site_xpos[scene.ids.feet[s].site][2]) for s in scene.ids.feet)
    height = float(data.qpos[2]) - base
    if height < FALL_PELVIS_HEIGHT:
        return (
            f"fell: pelvis {height:.3f} m above the lower sole at t = {data.time:.3f} s (limit {FALL_PELVIS_HEIGHT} m)"
        )
    tilt = math.acos(max(-1.0, min(1.0, float(data.xmat[scene.ids.torso_body][8]))))
    if tilt > FALL_TILT:
        return (
            f"fell: torso tilted {math.degrees(tilt):.1f} deg at t = {data.time:.3f} s (limit {FALL_TILT_DEG:.0f} deg)"
        )
    return None


def run_walk(config: WalkConfig) -> WalkResult:
    """Run one walk (see the module docstring). Failures of the walk are results, not exceptions.

    Raises:
        planner.SpecError: the spec or an override is invalid (nothing is written but the error).
        experiments.errors.ExperimentError: the output directory cannot be used.
    """
    spec, spec_bytes = load_spec(config)
    run = RunDir(config.out)
    run.set_status(STATUS_RUNNING)
    manifest = build_manifest(
        {
            "walk": {
                "preset": config.preset,
                "spec_path": str(config.spec_path) if config.spec_path else None,
                "overrides": dict(config.overrides),
                "video": config.video,
                "tail": config.tail,
                "terrain_noise": config.terrain_noise,
            },
            "spec": spec_to_dict(spec),
        },
        seed=config.seed,
        extra={
            "spec_file_sha256": sha256_bytes(spec_bytes) if spec_bytes else None,
            "spec_file": spec_bytes.decode() if spec_bytes else None,
        },
    )
    write_json(run.file("manifest.json"), manifest)
    wall0 = time.perf_counter()
    failure: str | None = None
    fell = False
    status = STATUS_DONE
    plan_obj: planner.Plan | None = None
    log: TickLog | None = None
    detector: EventDetector | None = None
    loop_wall = 0.0
    try:
        with interruptible():
            try:
                plan_obj = planner.plan(spec)
            except planner.PlanError as exc:
                if exc.partial is not None:
                    run.file("plan.json").write_text(exc.partial.to_json())
                raise
            run.file("plan.json").write_text(plan_obj.to_json())
            noise = HeightNoise(config.terrain_noise, NOISE_CORRELATION) if config.terrain_noise > 0 else None
            rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(NOISE_STREAM,)))
            scene = build_scene(plan_obj, noise=noise, rng=rng)
            manifest["mujoco_options"] = mujoco_options(scene.model)
            manifest["robot_mass"] = scene.mass
            write_json(run.file("manifest.json"), manifest)
            # The walk starts in the scene's own start state (its stance, lowered so that every sole
            # contact exists at t = 0); the IK trajectory starts from that configuration.
            jt = solve_plan(scene.model, plan_obj, q_start=scene.data.qpos)
            data = scene.data
            controller = WholeBodyController(
                scene.model, plan_obj, jt, config.controller, friction=plan_obj.terrain.friction
            )
            simulator = Simulator(scene)
            meter = Meter.for_scene(scene)
            dt = scene.model.opt.timestep
            n_ticks = math.ceil((plan_obj.duration + config.tail) / dt)
            log = TickLog(n_ticks, plan_obj)
            detector = EventDetector(plan_obj)
            sites = {s: scene.ids.feet[s].site for s in scene.ids.feet}
            progress = Progress(n_ticks * dt, config.out.name, enabled=None if config.progress else False)
            next_flush = FLUSH_PERIOD
            with ExitStack() as stack:
                recorder = stack.enter_context(Recorder(scene, run.file("walk.mp4"))) if config.video else None
                loop0 = time.perf_counter()
                for _ in range(n_ticks):
                    tick = controller.compute(data)
                    if controller.failed:
                        failure = f"controller failure at t = {data.time:.3f} s: {controller.failure}"
                        run.event("controller_failure", time=data.time, reason=controller.failure)
                        break
                    simulator.step(tick.torque)
                    m = meter.sample(data)
                    log.record(tick, m, data, sites, scene.ids.torso_body)
                    for text in detector.update(float(data.time), m, {s: data.site_xpos[i] for s, i in sites.items()}):
                        run.event("walk", time=float(data.time), text=text)
                    if not tick.qp.success:
                        run.event("qp_failure", time=float(data.time), status=tick.qp.status, mode=tick.mode)
                    reason = _fell(scene, data)
                    if reason is not None:
                        failure, fell = reason, True
                        run.event("fell", time=float(data.time), reason=reason)
                        break
                    if recorder is not None:
                        recorder.capture(data)
                    if data.time >= next_flush:
                        write_npz(run.file("log.npz"), log.view(), compress=False)
                        next_flush += FLUSH_PERIOD
                    progress.update(float(data.time))
                loop_wall = time.perf_counter() - loop0
            progress.close()
    except Interrupted as exc:
        failure, status = f"interrupted ({exc})", STATUS_INTERRUPTED
    except planner.PlanError as exc:
        failure = f"planner: {exc}"
    except ControllerError as exc:
        failure = f"controller: {exc}"
    except SimError as exc:
        failure = f"simulation: {exc}"
    except ExperimentError as exc:
        failure = f"experiment: {exc}"
    except Exception as exc:  # a bug: record it with its traceback rather than lose the run
        run.file("traceback.txt").write_text(traceback.format_exc())
        failure = f"internal error: {type(exc).__name__}: {exc} (traceback in {run.file('traceback.txt')})"
        run.event("internal_error", error=failure)
    if failure is not None and status == STATUS_DONE:
        status = STATUS_FAILED
    metrics: dict[str, Any] = {"fell": fell, "failure": failure, "wall_time": time.perf_counter() - wall0}
    if plan_obj is not None and log is not None and detector is not None and log.n > 0:
        arrays = log.view()
        write_npz(run.file("log.npz"), arrays)
        metrics = compute_metrics(
            plan_obj,
            arrays,
            detector.events.touchdowns,
            detector.events.apexes,
            fell=fell,
            failure=failure,
            wall_time=loop_wall,
        )
        try:
            from experiments.plots import plot_walk  # noqa: PLC0415 (matplotlib only when needed)

            plot_walk(plan_obj, arrays, run.file("plots"))
        except (ValueError, RuntimeError) as exc:
            run.event("plot_error", error=str(exc))
    elif plan_obj is not None:
        metrics |= {"steps_planned": len(plan_obj.steps), "steps_completed": 0}
    write_json(run.file("metrics.json"), metrics)
    run.set_status(status, failure=failure)
    run.close()
    return WalkResult(metrics, config.out, status)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m experiments.walk``."""
    p = argparse.ArgumentParser(prog="python -m experiments.walk", description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help="a planner preset (python -m planner presets)")
    src.add_argument("--spec", help="a step spec file (TOML or JSON)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="preset parameter or spec field")
    p.add_argument("--out", required=True, help="run directory")
    p.add_argument("--video", action="store_true", help="render walk.mp4 (offscreen)")
    p.add_argument(
        "--terrain-noise", type=float, default=0.0, metavar="M", help="heightfield noise std unknown to the planner"
    )
    p.add_argument("--tail", type=float, default=TAIL, help="s simulated after the plan ends")
    p.add_argument("--no-progress", action="store_true")
    return p


def summary(metrics: Mapping[str, Any]) -> str:
    """A few lines of the headline metrics."""

    def fmt(v: Any, scale: float = 1.0, unit: str = "") -> str:
        return "n/a" if v is None else f"{v * scale:.3g}{unit}"

    m = metrics
    lines = [
        f"steps {m.get('steps_completed')}/{m.get('steps_planned')}, fell {m.get('fell')}, failure {m.get('failure')}",
        f"CoM error rms {fmt(m.get('com_error_rms'), 1e3, ' mm')}, max {fmt(m.get('com_error_max'), 1e3, ' mm')}; "
        f"landing error max {fmt(m.get('landing_error_max'), 1e3, ' mm')}",
        f"slip events {m.get('slip_events')} (max {fmt(m.get('slip_max_speed'), 1e3, ' mm/s')}); friction margin "
        f"p05 {fmt(m.get('friction_margin_p05'))}, min {fmt(m.get('friction_margin_min'))}, "
        f"QP min {fmt(m.get('friction_margin_qp_min'))}",
        f"QP failures {m.get('qp_failures')}, solve median {fmt(m.get('qp_solve_time_median'), 1e6, ' us')}, "
        f"p99 {fmt(m.get('qp_solve_time_p99'), 1e6, ' us')}; real-time factor {fmt(m.get('real_time_factor'))}",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = build_parser().parse_args(argv)
    from planner.cli import parse_sets  # noqa: PLC0415

    try:
        config = WalkConfig(
            out=Path(args.out),
            preset=args.preset,
            spec_path=Path(args.spec) if args.spec else None,
            seed=args.seed,
            overrides=parse_sets(args.set),
            video=args.video,
            terrain_noise=args.terrain_noise,
            tail=args.tail,
            progress=not args.no_progress,
        )
        result = run_walk(config)
    except planner.SpecError as exc:
        print(f"error: invalid spec: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ExperimentError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(summary(result.metrics))
    print(f"results in {result.out}")
    if result.status == STATUS_INTERRUPTED:
        return EXIT_INTERRUPTED
    return EXIT_OK if result.status == STATUS_DONE else EXIT_FAILED


if __name__ == "__main__":
    try:
        sys.exit(main())
    except BrokenPipeError:  # output piped into a closed reader (e.g. `| head`): the run itself is complete
        sys.stderr.close()
        sys.exit(EXIT_OK)
