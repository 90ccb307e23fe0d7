"""The trials of a sweep: axes, the grid they span, each trial's episode, and its record.

An axis is ``NAME=V1,V2,...``. Perturbation axes (:data:`PERTURBATION_AXES`) set a field of
:class:`experiments.perturbations.Perturbations`; ``push_dvx``/``push_dvy``/``push_step``/
``push_fraction`` describe one push per trial (at ``push_fraction`` of step ``push_step``'s single
support; defaults ``DEFAULT_PUSH_STEP`` and ``DEFAULT_PUSH_FRACTION``; no push while both dv are 0);
``push_dv`` (m/s, >= 0) and ``push_direction_deg`` (0 forward, 90 to the left) give the same push
in polar form (:func:`push_velocity`), so that a grid spans directions between the axes at equal
magnitudes; a grid uses one form or the other;
``controller.NAME`` sweeps a number of the whole-body controller's settings
(:func:`controller_fields`, e.g. ``controller.friction_safety``); ``friction`` and any other name
are ``--set`` keys of the preset or spec (checked when the grid is built). The grid is the
product of the axes times the seeds ``0 .. seeds - 1``; the *baseline* (every axis at its
nominal value: the base configuration, with only the perturbations given outside the axes) is
added for each seed when the grid does not hold it, so that every sweep measures today's
behaviour beside the perturbed one. Grid points that are the same episode (a
push fraction with no push) share a hash and are run once.

:func:`run_trial` runs one trial in whatever process calls it (the executors call it in workers)
and returns its record: a plain dict, one line of ``trials.jsonl``.
"""

from __future__ import annotations

import itertools
import math
import time
import traceback
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from controllers.wbc import WBCConfig
from experiments.config import EpisodeConfig, resolve
from experiments.errors import ConfigError
from experiments.failure import Failure, FailureKind, from_exception
from experiments.perturbations import Perturbations, PushSpec
from planner.presets import PRESETS, PresetParams, fit
from planner.spec import parse_value

PUSH_AXES = ("push_dvx", "push_dvy", "push_dv", "push_direction_deg", "push_step", "push_fraction")
_CARTESIAN, _POLAR = ("push_dvx", "push_dvy"), ("push_dv", "push_direction_deg")
PUSH_VELOCITY_AXES = (*_CARTESIAN, *_POLAR)  # the axes a push's velocity comes from
_ROUND = 12  # decimals a polar push's components keep (cos 90 deg is 6e-17, not 0)
PERTURBATION_AXES = (
    "mass_error",
    "com_offset",
    "sensor_noise",
    "delay",
    "terrain_noise",
    "terrain_correlation",
    "torque_scale",
)
CONTROLLER_PREFIX = "controller."  # an axis on a number of the whole-body controller's settings
DEFAULT_PUSH_STEP = 2  # the step whose single support a sweep's push falls in
DEFAULT_PUSH_FRACTION = 0.5
MAX_TRIALS = 100_000  # a larger grid is refused (a typo in an axis, not a sweep)
RECORD_FORMAT = "footplace.trial/1"


@dataclass(frozen=True)
class Axis:
    """One swept quantity and its values (as given: numbers for the perturbation axes)."""

    name: str
    values: tuple[Any, ...]

    @property
    def kind(self) -> str:
        """``push``, ``perturbation``, ``controller`` or ``set``."""
        if self.name in PUSH_AXES:
            return "push"
        if self.name in PERTURBATION_AXES:
            return "perturbation"
        if self.name.startswith(CONTROLLER_PREFIX):
            return "controller"
        return "set"


def controller_fields() -> tuple[str, ...]:
    """The whole-body controller's scalar settings an axis can sweep (``controller.NAME``)."""
    return tuple(
        f.name for f in fields(WBCConfig) if f.type in ("float", "int", float, int) and f.name != "refresh_kinematics"
    )


def parse_axis(text: str) -> Axis:
    """``NAME=V1,V2,...`` as an :class:`Axis`.

    Raises:
        ConfigError: no ``=``, no values, a repeated value, or a non-number on a numeric axis.
    """
    name, sep, rest = text.partition("=")
    name = name.strip()
    if not sep or not name or not rest.strip():
        raise ConfigError(f"--axis: expected NAME=V1,V2,..., got {text!r}")
    raw = [v.strip() for v in rest.split(",")]
    if any(not v for v in raw):
        raise ConfigError(f"--axis {name}: an empty value in {rest!r}")
    if len(set(raw)) != len(raw):
        raise ConfigError(f"--axis {name}: a value repeated in {rest!r}")
    if name.startswith(CONTROLLER_PREFIX) and name[len(CONTROLLER_PREFIX) :] not in controller_fields():
        raise ConfigError(
            f"--axis {name}: not a controller setting; expected controller.NAME with NAME one of "
            + ", ".join(controller_fields())
        )
    if name in PUSH_AXES or name in PERTURBATION_AXES or name.startswith(CONTROLLER_PREFIX):
        values: list[Any] = []
        for v in raw:
            x = parse_value(v)
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise ConfigError(f"--axis {name}: expected numbers, got {v!r}")
            if name in ("delay", "push_step"):
                if x != int(x):
                    raise ConfigError(f"--axis {name}: expected integers, got {v!r}")
                x = int(x)
            values.append(x)
        return Axis(name, tuple(values))
    return Axis(name, tuple(raw))


