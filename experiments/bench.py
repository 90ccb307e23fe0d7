"""``python -m experiments.bench``: closed-loop timing of a 10-step walk on the ``slope`` preset.

Prints the median and p99 QP solve time, the time of one whole control tick (the controller's
``compute``: kinematics, contact sensing, QP assembly, OSQP update and solve, torques), the
closed-loop real-time factor with the controller at 1 kHz (controller + guarded ``mj_step``), the
same with the experiment's per-tick measurement and logging, and as the baseline the physics
alone (guarded ``mj_step`` with constant torques) in the same process, with the ratios.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import planner
from experiments.config import EpisodeConfig
from experiments.episode import Episode, Observer, controller_on, drive, prepare, tracked
from experiments.errors import ExperimentError
from experiments.exits import exit_for
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT
from planner import exitcodes
from planner.spec import parse_sets
from sim.simulator import Simulator

TARGET_RTF = 2.0  # real-time factor the closed loop is held to on this 2-core machine


def _percentile(a: Sequence[float], q: float) -> float:
    return float(np.percentile(np.asarray(a), q))


def run(
    preset: str = "slope",
    n_steps: int = 10,
    overrides: dict[str, str] | None = None,
    robot: str | os.PathLike[str] = DEFAULT_ROBOT,
) -> int:
    """Run the benchmark and print its figures; returns 1 if the walk failed, else 0.

    Raises:
        planner.SpecError: a bad preset or override.
        models.RobotError: a bad robot.
    """
    config = EpisodeConfig(
        preset=preset, overrides={"n_steps": str(n_steps), **(overrides or {})}, robot=Path(robot), tail=0.0
    )
    prepared = prepare(config)
    if prepared.plan is None:
        assert prepared.plan_error is not None
        raise prepared.plan_error
    plan = prepared.plan
    episode = Episode(prepared)
    t0 = time.perf_counter()
    tracking = tracked(episode)
    controller = controller_on(episode, tracking)
    ik_time = time.perf_counter() - t0
    scene, data = episode.plant, episode.data
    n = int(plan.duration / scene.model.opt.timestep)

    # baseline: the physics alone, constant torques (the stance hold), guarded stepping
    scene.reset()
    stepper = Simulator(scene)
    data.ctrl[:] = scene.robot.stand_ctrl
    t0 = time.perf_counter()
    for _ in range(n):
        stepper.step()
    physics = time.perf_counter() - t0

    # the controller and the physics alone (no measurement, no log), on the episode's stepper
    scene.reset()
    ticks, solves = [], []
    t0 = time.perf_counter()
    for _ in range(n):
        tick = controller.compute(episode.observed())
        episode.step(tick.torque, measure=False)
        ticks.append(tick.tick_time)
        solves.append(tick.qp.solve_time)
        if controller.failed:
            break
    control = time.perf_counter() - t0
    failed = controller.failed

    # the whole episode as experiments.walk runs it (measurement, log, events), the same IK
    episode.reset()
    clock: list[float] = []
    failure = drive(episode, controller_on(episode, tracking), Observer(), clock)
    full = clock[0]
    sim_time = n * scene.model.opt.timestep
    rtf, rtf_full, rtf_physics = sim_time / control, sim_time / full, sim_time / physics
    med = statistics.median
    verdict = "met" if rtf >= TARGET_RTF else "NOT met"
    lines = [
        f"closed loop on preset '{preset}' ({len(plan.steps)} steps, {sim_time:.2f} s simulated at 1 kHz; "
        f"IK and controller set-up {ik_time:.2f} s)",
        f"  QP solve (OSQP): median {med(solves) * 1e6:.0f} us, p99 {_percentile(solves, 99) * 1e6:.0f} us",
        f"  whole control tick (compute): median {med(ticks) * 1e6:.0f} us, p99 {_percentile(ticks, 99) * 1e6:.0f} us",
        f"  real-time factor, controller + physics: {rtf:.2f} (target >= {TARGET_RTF:g}: {verdict})",
        f"  real-time factor, the whole episode (experiments.episode's loop: IK excluded, "
        f"measurement and logging included): {rtf_full:.2f}",
        f"  baseline, physics alone (guarded mj_step, constant torques): {rtf_physics:.1f}; "
        f"ratio controller+physics / physics {rtf / rtf_physics:.3f}",
    ]
    print("\n".join(lines))
    if failed or failure is not None:
        print("  the walk FAILED during the benchmark: the figures cover the ticks before the failure")
        return 1
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit codes as every command's (:mod:`planner.exitcodes`): 1 if the walk failed."""
    p = argparse.ArgumentParser(prog="python -m experiments.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--preset", default="slope")
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--robot", default=str(DEFAULT_ROBOT), metavar="PATH", help="robot folder or scene XML")
    args = p.parse_args(argv)
    try:
        return run(args.preset, args.steps, parse_sets(args.set), args.robot)
    except (planner.PlannerError, RobotError, ExperimentError) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
