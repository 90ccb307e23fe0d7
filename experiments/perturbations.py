"""An episode's disturbances as configuration: validated, hashed, parsed from the command line,
and placed on the plan's time axis (what they do to the physics: :mod:`sim.perturb`).

Command-line forms (``python -m experiments.walk`` and ``experiments.sweep``):

* ``--push T:DVX:DVY`` (repeatable): at simulated time T [s], the whole robot's horizontal
  velocity changed by (DVX, DVY) [m/s];
* ``--push-phase STEP:FRACTION:DVX:DVY`` (repeatable): the same push at FRACTION in [0, 1] of
  step STEP's single support (the time the stance foot of step STEP is the only one planned in
  contact; ``push_times`` resolves it on the plan);
* ``--mass-error F``, ``--com-offset DX``, ``--torque-scale S``, ``--sensor-noise SIGMA``,
  ``--delay K``, ``--terrain-noise M``, ``--terrain-correlation L``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field

from experiments.errors import ConfigError
from planner.plan import Plan
from sim.perturb import PUSH_DURATION, ModelError, Push

DV_AXES = ("dvx", "dvy")
MAX_PUSH = 5.0  # m/s, largest velocity change of one push
MAX_MASS_ERROR = 0.5  # relative: masses in [0.5, 1.5] x nominal
MAX_COM_OFFSET = 0.2  # m
MAX_SENSOR_NOISE = 0.1  # rad
MAX_DELAY = 50  # ticks
TORQUE_SCALE_RANGE = (0.05, 2.0)
MAX_NOISE = 0.05  # m, largest heightfield noise standard deviation
NOISE_CORRELATION = 0.1  # m, default smoothing length of the terrain noise


def _number(path: str, value: object, low: float, high: float, hint: str = "") -> float:
    ok = not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(float(value))
    if not ok or not low <= float(value) <= high:  # type: ignore[arg-type]
        note = f" ({hint})" if hint else ""
        raise ConfigError(f"{path}: expected a number in [{low:g}, {high:g}], got {value!r}{note}")
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class PushSpec:
    """One push: at ``time`` [s], or at ``fraction`` of step ``step``'s single support.

    Attributes:
        dv: (x, y) change of the robot's horizontal velocity, world frame, in [m/s].
        time: simulated time of its start, in [s] (``None`` with ``step``).
        step: the spec step whose single support it falls in (``None`` with ``time``).
        fraction: where in that single support, in [0, 1].
    """

    dv: tuple[float, float]
    time: float | None = None
    step: int | None = None
    fraction: float | None = None

    def __post_init__(self) -> None:
        if len(self.dv) != len(DV_AXES):
            raise ConfigError(f"push dv: expected (dvx, dvy), got {self.dv!r}")
        for i, v in enumerate(self.dv):
            _number(f"push dv[{i}]", v, -MAX_PUSH, MAX_PUSH, "m/s")
        if (self.time is None) == (self.step is None):
            raise ConfigError("push: give either a time or a step and a fraction")
        if self.time is not None:
            _number("push time", self.time, 0.0, math.inf, "s of simulated time")
            if self.fraction is not None:
                raise ConfigError("push: a push at a time takes no fraction (that is for a step's single support)")
        else:
            if isinstance(self.step, bool) or not isinstance(self.step, int) or self.step < 0:
                raise ConfigError(f"push step: expected an integer >= 0, got {self.step!r}")
            _number("push fraction", self.fraction, 0.0, 1.0, "of the step's single support")

    def to_json(self) -> dict[str, object]:
        """Plain data."""
        return {"dv": list(self.dv), "time": self.time, "step": self.step, "fraction": self.fraction}


@dataclass(frozen=True)
class Perturbations:
    """Everything an episode's physics has that its plan and controller do not know.

    Attributes:
        pushes: pushes (:class:`PushSpec`).
        mass_error: simulated masses and inertias x (1 + mass_error).
        com_offset: the simulated torso's CoM moved forward by this, in [m].
        torque_scale: the simulated actuator limits x this.
        sensor_noise: sigma of the noise on the state the controller reads, in [rad]
            (:mod:`sim.perturb` states the model).
        delay: ticks between a torque's computation and its application.
        terrain_noise: standard deviation of heightfield noise unknown to the planner, in [m].
        terrain_correlation: the noise's smoothing length, in [m].
    """

    pushes: tuple[PushSpec, ...] = ()
    mass_error: float = 0.0
    com_offset: float = 0.0
    torque_scale: float = 1.0
    sensor_noise: float = 0.0
    delay: int = 0
    terrain_noise: float = 0.0
    terrain_correlation: float = NOISE_CORRELATION
    push_duration: float = field(default=PUSH_DURATION)

    def __post_init__(self) -> None:
        _number("mass_error", self.mass_error, -MAX_MASS_ERROR, MAX_MASS_ERROR, "masses x (1 + F)")
        _number("com_offset", self.com_offset, -MAX_COM_OFFSET, MAX_COM_OFFSET, "m along the torso's x axis")
        _number("torque_scale", self.torque_scale, *TORQUE_SCALE_RANGE, hint="actuator limits x S")
        _number("sensor_noise", self.sensor_noise, 0.0, MAX_SENSOR_NOISE, "rad; velocities get 10x")
        delay_ok = isinstance(self.delay, numbers.Integral) and not isinstance(self.delay, bool)
        if not delay_ok or not 0 <= self.delay <= MAX_DELAY:
            raise ConfigError(f"delay: expected an integer in [0, {MAX_DELAY}] ticks, got {self.delay!r}")
        object.__setattr__(self, "delay", int(self.delay))  # numpy integers too, as a plain int
        _number("terrain_noise", self.terrain_noise, 0.0, MAX_NOISE, "m, standard deviation")
        if not (
            isinstance(self.terrain_correlation, numbers.Real)
            and math.isfinite(self.terrain_correlation)
            and self.terrain_correlation > 0
        ):
            raise ConfigError(
                f"terrain_correlation: expected a number > 0 m, got {self.terrain_correlation!r} (the noise's length)"
            )
        _number("push_duration", self.push_duration, 1e-3, 1.0, "s over which a push's impulse is spread")
        if not all(isinstance(p, PushSpec) for p in self.pushes):
            raise ConfigError(f"pushes: expected PushSpec records, got {self.pushes!r}")

    @property
    def model_error(self) -> ModelError:
        """The plant's model error."""
        return ModelError(self.mass_error, self.com_offset, self.torque_scale)

    def to_json(self) -> dict[str, object]:
        """Plain data (for the manifest and the run hash)."""
        return {
            "pushes": [p.to_json() for p in self.pushes],
            "push_duration": self.push_duration,
            "mass_error": self.mass_error,
            "com_offset": self.com_offset,
            "torque_scale": self.torque_scale,
            "sensor_noise": self.sensor_noise,
            "delay": self.delay,
            "terrain_noise": self.terrain_noise,
            # the length of no noise changes nothing: not part of the hash then
            "terrain_correlation": self.terrain_correlation if self.terrain_noise > 0 else None,
        }


