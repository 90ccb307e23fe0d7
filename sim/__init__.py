"""footplace simulation layer: terrain (exact solids, or a heightfield with noise), scene
composition, a guarded simulator, per-step measurement and offscreen rendering on MuJoCo. The
robot's facts (ids, sole, stance solver) come from :mod:`models`.

Importing :mod:`sim` sets ``MUJOCO_GL=egl`` when there is no display and ``MUJOCO_GL`` is unset,
because MuJoCo picks its OpenGL backend once, when ``mujoco`` is first imported. Import ``sim``
before ``mujoco`` (or set ``MUJOCO_GL`` yourself) for headless rendering.

    >>> import planner, sim
    >>> plan = planner.plan(planner.presets.build_preset("flat"))      # doctest: +SKIP
    >>> scene = sim.build_scene(plan)                                  # doctest: +SKIP
    >>> simulator = sim.Simulator(scene)                               # doctest: +SKIP
"""

import os

if not os.environ.get("MUJOCO_GL") and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

from sim.errors import (
    ControlError,
    RenderError,
    RiserTooClose,
    SceneError,
    SimError,
    SimulationDiverged,
    TerrainError,
)
from sim.hold import JointHold, static_torques
from sim.measure import Contacts, FootMeasurement, Measurement, Meter, MeterConfig
from sim.render import Recorder, RenderConfig, SceneRenderer, VideoWriter
from sim.scene import Scene, add_terrain, build_scene
from sim.simulator import Simulator
from sim.terrain import DEFAULT_CELL, Heightfield, HeightNoise, check_footholds, plan_bounds, rasterize

__all__ = [
    "DEFAULT_CELL",
    "Contacts",
    "ControlError",
    "FootMeasurement",
    "HeightNoise",
    "Heightfield",
    "JointHold",
    "Measurement",
    "Meter",
    "MeterConfig",
    "Recorder",
    "RenderConfig",
    "RenderError",
    "RiserTooClose",
    "Scene",
    "SceneError",
    "SceneRenderer",
    "SimError",
    "SimulationDiverged",
    "Simulator",
    "TerrainError",
    "VideoWriter",
    "add_terrain",
    "build_scene",
    "check_footholds",
    "plan_bounds",
    "rasterize",
    "static_torques",
]
