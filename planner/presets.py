"""Seeded step-spec generators for the paper's terrains and a few standard ones.

Every preset is scaled for a human-size biped (about 70 kg, CoM near 1 m standing, legs about
0.97 m): CoM heights of 0.85-0.95 m above the footholds keep the knees bent at the transitions,
where the trailing leg is longest. Where the paper is ambiguous the choice is written in the
preset's ``source``. Only ``inclined`` draws random numbers (from the injected generator), so
every preset is reproducible per seed.

The shared defaults (:class:`PresetParams`) are chosen so that ``models/biped`` walks ``flat``,
``slope``, ``concave`` and ``convex`` in closed loop (``controllers/``, ``sim.build_scene``) at
0.52 m/s average (first to last apex):

- ``step_length`` 0.3 m (0.45 m before): with both soles flat on their footholds (the planner has
  no heel-off) the start stance and every double support put the trailing ankle in dorsiflexion;
  0.45 m steps need 0.79-0.93 rad on flat ground and straighten the trailing knee on the slope;
  0.3 m steps need 0.76 rad (flat) and 0.83 rad (10 deg slope, soles pitched toes-up), inside the
  biped's 0.9 rad. With the unchanged 0.45 m/s apex velocity the average speed is 0.52 m/s.
- ``com_height`` 0.95 m: the only CoM height tried (0.95, 0.98, 1.0, 1.02 m) at which ``slope`` is
  reachable: higher ones straighten the trailing knee (downhill) at the start junction.
- ``step_width`` 0.225 m: the sole's corner spheres then lie about half a cell from the
  heightfield's triangle edges (2.5 cm grid); a sphere exactly on an edge gets a second contact
  with an edge normal tilted 1-4 deg that takes a sliver of the load and a full share of the
  shear, so on tilted boards it sits on its friction cone (with 0.2 m, corner spheres at
  y = +-0.05 and +-0.15 m, ``concave``/``convex`` had 7 % of their contacts at margin 0).
- ``lift_fraction`` 0: the swing foot moves horizontally over the whole swing (15 % at each end
  spent lifting vertically before), halving its peak acceleration (37 -> 19 m/s^2 for a 0.6 m
  swing in 0.44 s); the swing leg's angular momentum is what the soles can least absorb.

``inclined`` and ``mocap_board`` keep their paper-given quantities and their previous step width
and swing. They walk heel-to-toe (``Preset.heel_toe``): toe-off, heel and toe strikes
(:mod:`planner.rolling`) on the ``"reach"`` CoM surface (:mod:`planner.reach_surface`) at
``com_height`` = 1.0 m where the legs allow (near-straight stance legs, which keep the stance
ankle's dorsiflexion small). Every preset carries a ``[reach]`` table
filled from the robot (:func:`reach_table`), so every plan reports its legs' reach; the others
keep flat feet (``reach.rolling = false``) on the fixed surface.

Parameters are overridden with ``KEY=VALUE`` (see :func:`build_preset`); any other key is read
as a path into the generated spec (``lateral.tolerance=1e-8``, ``steps[3].apex_velocity=0.5``).

**Another robot.** The defaults above are for :data:`REFERENCE_BODY` (``models/biped``: legs 0.97 m
hip to sole, a 0.24 m x 0.10 m sole). Given another :class:`Body` (plain numbers the experiments
read from the robot's description; the planner imports no MuJoCo), :func:`build_preset` fits the
gait to it by dynamic similarity with s = leg length / 0.97 m: the step length, CoM height, step
width and corner blend scale by s, the apex velocity by sqrt(s) (equal Froude number
v^2 / (g L), so equal phase portraits in units of leg length and the same joint angles), and the
swing's sole rectangle is the robot's plus the reference's 0.02 m margin. Terrain quantities
(slopes, tilts, rises, boards) are the terrain's and do not scale. ``--set`` values win over the fit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from planner.body import REFERENCE_BODY, SEGMENT_FIELDS, SOLE_MARGIN, Body
from planner.errors import SpecError, SpecProblem
from planner.spec import (
    SPEC_KEYS,
    GaitSpec,
    apply_overrides,
    degrees_exact,
    parse_value,
    similar,
    spec_from_dict,
)

GRAVITY = 9.81  # m/s^2
MAX_STEPS = 10_000  # n_steps above this is refused at once (a plan's memory is checked again later)
MAX_SEED = 2**63 - 1  # numpy's SeedSequence takes non-negative integers; a run's seed is at most this


@dataclass(frozen=True)
class PresetParams:
    """Parameters shared by every preset (SI units; angles in degrees as in spec files).

    Attributes:
        n_steps: number of steps.
        step_length: sagittal distance between consecutive footholds, m.
        apex_velocity: sagittal CoM velocity at every apex, m/s.
        com_height: CoM surface height above the footholds (default surface), m.
        step_width: nominal lateral distance between consecutive footholds, m; sets the first
            foothold at -step_width/2 and the initial lateral CoM offset (LIPM estimate).
        surface_blend: CoM surface corner rounding, m.
        double_support_fraction: multi-contact share of each step.
        friction: terrain friction coefficient.
        slope_deg: incline of ``slope``, ``valley`` and ``hill``, deg.
        tilt_deg: foothold roll of ``concave``, ``convex`` and ``inclined``, deg.
        max_rise: largest height difference between consecutive footholds (``inclined``), m.
        lift_fraction: the spec's ``swing.lift_fraction``: share of the swing at each end spent
            moving vertically only.
    """

    n_steps: int = 10
    step_length: float = 0.3
    apex_velocity: float = 0.45
    com_height: float = 0.95
    step_width: float = 0.225
    surface_blend: float = 0.1
    double_support_fraction: float = 0.25
    friction: float = 1.0
    slope_deg: float = 10.0
    tilt_deg: float = 10.0
    max_rise: float = 0.2
    lift_fraction: float = 0.0


@dataclass(frozen=True)
class Preset:
    """A named, documented step-spec generator.

    ``heel_toe``: the preset walks heel-to-toe on the ``"reach"`` CoM surface (its ``[reach]``
    table with ``rolling = true``, its CoM at ``com_height`` where the legs allow); otherwise its
    feet stay flat on the ``"fixed"`` surface and the ``[reach]`` table only reports the legs'
    reach.
    """

    name: str
    description: str
    source: str
    defaults: PresetParams
    build: Callable[[PresetParams, np.random.Generator], dict[str, Any]]
    heel_toe: bool = False


def reach_table(body: Body, heel_toe: bool) -> dict[str, Any]:
    """The spec's ``[reach]`` table for ``body`` (file units); the rest are ReachSpec's defaults."""
    return {
        "thigh": body.thigh,
        "shank": body.shank,
        "ankle_height": body.ankle_height,
        "ankle_x": body.ankle_x,
        "toe": body.toe,
        "heel": body.heel,
        "hip_width": body.hip_width,
        "com_above_hip": body.com_above_hip,
        "com_ahead_of_hip": body.com_ahead_of_hip,
        "dorsiflexion_deg": degrees_exact(body.dorsiflexion),
        "plantarflexion_deg": degrees_exact(body.plantarflexion),
        "knee_flexion_deg": degrees_exact(body.knee_flexion),
        **{k: getattr(body, k) for k in SEGMENT_FIELDS},
        "rolling": heel_toe,
    }


def initial_offset(p: PresetParams) -> float:
    """Lateral CoM offset from the first foothold at its apex that gives a periodic LIPM gait
    of width ``step_width``: W = 2 d cosh(omega tau), with sinh(omega tau) = omega L / (2 v).
    """
    omega = math.sqrt(GRAVITY / p.com_height)
    s = omega * p.step_length / (2.0 * p.apex_velocity)
    return p.step_width / (2.0 * math.sqrt(1.0 + s * s))


def _base(p: PresetParams, name: str) -> dict[str, Any]:
    y0 = -p.step_width / 2
    return {
        "name": name,
        "com_height": p.com_height,
        "surface_blend": p.surface_blend,
        "double_support_fraction": p.double_support_fraction,
        "friction": p.friction,
        "initial": {"com_y": y0 + initial_offset(p), "com_vy": 0.0},
        "swing": {"lift_fraction": p.lift_fraction},
    }


def _steps(p: PresetParams, z: list[float], roll: list[float], pitch: list[float]) -> list[dict[str, Any]]:
    out = []
    for k in range(p.n_steps):
        s: dict[str, Any] = {
            "x": k * p.step_length,
            "z": z[k],
            "apex_velocity": p.apex_velocity,
            "roll_deg": roll[k],
            "pitch_deg": pitch[k],
        }
        if k == 0:
            s["y"] = -p.step_width / 2
        out.append(s)
    return out


def _flat(p: PresetParams, rng: np.random.Generator) -> dict[str, Any]:
    del rng
    n = p.n_steps
    return {**_base(p, "flat"), "steps": _steps(p, [0.0] * n, [0.0] * n, [0.0] * n)}


def _slope(p: PresetParams, rng: np.random.Generator) -> dict[str, Any]:
    del rng
    n, t = p.n_steps, math.tan(math.radians(p.slope_deg))
    z = [k * p.step_length * t for k in range(n)]
    return {**_base(p, "slope"), "steps": _steps(p, z, [0.0] * n, [p.slope_deg] * n)}


def _valley_or_hill(p: PresetParams, sign: float, name: str) -> dict[str, Any]:
    """Footholds on a sagittal V (valley, sign = -1: down then up) or roof (hill, sign = +1),
    turning halfway between the two middle footholds so every board lies on one side.
    """
    n, t = p.n_steps, math.tan(math.radians(p.slope_deg))
    x_turn = (n - 1) / 2 * p.step_length if n % 2 == 0 else ((n // 2) - 0.5) * p.step_length
    z, pitch = [], []
    for k in range(n):
        x = k * p.step_length
        up_side = x < x_turn  # before the turn the terrain rises for a hill, falls for a valley
        z.append(sign * t * (x if up_side else 2 * x_turn - x))
        pitch.append(sign * p.slope_deg if up_side else -sign * p.slope_deg)
    return {**_base(p, name), "steps": _steps(p, z, [0.0] * n, pitch)}


def _lateral_v(p: PresetParams, sign: float, name: str) -> dict[str, Any]:
    """Two long boards meeting at y = 0: a lateral V (concave, sign = +1, the sides rise) or a
    roof (convex, sign = -1). The left foot stands on the +y board, the right on the -y one.
    """
    n = p.n_steps
    half = 1.0  # m, width of each board
    length = (n + 1) * p.step_length + 2.0
    x_mid = (n - 1) * p.step_length / 2
    tilt = math.radians(p.tilt_deg)
    boards = []
    for side in (+1, -1):
        # board centre at y = side * half/2, its top passes through height 0 at y = 0
        cy = side * half / 2
        boards.append(
            {
                "centre": [x_mid, cy, sign * abs(cy) * math.tan(tilt)],
                "size": [length, half],
                "roll_deg": side * sign * p.tilt_deg,
                "pitch_deg": 0.0,
            }
        )
    steps = [{"x": k * p.step_length, "apex_velocity": p.apex_velocity} for k in range(n)]
    steps[0]["y"] = -p.step_width / 2
    return {**_base(p, name), "terrain": boards, "steps": steps}


def _inclined(p: PresetParams, rng: np.random.Generator) -> dict[str, Any]:
    """Fig. 7a-b: consecutive heights differ by U(-max_rise, max_rise); each foothold is rolled
    by tilt_deg towards a random side.
    """
    n = p.n_steps
    rises = rng.uniform(-p.max_rise, p.max_rise, size=n - 1)
    z = np.concatenate([[0.0], np.cumsum(rises)]).tolist()
    roll = (rng.choice([-1.0, 1.0], size=n) * p.tilt_deg).tolist()
    return {**_base(p, "inclined"), "steps": _steps(p, z, roll, [0.0] * n)}


MOCAP_BOARD_LENGTH = 1.75  # m (Table I)
MOCAP_BOARD_WIDTH = 0.7  # m (Table I)
MOCAP_BOARD_HEIGHT = 0.45  # m, raised end (Table I, "left side height")
MOCAP_BOARD_START = 0.3  # m, x of the raised end (chosen: 0.25 m before the first step onto it)
MOCAP_DISTANCE = 3.31  # m, first to last foothold (Table I)


def _mocap_board(p: PresetParams, rng: np.random.Generator) -> dict[str, Any]:
    del rng
    n = p.n_steps
    pitch = -math.degrees(math.atan2(MOCAP_BOARD_HEIGHT, MOCAP_BOARD_LENGTH))
    board = {
        "centre": [MOCAP_BOARD_START + MOCAP_BOARD_LENGTH / 2, 0.0, MOCAP_BOARD_HEIGHT / 2],
        "size": [MOCAP_BOARD_LENGTH, MOCAP_BOARD_WIDTH],
        "roll_deg": 0.0,
        "pitch_deg": pitch,
    }
    length = MOCAP_DISTANCE / (n - 1)
    steps = [{"x": k * length, "apex_velocity": p.apex_velocity} for k in range(n)]
    steps[-1]["x"] = MOCAP_DISTANCE
    steps[0]["y"] = -p.step_width / 2
    return {**_base(replace(p, step_length=length), "mocap_board"), "terrain": [board], "steps": steps}


_ROUGH = PresetParams(
    n_steps=25, step_length=0.6, apex_velocity=0.63, com_height=1.0, step_width=0.2, lift_fraction=0.15
)

PRESETS: Mapping[str, Preset] = {
    p.name: p
    for p in (
        Preset("flat", "level ground", "baseline (not in the paper)", PresetParams(), _flat),
        Preset(
            "slope",
            "uniform incline of slope_deg, footholds pitched with it",
            "a 10 deg incline, the paper's tilt angle (Sec. V) applied sagittally",
            PresetParams(),
            _slope,
        ),
        Preset(
            "concave",
            "a lateral V: two boards rolled tilt_deg up towards the outside",
            "Fig. 7c; the authors' release shapes its 'concave' terrain as a lateral V of ~10 deg",
            PresetParams(),
            lambda p, r: _lateral_v(p, +1.0, "concave"),
        ),
        Preset(
            "convex",
            "a lateral roof: two boards rolled tilt_deg down towards the outside",
            "Fig. 7d; the authors' release shapes its 'convex' terrain as a lateral roof of ~10 deg",
            PresetParams(),
            lambda p, r: _lateral_v(p, -1.0, "convex"),
        ),
        Preset(
            "valley",
            "sagittal V: downhill at slope_deg, then uphill",
            "a sagittal reading of Fig. 7c (concave)",
            PresetParams(),
            lambda p, r: _valley_or_hill(p, -1.0, "valley"),
        ),
        Preset(
            "hill",
            "sagittal roof: uphill at slope_deg, then downhill",
            "a sagittal reading of Fig. 7d (convex)",
            PresetParams(),
            lambda p, r: _valley_or_hill(p, +1.0, "hill"),
        ),
        Preset(
            "inclined",
            "25 steps, consecutive foothold heights differing by up to max_rise, footholds rolled tilt_deg",
            "Fig. 7a-b: 25 steps, height differences up to 0.2 m, 10 deg tilt, 0.8 m/s average; "
            "rises drawn U(-0.2, 0.2) m and roll signs at random (the paper gives neither); "
            "apex velocity 0.63 m/s with 0.6 m steps gives about 0.8 m/s average",
            _ROUGH,
            _inclined,
            heel_toe=True,
        ),
        Preset(
            "mocap_board",
            "Table I: 7 steps over 3.31 m at 0.5 m/s across a 1.75 m x 0.7 m board raised 0.45 m at one end",
            "Table I; the 'left side height 0.45 m' is read as the board's near end raised (a ramp of "
            "14.4 deg walked downhill after a 0.45 m step up, the paper's 'first large step')",
            PresetParams(n_steps=7, apex_velocity=0.5, com_height=1.0, step_width=0.2, lift_fraction=0.15),
            _mocap_board,
            heel_toe=True,
        ),
    )
}


def preset_names() -> list[str]:
    """Names of all presets."""
    return list(PRESETS)


_SCALED = ("step_length", "com_height", "step_width", "surface_blend")  # lengths of the gait, scale by s


def fit(params: PresetParams, body: Body) -> PresetParams:
    """``params`` (chosen for :data:`REFERENCE_BODY`) fitted to ``body`` (module docstring)."""
    if body == REFERENCE_BODY:
        return params
    s = body.leg_length / REFERENCE_BODY.leg_length
    changes: dict[str, float] = {k: getattr(params, k) * s for k in _SCALED}
    changes["apex_velocity"] = params.apex_velocity * math.sqrt(s)
    return replace(params, **changes)  # type: ignore[arg-type]


def _unknown_key(key: str, text: str, names: Mapping[str, Any]) -> SpecProblem | None:
    """A problem for a ``--set`` key that is neither a preset parameter nor a spec path, or None."""
    head = key.split(".", 1)[0].split("[", 1)[0]
    if key in names or head in SPEC_KEYS:
        return None
    close = [n for n in names if similar(key, n)] + [n for n in SPEC_KEYS if similar(head, n)]
    hint = f"did you mean {close[0]!r}? " if close else ""
    hint += f"preset parameters: {', '.join(names)}; or a spec path such as steps[3].apex_velocity"
    return SpecProblem(f"--set {key}", text, "a preset parameter or a spec field path", hint)


def check_seed(seed: object) -> SpecProblem | None:
    """A problem for a seed that is not an integer in [0, ``MAX_SEED``], or None."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        return SpecProblem("--seed", seed, f"an integer in [0, {MAX_SEED}]", "seeds of numpy's SeedSequence")
    return None