def _fields(text: str, n: int, form: str) -> list[float]:
    parts = text.split(":")
    if len(parts) != n:
        raise ConfigError(f"expected {form}, got {text!r}")
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise ConfigError(f"expected {form} (numbers), got {text!r}") from None


def parse_push(text: str) -> PushSpec:
    """``T:DVX:DVY`` as a push at a time."""
    t, dvx, dvy = _fields(text, 3, "--push T:DVX:DVY")
    return PushSpec((dvx, dvy), time=t)


def parse_push_phase(text: str) -> PushSpec:
    """``STEP:FRACTION:DVX:DVY`` as a push in a step's single support."""
    step, fraction, dvx, dvy = _fields(text, 4, "--push-phase STEP:FRACTION:DVX:DVY")
    if step != int(step):
        raise ConfigError(f"--push-phase STEP: expected an integer, got {text.split(':', maxsplit=1)[0]!r}")
    return PushSpec((dvx, dvy), step=int(step), fraction=fraction)


def single_support(plan: Plan, step: int) -> tuple[float, float]:
    """(start, end) of step ``step``'s single support: the time its foothold is the only one
    planned in contact.

    Raises:
        ConfigError: the plan has no such step, or it has no single support.
    """
    if not 0 <= step < len(plan.steps):
        raise ConfigError(f"push step: expected a step in [0, {len(plan.steps) - 1}], got {step}")
    holds = [f for f in plan.footholds if f.step == step]
    if not holds:
        raise ConfigError(f"push step {step}: no foothold of the plan stands on it")
    hold = holds[0]
    end_of = hold.lift_time if hold.lift_time is not None else plan.duration
    covered = sorted(
        (f.land_time, f.lift_time if f.lift_time is not None else math.inf)
        for f in plan.footholds
        if f.foot is not hold.foot
    )
    gaps, t = [], hold.land_time  # the parts of [land, lift] no foothold of the other foot covers
    for land, lift in covered:
        if lift <= t:
            continue
        if land > t:
            gaps.append((t, min(land, end_of)))
        t = max(t, lift)
        if t >= end_of:
            break
    if t < end_of:
        gaps.append((t, end_of))
    gaps = [g for g in gaps if g[1] > g[0]]
    if not gaps:
        raise ConfigError(f"push step {step}: the plan has no single support on it")
    return max(gaps, key=lambda g: g[1] - g[0])


def push_times(plan: Plan, pushes: Sequence[PushSpec], duration: float = PUSH_DURATION) -> tuple[Push, ...]:
    """The pushes on the plan's time axis.

    Raises:
        ConfigError: a push placed on a step the plan does not have.
    """
    out = []
    for p in pushes:
        if p.time is not None:
            t = p.time
        else:
            assert p.step is not None and p.fraction is not None
            start, end = single_support(plan, p.step)
            t = start + p.fraction * (end - start)
        out.append(Push(t, p.dv, duration))
    return tuple(out)
