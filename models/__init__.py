"""footplace robots: the MJCF bipeds (one folder each, MuJoCo Menagerie conventions) and the one
place their facts are read from.

* :func:`load_robot` / :func:`describe_robot`: a frozen :class:`RobotDescription` read from the
  compiled MJCF (ids, sole rectangle with toe and heel edges, leg segment lengths, joint ranges,
  torque limits, masses), checked against the naming contract of ``models/README.md``;
* :func:`lookup`: the one name lookup (never MuJoCo's silent -1);
* :func:`solve_stance`: the one standing-pose solver (mink);
* :mod:`models.anthropometry`: the segment parameters of a biped of height H and mass M, from the
  tables every model here is derived from.

``sim/`` and ``controllers/`` import robot facts from here only; ``planner/`` never imports it (it
imports no MuJoCo).

    >>> import models
    >>> robot = models.load_robot("models/biped_160")      # doctest: +SKIP
    >>> robot.legs[models.Side.LEFT].length                 # doctest: +SKIP
"""

from models.contract import CORNERS, FREE_DOFS, FREE_QPOS
from models.errors import (
    ContractError,
    InvalidTarget,
    NameNotFound,
    RobotError,
    RobotFileError,
    StanceError,
    StanceUnreachable,
)
from models.lookup import lookup, names
from models.robot import (
    DEFAULT_ROBOT,
    ActuatorDescription,
    FootDescription,
    LegGeometry,
    RobotDescription,
    SoleGeometry,
    describe_foot,
    describe_robot,
    load_robot,
    load_spec,
    robot_digest,
    robot_scene,
)
from models.stance import FrameError, StanceConfig, StanceResult, solve_stance
from planner.side import Side

__all__ = [
    "CORNERS",
    "DEFAULT_ROBOT",
    "FREE_DOFS",
    "FREE_QPOS",
    "ActuatorDescription",
    "ContractError",
    "FootDescription",
    "FrameError",
    "InvalidTarget",
    "LegGeometry",
    "NameNotFound",
    "RobotDescription",
    "RobotError",
    "RobotFileError",
    "Side",
    "SoleGeometry",
    "StanceConfig",
    "StanceError",
    "StanceResult",
    "StanceUnreachable",
    "describe_foot",
    "describe_robot",
    "load_robot",
    "load_spec",
    "lookup",
    "names",
    "robot_digest",
    "robot_scene",
    "solve_stance",
]