def build_preset(
    name: str, seed: int = 0, overrides: Mapping[str, str] | None = None, body: Body | None = None
) -> GaitSpec:
    """Generate preset ``name`` with ``seed`` and ``KEY=VALUE`` overrides, fitted to ``body``.

    A key naming a :class:`PresetParams` field changes the generator's parameter; any other key
    is a spec path (``steps[3].apex_velocity``) applied to the generated spec before validation.
    ``body`` (default :data:`REFERENCE_BODY`) fits the preset's defaults to another robot before
    the overrides apply (module docstring).

    Raises:
        SpecError: unknown preset, bad seed or parameter values, or an invalid resulting spec.
    """
    if name not in PRESETS:
        raise SpecError([SpecProblem("preset", name, "one of " + ", ".join(PRESETS))])
    preset = PRESETS[name]
    problems: list[SpecProblem] = []
    seed_problem = check_seed(seed)
    if seed_problem is not None:
        problems.append(seed_problem)
    body = REFERENCE_BODY if body is None else body
    params = fit(preset.defaults, body)
    spec_overrides: dict[str, str] = {}
    names = {f.name: f for f in fields(PresetParams)}
    for key, text in (overrides or {}).items():
        unknown = _unknown_key(key, text, names)
        if unknown is not None:
            problems.append(unknown)
            continue
        if key in names:
            value = parse_value(text)
            want = int if names[key].type in ("int", int) else float
            ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
            if want is int and not (isinstance(value, int) and not isinstance(value, bool)):
                ok = False
            if not ok:
                problems.append(SpecProblem(f"--set {key}", text, f"a finite {'integer' if want is int else 'number'}"))
                continue
            params = replace(params, **{key: want(value)})  # type: ignore[arg-type]
        else:
            spec_overrides[key] = text
    if not 2 <= params.n_steps <= MAX_STEPS:  # noqa: PLR2004
        problems.append(SpecProblem("--set n_steps", params.n_steps, f"an integer in [2, {MAX_STEPS}]"))
    for key in ("step_length", "apex_velocity", "com_height"):
        if getattr(params, key) <= 0:
            problems.append(SpecProblem(f"--set {key}", getattr(params, key), "a number > 0"))
    if problems:
        raise SpecError(problems, f"preset {name}")
    raw = preset.build(params, np.random.default_rng(seed))
    raw["reach"] = reach_table(body, preset.heel_toe)
    if preset.heel_toe:
        raw["com_surface"] = "reach"
    if body != REFERENCE_BODY:
        raw["swing"] = {
            **raw.get("swing", {}),
            "sole_length": body.sole_length + SOLE_MARGIN,
            "sole_width": body.sole_width + SOLE_MARGIN,
        }
    raw = apply_overrides(raw, spec_overrides, problems.append)
    if problems:
        raise SpecError(problems, f"preset {name}")
    return spec_from_dict(raw, source=f"preset {name} (seed {seed})")
