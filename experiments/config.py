"""A walk's configuration, resolved to everything that decides its result, and the hash of that.

:func:`resolve` turns an :class:`EpisodeConfig` (a preset or a spec file, overrides, seed, robot,
perturbations, controller settings) into the resolved spec and the robot's description, and
:attr:`Resolved.config` into the plain data that is hashed: the resolved spec (the preset's
output after the overrides, fitted to the robot), the seed, the perturbations
(:mod:`experiments.perturbations`), the tail, whether a video is rendered, the robot's MJCF as
MuJoCo reads it (``models.robot_digest``), every controller and IK setting, the versions of the
packages that change numbers, footplace's code (a hash of the source of its five packages, less
the report's, matrix's, sweep's and benchmark's own modules: a change to the docs, the tests or
the report's tables reuses runs, a change to the walk's code does not) and the CPU's SIMD flags
(MuJoCo is bitwise reproducible only within one instruction set). Two runs with the same
:attr:`Resolved.hash` give bitwise the same walk (a test holds this), so a finished run with that
hash can be reused; any other difference means re-running.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import planner
from controllers.ik import IKConfig
from controllers.wbc import WBCConfig
from experiments.errors import ConfigError
from experiments.manifest import cpu_info, package_versions
from experiments.perturbations import Perturbations
from experiments.records import to_jsonable
from models.robot import DEFAULT_ROBOT, RobotDescription, load_robot, robot_digest
from planner.body import Body
from planner.presets import MAX_SEED, build_preset
from planner.side import Side
from planner.spec import apply_overrides, spec_to_dict

RUN_FORMAT = "footplace.run/1"
TAIL = 0.5  # s simulated after the plan's end (standing still)
MAX_TAIL = 60.0  # s: a longer tail is refused (the walk's memory is also checked, experiments.budget)
RESULT_PACKAGES = ("footplace", "numpy", "scipy", "mujoco", "mink", "osqp", "qpsolvers", "daqp")
CODE_PACKAGES = ("planner", "models", "sim", "controllers", "experiments")
NOT_WALK_CODE = (
    "experiments/report.py",
    "experiments/matrix.py",
    "experiments/bench.py",
    "experiments/exits.py",
    "experiments/sweep.py",
    "experiments/sweep_summary.py",
    "experiments/executors.py",
    "experiments/trials.py",
    "experiments/robustness.py",
    "experiments/env.py",
    "experiments/heel_toe.py",
)
# the report's tables, the run matrix, the benchmark, the exit messages, the sweep's grid and
# summary, the dm_env face and the heel-to-toe matrix do not change a walk (the hash covers the
# resolved episode itself: a case's overrides and controller flags are in it)
_REPO = Path(__file__).resolve().parent.parent
BODY_ROUNDING = 6  # decimals (1 um) of the robot's dimensions handed to the presets (the MJCF's
# precision is 0.1 mm; rounding makes models/biped exactly planner.body.REFERENCE_BODY)


@dataclass(frozen=True)
class EpisodeConfig:
    """One episode: everything that decides a walk's physics (and so its hash).

    Attributes:
        preset: a preset name, or ``None`` with ``spec_path``.
        spec_path: a step spec file, or ``None`` with ``preset``.
        seed: the preset's seed (and of the terrain and sensor noise), in [0, 2^63 - 1].
        overrides: ``KEY=VALUE`` preset parameters or spec paths.
        robot: the robot: a folder under ``models/`` (or any folder or MJCF file following the
            naming contract of ``models/README.md``).
        tail: simulated time after the plan's end, s.
        controller: the whole-body controller's settings.
        ik: the offline IK's settings.
        perturbations: what the physics has that the plan and the controller do not know
            (pushes, model error, sensor noise, delay, terrain noise).
    """

    preset: str | None = None
    spec_path: Path | None = None
    seed: int = 0
    overrides: Mapping[str, str] = field(default_factory=dict)
    robot: Path = DEFAULT_ROBOT
    tail: float = TAIL
    controller: WBCConfig = field(default_factory=WBCConfig)
    ik: IKConfig = field(default_factory=IKConfig)
    perturbations: Perturbations = field(default_factory=Perturbations)

    def __post_init__(self) -> None:
        if (self.preset is None) == (self.spec_path is None):
            raise ConfigError("give exactly one of --preset NAME or --spec FILE")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise ConfigError(f"seed: expected an integer in [0, {MAX_SEED}], got {self.seed!r}")
        if not (math.isfinite(self.tail) and 0 <= self.tail <= MAX_TAIL):
            raise ConfigError(
                f"tail: expected a number in [0, {MAX_TAIL:g}] s, got {self.tail!r} "
                "(simulated standing after the plan ends; experiments.config.MAX_TAIL)"
            )
        if not isinstance(self.perturbations, Perturbations):
            raise ConfigError(f"perturbations: expected a Perturbations record, got {self.perturbations!r}")


@dataclass(frozen=True)
class WalkConfig:
    """One walk written to a run directory.

    Attributes:
        out: the run directory.
        episode: what is walked.
        video: also render ``walk.mp4``.
        progress: draw a progress bar on a terminal.
        force: replace an existing run directory (every file in it is removed first).
    """

    out: Path
    episode: EpisodeConfig
    video: bool = False
    progress: bool = True
    force: bool = False


@dataclass(frozen=True, eq=False)
class Resolved:
    """A walk's configuration resolved (module docstring).

    Attributes:
        episode: the configuration it was resolved from.
        video: whether a video is rendered (part of the hash: a run with a video is another run).
        spec: the step spec the planner gets.
        spec_bytes: the spec file's bytes (``None`` for a preset).
        robot: the robot's description (from its own scene, before the terrain is added).
        body: the robot's dimensions as the presets and the friction check use them.
        config: the plain data that is hashed.
        hash: its SHA-256, hex.
    """

    episode: EpisodeConfig
    video: bool
    spec: planner.GaitSpec
    spec_bytes: bytes | None
    robot: RobotDescription
    body: Body
    config: Mapping[str, Any]
    hash: str


def body_of(robot: RobotDescription) -> Body:
    """The robot's dimensions for the presets: its shorter leg and its left sole, rounded to 1 um."""
    sole = robot.feet[Side.LEFT].sole
    leg = robot.legs[Side.LEFT]
    ankle = robot.joint_range[robot.joint_names.index(f"{Side.LEFT.value}_ankle_pitch")]
    knee = robot.joint_range[robot.joint_names.index(f"{Side.LEFT.value}_knee")]
    return Body(
        leg_length=round(robot.leg_length, BODY_ROUNDING),
        sole_length=round(sole.length, BODY_ROUNDING),
        sole_width=round(sole.width, BODY_ROUNDING),
        thigh=round(leg.thigh, BODY_ROUNDING),
        shank=round(leg.shank, BODY_ROUNDING),
        ankle_height=round(leg.ankle_height, BODY_ROUNDING),
        ankle_x=round(leg.ankle_forward, BODY_ROUNDING),
        toe=round(float(np.mean(sole.toe[:, 0])), BODY_ROUNDING),
        heel=round(-float(np.mean(sole.heel[:, 0])), BODY_ROUNDING),
        hip_width=round(abs(float(leg.hip[1])), BODY_ROUNDING),
        com_above_hip=round(float(robot.stand_com_offset[2]), BODY_ROUNDING),
        com_ahead_of_hip=round(float(robot.stand_com_offset[0]), BODY_ROUNDING),
        dorsiflexion=round(-float(ankle[0]), BODY_ROUNDING),
        plantarflexion=round(float(ankle[1]), BODY_ROUNDING),
        knee_flexion=round(float(knee[1]), BODY_ROUNDING),
        thigh_mass=round(float(leg.masses[0]) / robot.total_mass, BODY_ROUNDING),
        shank_mass=round(float(leg.masses[1]) / robot.total_mass, BODY_ROUNDING),
        foot_mass=round(float(leg.masses[2]) / robot.total_mass, BODY_ROUNDING),
        thigh_com=round(leg.thigh_com, BODY_ROUNDING),
        shank_com=round(leg.shank_com, BODY_ROUNDING),
        foot_com_x=round(float(leg.foot_com[0]), BODY_ROUNDING),
        foot_com_z=round(float(leg.foot_com[1]), BODY_ROUNDING),
        upper_com_above_hip=round(float(robot.upper_com_offset[2]), BODY_ROUNDING),
        upper_com_ahead_of_hip=round(float(robot.upper_com_offset[0]), BODY_ROUNDING),
    )


