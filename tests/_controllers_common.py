"""Shared, cached inputs of the controller tests: the flat scene, a short plan of the default
``flat`` preset (only fewer steps), its IK.
"""

from __future__ import annotations

import functools
from pathlib import Path

import mujoco

import planner
from controllers.ik import JointTrajectory, solve_plan
from controllers.wbc import WholeBodyController
from planner.presets import build_preset

SCENE = Path(__file__).resolve().parent.parent / "models" / "biped" / "scene.xml"


@functools.cache
def flat_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE))


@functools.cache
def walkable_plan(n_steps: int = 3) -> planner.Plan:
    return planner.plan(build_preset("flat", overrides={"n_steps": str(n_steps)}))


@functools.cache
def walkable_trajectory(n_steps: int = 3) -> JointTrajectory:
    return solve_plan(flat_model(), walkable_plan(n_steps))


def standing_on(p: planner.Plan) -> tuple[mujoco.MjModel, mujoco.MjData, WholeBodyController]:
    """The biped's flat scene (the cached :func:`flat_model`) at the first pose of plan ``p``'s IK,
    and a controller on it."""
    model = flat_model()
    jt = solve_plan(model, p)
    data = mujoco.MjData(model)
    data.qpos[:] = jt.q[0]
    mujoco.mj_forward(model, data)
    return model, data, WholeBodyController(model, p, jt)
