"""Measurements behind the simulation layer's figures: stepping throughput, the cost of one
:meth:`sim.measure.Meter.sample`, sole drop tests per cell size and contact creep.

``python -m sim bench | cells | creep`` prints them (see :mod:`sim.__main__`). Nothing here is
asserted in tests: timings depend on the machine.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import mujoco
import numpy as np

import planner
from models.robot import DEFAULT_ROBOT, describe_robot, robot_scene
from planner.presets import build_preset, preset_names
from sim.hold import JointHold
from sim.measure import Meter
from sim.probe import drop_sole
from sim.scene import Scene, build_scene
from sim.simulator import Simulator
from sim.terrain import rasterize

BENCH_DURATION = 2.0  # [s] simulated per bench scene
CELLS = (0.01, 0.02, 0.025, 0.05, 0.1)  # [m] cell sizes of the drop study
DROP_MARGIN = 1.0  # [m] of terrain around the foothold in the drop study
CREEP_DURATION = 2.0  # [s] simulated per creep run
CREEP_SETTLE = 0.5  # [s] creep is taken after this much


@dataclass(frozen=True)
class StepBench:
    """Stepping throughput of one scene.

    Attributes:
        name: what was stepped.
        steps: number of steps.
        step_seconds: wall time of the bare ``mj_step`` calls (ctrl replayed), in [s].
        loop_seconds: wall time of the whole loop (PD hold, guarded step), in [s].
        timestep: the model's timestep, in [s].
        contacts: mean number of contacts.
        guarded: whether the loop stepped through :class:`Simulator`.
    """

    name: str
    steps: int
    step_seconds: float
    loop_seconds: float
    timestep: float
    contacts: float
    guarded: bool = True

    def line(self) -> str:
        """One printed line."""
        rate = self.steps / self.step_seconds
        return (
            f"{self.name:34s} mj_step {rate / 1e3:6.1f} k steps/s ({1e6 / rate:5.1f} us, {rate * self.timestep:5.1f}x "
            f"real time); loop with PD hold{' + guard' if self.guarded else '        '} "
            f"{self.steps * self.timestep / self.loop_seconds:5.1f}x real time; "
            f"{self.contacts:.1f} contacts"
        )


def _replay(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray, ctrls: list[np.ndarray]) -> float:
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    start = time.perf_counter()
    for ctrl in ctrls:
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def bench_plane(duration: float = BENCH_DURATION) -> StepBench:
    """The biped on the plane of ``scene.xml`` at its ``stand`` keyframe, PD hold around it with the
    keyframe's gravity-hold ctrl as feed-forward.
    """
    model = mujoco.MjModel.from_xml_path(str(robot_scene(DEFAULT_ROBOT)))
    data = mujoco.MjData(model)
    robot = describe_robot(model)
    mujoco.mj_resetDataKeyframe(model, data, robot.stand_key)
    mujoco.mj_forward(model, data)
    a = robot.actuators
    hold = JointHold(np.array(data.qpos[a.qpos]), np.array(robot.stand_ctrl), a.qpos, a.dof, a.ctrl_range)
    state = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
    n = round(duration / model.opt.timestep)
    ctrls, contacts = [], 0
    start = time.perf_counter()
    for _ in range(n):
        ctrl = hold(data)
        if not np.all(np.isfinite(ctrl)):
            raise RuntimeError("non-finite hold torque")  # cannot happen; keeps the loop honest
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data)
        ctrls.append(ctrl)
        contacts += data.ncon
    loop = time.perf_counter() - start
    step = _replay(model, data, state, ctrls)
    return StepBench("plane (scene.xml, stand)", n, step, loop, model.opt.timestep, contacts / n, guarded=False)


def standing_scene(preset: str, heightfield: bool = False) -> Scene:
    """A scene of ``preset`` with its default parameters (every preset's start stance is standable),
    on exact solids or on its heightfield.
    """
    plan = planner.plan(build_preset(preset))
    return build_scene(plan, heightfield=heightfield)


def bench_scene(scene: Scene, name: str, duration: float = BENCH_DURATION) -> StepBench:
    """A scene at its start stance under the static PD hold, stepped through :class:`Simulator`."""
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    sim = Simulator(scene)
    n = round(duration / scene.model.opt.timestep)
    ctrls, contacts = [], 0
    start = time.perf_counter()
    for _ in range(n):
        ctrl = hold(scene.data)
        sim.step(ctrl)
        ctrls.append(ctrl)
        contacts += scene.data.ncon
    loop = time.perf_counter() - start
    step = _replay(scene.model, scene.data, np.asarray(scene.initial_state), ctrls)
    scene.reset()
    return StepBench(name, n, step, loop, scene.model.opt.timestep, contacts / n)


def bench_measure(scene: Scene, samples: int = 2000) -> tuple[float, float]:
    """Median and 99th percentile wall time of one ``Meter.sample``, in [s], while the scene is
    stepped under the hold (each sample after a step, so caches are as in a control loop).
    """
    hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
    sim = Simulator(scene)
    meter = Meter.for_scene(scene)
    times = []
    for _ in range(samples):
        sim.step(hold(scene.data))
        start = time.perf_counter()
        meter.sample(scene.data)
        times.append(time.perf_counter() - start)
    scene.reset()
    return float(np.median(times)), float(np.percentile(times, 99))


def run_bench(duration: float = BENCH_DURATION) -> Iterator[str]:
    """The lines ``python -m sim bench`` prints."""
    yield bench_plane(duration).line()
    for preset in ("flat", "inclined"):
        for heightfield in (False, True):
            scene = standing_scene(preset, heightfield)
            kind = f"hfield {scene.heightfield.cell:g} m" if scene.heightfield is not None else "solids"
            yield bench_scene(scene, f"{preset} preset ({kind})", duration).line()
            median, p99 = bench_measure(scene)
            yield (
                f"{'  Meter.sample on ' + preset + ' ' + kind.split(maxsplit=1)[0]:34s} {median * 1e6:.1f} us median, "
                f"{p99 * 1e6:.1f} us p99 ({scene.data.ncon} contacts)"
            )


def run_cells(cells: Iterable[float] = CELLS) -> Iterator[str]:
    """Sole drop tests per cell size at the first step's foothold of every preset (default parameters)."""
    for cell in cells:
        worst, ncon, creep, cost = 0.0, 0, 0.0, []
        for name in preset_names():
            plan = planner.plan(build_preset(name))
            f = plan.footholds[1]
            bounds = (f.position[0], f.position[0], f.position[1], f.position[1])
            hf = rasterize(plan.terrain, cell=cell, margin=DROP_MARGIN, bounds=bounds)
            r = drop_sole(hf, plan.terrain, plan.terrain.friction, f.position, f.quat)
            if abs(r.settle_error) > abs(worst):
                worst = r.settle_error
            ncon, creep = max(ncon, r.max_contacts), max(creep, r.creep_speed)
            cost.append(r.step_time)
        yield (
            f"cell {cell:5.3f} m: worst settle error {worst * 1e3:+.4f} mm, max contacts {ncon:2d}, "
            f"max creep {creep * 1e6:5.2f} um/s, mj_step {np.mean(cost) * 1e6:5.1f} us"
        )


def run_creep(duration: float = CREEP_DURATION) -> Iterator[str]:
    """Creep of a rigid sole (drop probe) and of the standing robot under the PD hold, per preset."""
    for name in preset_names():
        plan = planner.plan(build_preset(name))
        f = plan.footholds[1]
        bounds = (f.position[0], f.position[0], f.position[1], f.position[1])
        hf = rasterize(plan.terrain, margin=DROP_MARGIN, bounds=bounds)
        probe = drop_sole(hf, plan.terrain, plan.terrain.friction, f.position, f.quat).creep_speed
        scene = standing_scene(name)
        hold = JointHold.at_current_pose(scene.model, scene.data, scene.robot)
        sim = Simulator(scene)
        meter = Meter.for_scene(scene)
        settle = round(CREEP_SETTLE / scene.model.opt.timestep)
        early, late, distance = 0.0, 0.0, 0.0
        for k in range(round(duration / scene.model.opt.timestep)):
            sim.step(hold(scene.data))
            m = meter.sample(scene.data)
            speed = max(foot.slip_speed for foot in m.feet.values() if foot.loaded)
            if k < settle:
                early = max(early, speed)
            else:
                late = max(late, speed)
            distance = max(foot.slip_distance for foot in m.feet.values())
        yield (
            f"{name:12s} rigid sole {probe * 1e6:6.2f} um/s; standing robot {early * 1e3:6.3f} mm/s in the first "
            f"{CREEP_SETTLE:g} s, {late * 1e3:6.3f} mm/s after, {distance * 1e3:.3f} mm slid in {duration:g} s"
        )