def _raise_problem(p: planner.SpecProblem) -> None:
    raise planner.SpecError([p])


def load_walk_spec(config: EpisodeConfig, body: Body) -> tuple[planner.GaitSpec, bytes | None]:
    """The spec of a walk and the spec file's bytes (``None`` for a preset).

    Raises:
        planner.SpecError: an invalid spec, preset, seed or override.
    """
    if config.preset is not None:
        spec = build_preset(config.preset, seed=config.seed, overrides=dict(config.overrides), body=body)
        return spec, None
    assert config.spec_path is not None  # one of the two is set (EpisodeConfig.__post_init__)
    spec = planner.load_spec(config.spec_path)
    if config.overrides:
        raw = apply_overrides(spec_to_dict(spec), dict(config.overrides), _raise_problem)
        spec = planner.spec_from_dict(raw, source=str(config.spec_path))
    return spec, Path(config.spec_path).read_bytes()


@functools.cache
def code_digest() -> str:
    """SHA-256 of footplace's source (every ``.py`` of its packages, by relative path), read once
    per process.
    """
    digest = hashlib.sha256()
    for package in CODE_PACKAGES:
        for path in sorted((_REPO / package).rglob("*.py")):
            if str(path.relative_to(_REPO)) in NOT_WALK_CODE:
                continue
            digest.update(str(path.relative_to(_REPO)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def software() -> dict[str, Any]:
    """What in the software changes a walk's numbers."""
    versions = package_versions()
    return {"packages": {k: versions.get(k) for k in RESULT_PACKAGES}, "code": code_digest()}


def canonical_json(data: Any) -> str:
    """JSON with sorted keys and no whitespace: equal data, equal text."""
    return json.dumps(to_jsonable(data), sort_keys=True, separators=(",", ":"), allow_nan=False)


def resolve(config: EpisodeConfig, *, video: bool = False) -> Resolved:
    """Resolve an episode (module docstring).

    Raises:
        planner.SpecError: the spec or an override is invalid.
        models.RobotError: the robot path is bad or the robot breaks the naming contract.
    """
    robot = load_robot(config.robot)
    assert robot.path is not None  # load_robot records the scene it read
    body = body_of(robot)
    spec, spec_bytes = load_walk_spec(config, body)
    resolved: dict[str, Any] = {
        "format": RUN_FORMAT,
        "spec": spec_to_dict(spec),
        "seed": config.seed,
        "perturbations": config.perturbations.to_json(),
        "tail": config.tail,
        "video": video,
        "robot": {"name": robot.name, "digest": robot_digest(robot.path)},
        "controller": asdict(config.controller),
        "ik": asdict(config.ik),
        "software": software(),
        "cpu_flags": cpu_info()["flags"],
    }
    digest = hashlib.sha256(canonical_json(resolved).encode()).hexdigest()
    return Resolved(config, video, spec, spec_bytes, robot, body, to_jsonable(resolved), digest)