def nominal_value(axis: Axis, base: EpisodeConfig) -> Any:
    """The axis's value in the unperturbed episode (for a ``--set`` key the base does not set:
    the preset's parameter of that name, fitted to the robot, e.g. ``apex_velocity``, else the
    resolved spec's field, e.g. ``friction`` or ``swing.touchdown_speed``; ``None`` when there is
    neither).
    """
    if axis.name in PUSH_VELOCITY_AXES:
        return 0.0
    if axis.name == "push_step":
        return DEFAULT_PUSH_STEP
    if axis.name == "push_fraction":
        return DEFAULT_PUSH_FRACTION
    if axis.kind == "perturbation":
        return getattr(base.perturbations, axis.name)
    if axis.kind == "controller":
        return getattr(base.controller, axis.name[len(CONTROLLER_PREFIX) :])
    if axis.name in base.overrides:
        return base.overrides[axis.name]
    resolved = resolve(base)
    if base.preset is not None and axis.name in {f.name for f in fields(PresetParams)}:
        return getattr(fit(PRESETS[base.preset].defaults, resolved.body), axis.name)  # the preset's own, fitted
    value: Any = resolved.config["spec"]
    for part in axis.name.split("."):  # a dotted spec path (swing.touchdown_speed) walks the tables
        value = value.get(part) if isinstance(value, Mapping) else None
    return value if isinstance(value, int | float | str) and not isinstance(value, bool) else None


@dataclass(frozen=True)
class Trial:
    """One point of the grid and one seed.

    Attributes:
        values: the axes' values, by axis name.
        seed: the episode's seed.
        config: the episode.
        baseline: every axis at its nominal value.
        hash: the episode's resolved hash (``None`` until :func:`build_grid` resolves it).
    """

    values: Mapping[str, Any]
    seed: int
    config: EpisodeConfig
    baseline: bool = False
    hash: str | None = field(default=None, compare=False)


def push_velocity(values: Mapping[str, Any]) -> tuple[float, float]:
    """The push (dvx, dvy), m/s, of a grid point's axis values: ``push_dvx`` and ``push_dvy``, or
    ``push_dv`` (cos a, sin a) with a = ``push_direction_deg`` in radians (components rounded to
    :data:`_ROUND` decimals, so a polar push along an axis is that axis's push).
    """
    if any(k in values for k in _POLAR):
        dv = float(values.get("push_dv", 0.0))
        a = math.radians(float(values.get("push_direction_deg", 0.0)))
        return round(dv * math.cos(a), _ROUND) + 0.0, round(dv * math.sin(a), _ROUND) + 0.0
    return float(values.get("push_dvx", 0.0)), float(values.get("push_dvy", 0.0))


def episode_of(base: EpisodeConfig, values: Mapping[str, Any], seed: int) -> EpisodeConfig:
    """The episode of one grid point.

    Raises:
        ConfigError: a value out of range (from :class:`Perturbations`).
    """
    pert = base.perturbations
    changes = {k: v for k, v in values.items() if k in PERTURBATION_AXES}
    if changes:
        pert = replace(pert, **changes)
    dvx, dvy = push_velocity(values)
    if dvx or dvy:
        push = PushSpec(
            (dvx, dvy),
            step=int(values.get("push_step", DEFAULT_PUSH_STEP)),
            fraction=float(values.get("push_fraction", DEFAULT_PUSH_FRACTION)),
        )
        pert = replace(pert, pushes=(*pert.pushes, push))
    controller = base.controller
    tuned = {k[len(CONTROLLER_PREFIX) :]: v for k, v in values.items() if k.startswith(CONTROLLER_PREFIX)}
    if tuned:
        try:
            controller = replace(controller, **tuned)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"--axis controller.*: {exc}") from None
    sets = {
        k: str(v)
        for k, v in values.items()
        if k not in PUSH_AXES and k not in PERTURBATION_AXES and not k.startswith(CONTROLLER_PREFIX)
    }
    overrides = {**base.overrides, **sets}
    return replace(base, seed=seed, overrides=overrides, perturbations=pert, controller=controller)


