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

import numpy as np

import planner
from controllers.ik import solve_plan
from controllers.wbc import WholeBodyController
from experiments.config import body_of
from experiments.exits import exit_for
from experiments.walklog import TickLog
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT, load_robot
from planner import exitcodes
from planner.presets import build_preset
from planner.spec import parse_sets
from sim.measure import Meter
from sim.scene import build_scene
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
    body = body_of(load_robot(robot))
    plan = planner.plan(build_preset(preset, overrides={"n_steps": str(n_steps), **(overrides or {})}, body=body))
    scene = build_scene(plan, robot=robot)
    t0 = time.perf_counter()
    jt = solve_plan(scene.model, plan, q_start=scene.data.qpos, robot=scene.robot)
    ik_time = time.perf_counter() - t0
    model, data = scene.model, scene.data
    n = int(plan.duration / model.opt.timestep)

    # baseline: the physics alone, constant torques (the stance hold), guarded stepping
    scene.reset()
    simulator = Simulator(scene)
    data.ctrl[:] = scene.robot.stand_ctrl
    t0 = time.perf_counter()
    for _ in range(n):
        simulator.step()
    physics = time.perf_counter() - t0

    def loop(measure: bool) -> tuple[float, list[float], list[float], bool]:
        scene.reset()
        controller = WholeBodyController(model, plan, jt, friction=plan.terrain.friction, robot=scene.robot)
        stepper = Simulator(scene)
        meter = Meter.for_scene(scene) if measure else None
        log = TickLog(n, plan) if measure else None
        sites = {s: foot.site for s, foot in scene.robot.feet.items()}
        ticks, solves = [], []
        t0 = time.perf_counter()
        for _ in range(n):
            tick = controller.compute(data)
            stepper.step(tick.torque)
            if meter is not None and log is not None:
                log.record(tick, meter.sample(data), data, sites, scene.robot.torso_body)
            ticks.append(tick.tick_time)
            solves.append(tick.qp.solve_time)
            if controller.failed:
                break
        return time.perf_counter() - t0, ticks, solves, controller.failed

    control, ticks, solves, failed = loop(measure=False)
    full, _, _, failed_full = loop(measure=True)
    sim_time = n * model.opt.timestep
    rtf, rtf_full, rtf_physics = sim_time / control, sim_time / full, sim_time / physics
    med = statistics.median
    verdict = "met" if rtf >= TARGET_RTF else "NOT met"
    lines = [
        f"closed loop on preset '{preset}' ({len(plan.steps)} steps, {sim_time:.2f} s simulated at 1 kHz; "
        f"IK {ik_time:.2f} s)",
        f"  QP solve (OSQP): median {med(solves) * 1e6:.0f} us, p99 {_percentile(solves, 99) * 1e6:.0f} us",
        f"  whole control tick (compute): median {med(ticks) * 1e6:.0f} us, p99 {_percentile(ticks, 99) * 1e6:.0f} us",
        f"  real-time factor, controller + physics: {rtf:.2f} (target >= {TARGET_RTF:g}: {verdict})",
        f"  real-time factor, + measurement and logging (python -m experiments.walk's loop): {rtf_full:.2f}",
        f"  baseline, physics alone (guarded mj_step, constant torques): {rtf_physics:.1f}; "
        f"ratio controller+physics / physics {rtf / rtf_physics:.3f}",
    ]
    print("\n".join(lines))
    if failed or failed_full:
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
    except (planner.PlannerError, RobotError) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code


if __name__ == "__main__":
    sys.exit(main())