def build_grid(base: EpisodeConfig, axes: Sequence[Axis], seeds: int) -> list[Trial]:
    """Every trial of the sweep, each resolved (module docstring).

    Raises:
        ConfigError: no axis, an axis given twice, too many trials, a bad value.
        planner.SpecError, models.RobotError: a ``--set`` key or value the spec refuses, a bad robot.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigError(f"--seeds: expected an integer >= 1, got {seeds!r}")
    if not axes:
        raise ConfigError("give at least one --axis NAME=V1,V2,...")
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise ConfigError(f"--axis: an axis given twice in {names}")
    if set(names) & set(_CARTESIAN) and set(names) & set(_POLAR):
        raise ConfigError(
            f"--axis: {sorted(set(names) & set(PUSH_VELOCITY_AXES))} mixes the two forms of a push; "
            "give push_dvx/push_dvy or push_dv/push_direction_deg"
        )
    for a in axes:
        if a.name == "push_dv" and min(a.values) < 0:
            raise ConfigError(
                f"--axis push_dv: {min(a.values)!r} is negative; expected magnitudes >= 0 m/s "
                "(the direction is push_direction_deg)"
            )
    size = math.prod(len(a.values) for a in axes) * seeds
    if size > MAX_TRIALS:
        raise ConfigError(f"the grid has {size} trials; at most {MAX_TRIALS} (check the axes)")
    nominal = {a.name: nominal_value(a, base) for a in axes}
    points = [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(a.values for a in axes))]
    has_baseline = any(all(_same(p[k], nominal[k]) for k in names) for p in points)
    trials = []
    for seed in range(seeds):
        if not has_baseline:
            trials.append(Trial({k: nominal[k] for k in names}, seed, replace(base, seed=seed), baseline=True))
        for p in points:
            baseline = all(_same(p[k], nominal[k]) for k in names)
            trials.append(Trial(p, seed, episode_of(base, p, seed), baseline=baseline))
    return [replace(t, hash=resolve(t.config).hash) for t in trials]


def _same(a: Any, b: Any) -> bool:
    if a is None or b is None:
        return a is b
    try:
        return float(a) == float(b)
    except (TypeError, ValueError):
        return str(a) == str(b)


def _record(
    trial: Trial,
    metrics: Mapping[str, Any],
    failure: Failure | None,
    survived: bool,
    episode_hash: str | None,
    wall: float,
    trace: str | None = None,
) -> dict[str, Any]:
    return {
        "format": RECORD_FORMAT,
        "hash": trial.hash,
        "episode_hash": episode_hash,
        "axes": dict(trial.values),
        "seed": trial.seed,
        "baseline": trial.baseline,
        "survived": survived,
        "metrics": {k: v for k, v in metrics.items() if k != "failure"},
        "failure": None if failure is None else failure.to_json(),
        "traceback": trace,
        "wall_time": wall,
    }


def failed_record(trial: Trial, exc: BaseException, wall: float = 0.0) -> dict[str, Any]:
    """The record of a trial that raised instead of producing a result (bad input found only when
    simulating, a bug, or a worker that died).
    """
    failure = from_exception(exc)
    trace = "".join(traceback.format_exception(exc)) if failure.kind is FailureKind.INTERNAL else None
    return _record(trial, {}, failure, False, None, wall, trace)


def run_trial(trial: Trial) -> dict[str, Any]:
    """Run one trial here and return its record (module docstring), keyed by the hash the grid
    gave it (``episode_hash`` is the one the worker resolved: equal, unless the worker runs other
    code or another CPU). Never raises for the walk's own failures or bad input: they are the
    record's ``failure``.
    """
    from experiments.episode import run_episode  # noqa: PLC0415 (workers import the loop when they run)

    t0 = time.perf_counter()
    try:
        result = run_episode(trial.config)
    except Exception as exc:
        return failed_record(trial, exc, time.perf_counter() - t0)
    metrics = result.metrics.to_dict()
    return _record(
        trial, metrics, result.failure, result.survived, result.config_hash, time.perf_counter() - t0, result.traceback
    )


def trial_label(trial: Trial) -> str:
    """A short description for the terminal."""
    axes = ", ".join(f"{k}={v}" for k, v in trial.values.items())
    return f"seed {trial.seed}: {axes}" + (" (baseline)" if trial.baseline else "")


def default_base(
    preset: str | None,
    spec: Path | None,
    overrides: Mapping[str, str],
    robot: Path,
    perturbations: Perturbations,
) -> EpisodeConfig:
    """The episode every trial starts from."""
    return EpisodeConfig(
        preset=preset, spec_path=spec, overrides=dict(overrides), robot=robot, perturbations=perturbations
    )
