r"""Foothold replanning from the measured CoM state (Eq. 18 closed around the plan), lateral and
sagittal.

The planner chooses each lateral foothold so that the lateral CoM velocity is zero when the CoM
crosses that step's apex (Sec. III-B, Eq. 18, Algorithm 1), from the *planned* state at the
transition. Here the same condition is solved again while a foot swings, from the *measured*
state, and the rest of the walk becomes the plan *translated* laterally.

**The translated plan.** Every foothold j gets a lateral offset O_j from the plan's (its target
is the planned foothold + O_j, and the vertical change of its board's plane there). By default
O_j is the offset L_{j-1} at which the previous step really landed (the translation persists).
One adjuster works on one axis (``axis``: 1 lateral, 0 sagittal); the controller runs one per
axis it replans and adds their offsets.
The lateral CoM reference is y*(t) + O_c(t), with O_c the offset of the single-contact step,
blended between steps i and i+1 by a minimum-jerk profile over their double-support window (at
least ``blend`` long, centred on the transition when the window is shorter). The swing sole's
reference moves from where the foot really stood to its new target by the swing's own horizontal
profile s(t), so it is continuous and still lands at rest.

**The deviation model.** With e = (y - y* - O_c, ẏ - ẏ* - Ȯ_c) the measured deviation from the
translated plan, linearised about the plan on a stance foothold (the PIPM's lateral equation,
Eq. 13, with the plan's own CoM height and vertical acceleration), and the whole-body QP's CoM
task acting through the stance ankle:

.. math:: \ddot e = \omega^2(t)\,(e - u), \quad
          \omega^2 = \frac{g + \ddot z^*}{z^* - z_{cop}}, \quad
          u = \mathrm{clip}\!\Big(e + \frac{K_p e + K_d \dot e}{\omega^2},\ \pm d\Big)

u being the CoP offset that the CoM task's PD (gains K_p, K_d) asks for, bounded by the ankle's
authority d (``cop_fraction`` of the sole's half width). It is integrated from now to the
transition τ to step j (semi-implicit Euler at the plan's dt), giving (e_s, ė_s).

**The replanned foothold** (Eq. 18's condition on the deviation). After τ the new foothold,
shifted by Δ, carries the deviation to step j's apex by Φ_B, the model's open-loop map from τ to
that apex; ė vanishes there when

.. math:: \Delta_0 = e_s + \frac{\Phi_{B,22}}{\Phi_{B,21}}\,\dot e_s

(Δ_0 = e_s + ė_s / (ω tanh ωT) for a constant ω). The new foot's ankle absorbs up to d of it
(a CoP held d off the foothold acts as a foothold moved by d), so the foothold moves only by the
rest: O_j = L_{j-1} + gain · sign(Δ_0) max(|Δ_0| - d, 0), bounded by ``max_shift`` and by the
spec's step-width range from where the stance foot really is, by the sole's width plus ``foot_gap``
(the landing sole clear of the stance sole: measured on the pushed ``flat`` walk of
``tests/test_step_adjust.py``, a landing width of 0.095 m put the right sole on the left one's
edge, 7.7 mm high and 24 mm short, with the contact solref of ``models/biped`` 1.2.0), and so that
the swinging sole passes the stance sole with ``foot_gap`` between them: the swing's lateral and
horizontal profiles are the
same min-jerk s(t), so it passes the stance foot (s = 1/2) half-way between its lift-off and
landing widths, and that mean must be at least the sole's width plus the gap (the legs do not
cross). It is recomputed every ``period``
while the swing is younger than ``freeze``, then held.

**Sagittally** the same condition (the deviation's velocity zero at step j's apex) restores the
planned apex velocity of Eq. 10's phase curve after a push: the sagittal deviation obeys the same
linearised pendulum (Eq. 10 with the plan's height, as Eq. 13 laterally) and the ankle's
authority d is ``cop_fraction`` of the sole's half *length*. The move is bounded by
``sagittal_max_shift`` from the planned foothold (the leg's reach is not re-checked: the offline IK
is of the planned footholds) and a replanned foothold keeps the sole flush on its foothold's
board plane (heel, centre and toe: the terrain there is that plane, so it may move onto a
coplanar neighbour but not over a riser), as the authors' successors re-place a foot when a push
leaves the planned phase-space tube. A foothold that is not replanned keeps the previous step's
landed offset unchecked.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controllers.phases import footholds_of, pivot_heights
from controllers.schedule import FootPhase
from planner.plan import Foothold, Plan
from planner.side import Side
from planner.swing import horizontal_profile, min_jerk

FloatArray = NDArray[np.float64]

RECORD_CHANGE = 1e-3  # m: a replan that would move a target less than this keeps the old one
SAGITTAL, LATERAL = 0, 1  # the axis an adjuster replans (world x forward, y left)
AXIS_NAMES = ("x", "y")
X_RANGE_STEP = 0.005  # m: the sampling of a sagittal move's admissible range on the terrain
FLUSH = 0.002  # m: a sole is on its foothold's board where the terrain is within this of the board's plane
MIN_OMEGA2 = 1e-3  # 1/s^2: floor of the pendulum's omega^2 (never met on a valid plan)


@dataclass(frozen=True)
class StepAdjustConfig:
    """Settings of :class:`StepAdjuster` (module docstring); its gain is ``WBCConfig.lateral_replan``.

    Attributes:
        period: time between replans of a swinging foot's foothold, in [s].
        freeze: fraction of the swing after which the foothold is held, in (0, 1].
        max_shift: largest lateral move of a foothold from the previous step's offset, in [m].
        sagittal_max_shift: largest sagittal offset of a replanned foothold from the plan's, in [m]
            (its admissible range is built around the planned x; module docstring).
        cop_fraction: the ankle's authority d as a fraction of the sole's half width (lateral) or
            half length (sagittal), in [0, 1].
        blend: shortest CoM reference blend between two steps' offsets, in [s].
        foot_gap: least lateral gap between the two soles' inner edges as the swinging foot
            passes the stance foot, in [m] (module docstring).
    """

    period: float = 0.01
    freeze: float = 0.8
    max_shift: float = 0.35  # a 0.3 m/s sideways push early in single support needs 0.30 m (the
    # capture of Eq. 18 from 0.35 s out, less the ankle's 25 mm); 0.2 left flat at 9 and slope at 8
    # of issue 12's 16 pushes, 0.35 at 11 and 10 (the same pushes of 0.15 m/s all walked with both)
    sagittal_max_shift: float = 0.1
    cop_fraction: float = 0.5
    blend: float = 0.1
    foot_gap: float = 0.03

    def __post_init__(self) -> None:
        for name in ("period", "blend"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"StepAdjustConfig.{name} must be finite and > 0, got {value!r}")
        if not (0 < self.freeze <= 1):
            raise ValueError(f"StepAdjustConfig.freeze must be in (0, 1], got {self.freeze!r}")
        for name in ("max_shift", "sagittal_max_shift"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"StepAdjustConfig.{name} must be finite and >= 0, got {value!r}")
        if not (math.isfinite(self.foot_gap) and self.foot_gap >= 0):
            raise ValueError(f"StepAdjustConfig.foot_gap must be finite and >= 0, got {self.foot_gap!r}")
        if not (0 <= self.cop_fraction <= 1):
            raise ValueError(f"StepAdjustConfig.cop_fraction must be in [0, 1], got {self.cop_fraction!r}")


@dataclass(frozen=True)
class Replan:
    """One move of a foothold by the replanning, along one axis.

    Attributes:
        time: when, in [s].
        step: the spec step whose foothold moved.
        side: the foot travelling to it.
        axis: ``"y"`` (lateral) or ``"x"`` (sagittal).
        com: the measured CoM along the axis and its velocity, in [m], [m/s].
        deviation: the measured deviation (e, ė) from the translated plan, in [m], [m/s].
        planned: the plan's foothold coordinate, in [m].
        old, new: the target coordinate before and after, in [m].
        clamped: the move was bounded (the largest shift, the step-width range, the board).
    """

    time: float
    step: int
    side: Side
    axis: str
    com: tuple[float, float]
    deviation: tuple[float, float]
    planned: float
    old: float
    new: float
    clamped: bool


@dataclass(frozen=True)
class _Swing:
    """One swing whose target foothold can be replanned."""

    hold: Foothold
    stance: Foothold  # the other foot's foothold during the swing
    step: int
    lift: float
    k_tau: int  # sample of the transition to ``step``
    phi_b: FloatArray  # (2, 2): open-loop map from the transition to the step's apex
    plane: Callable[[float, float], float] | None  # the landing board's plane height
    x_range: tuple[float, float]  # where the sole's centre may land sagittally on its board


def _plane_of(plan: Plan, hold: Foothold) -> Callable[[float, float], float] | None:
    index = plan.terrain.board_index(hold.position[0], hold.position[1])
    if index is None:
        return None
    board = plan.terrain.boards[index]
    return lambda x, y: float(np.asarray(board.plane_height(x, y)).item())


def _x_range(plan: Plan, hold: Foothold, half_length: float, reach: float) -> tuple[float, float]:
    """Where a sole of ``half_length`` may be centred sagittally within ``reach`` of ``hold``: the
    contiguous interval around the planned x, sampled every ``X_RANGE_STEP``, where the terrain
    under its heel, centre and toe is the plane of the foothold's board (``FLUSH`` tolerance);
    the planned x alone when it has no board.
    """
    x, y = hold.position[0], hold.position[1]
    index = plan.terrain.board_index(x, y)
    if index is None or reach <= 0:
        return (x, x)
    board = plan.terrain.boards[index]

    def flush(xc: float) -> bool:
        xs = np.array([xc - half_length, xc, xc + half_length])
        heights = plan.terrain.height(xs, np.full(3, y))
        return bool(np.all(np.abs(heights - board.plane_height(xs, y)) <= FLUSH))

    n = math.ceil(reach / X_RANGE_STEP)
    bounds = []
    for sign in (-1.0, 1.0):
        edge = x
        for i in range(1, n + 1):
            xc = x + sign * min(i * X_RANGE_STEP, reach)
            if not flush(xc):
                break
            edge = xc
        bounds.append(edge)
    return (bounds[0], bounds[1])


class StepAdjuster:
    """Stateful per run (module docstring): call :meth:`update` once per tick with the measured
    CoM, :meth:`landed` at each touchdown, then read :meth:`com_offset`, :meth:`swing_offset` and
    :meth:`target`.

    Args:
        plan: the plan being walked.
        gain: the replanning gain (``WBCConfig.lateral_replan`` or ``sagittal_replan``), > 0.
        kp, kd: the CoM task's PD gains, in [1/s^2], [1/s].
        half_width: the sole's half width, in [m].
        config: settings.
        axis: :data:`LATERAL` (1) or :data:`SAGITTAL` (0).
        half_length: the sole's half length, in [m] (needed sagittally).
        replans: the list the moves are appended to (shared by the axes of one controller).
    """

    def __init__(
        self,
        plan: Plan,
        gain: float,
        kp: float,
        kd: float,
        half_width: float,
        config: StepAdjustConfig | None = None,
        *,
        axis: int = LATERAL,
        half_length: float | None = None,
        replans: list[Replan] | None = None,
    ):
        if axis not in (SAGITTAL, LATERAL):
            raise ValueError(f"StepAdjuster: axis must be {SAGITTAL} (sagittal) or {LATERAL} (lateral), got {axis!r}")
        if axis == SAGITTAL and (half_length is None or not half_length > 0):
            raise ValueError(f"StepAdjuster: the sagittal axis needs the sole's half length > 0, got {half_length!r}")
        tr = plan.trajectory
        if tr is None:
            raise ValueError("plan has no trajectory")
        self.plan = plan
        self.gain = float(gain)
        self.config = config or StepAdjustConfig()
        self.kp, self.kd = float(kp), float(kd)
        self.axis = axis
        self.half_length = float(half_length) if half_length is not None else 0.0
        self.authority = self.config.cop_fraction * float(half_width if axis == LATERAL else self.half_length)
        self.max_shift = self.config.max_shift if axis == LATERAL else self.config.sagittal_max_shift
        lat = plan.spec.lateral
        self.width_range = (lat.step_width_min, lat.step_width_max)
        self.passing_width = 2.0 * half_width + self.config.foot_gap
        self.dt = tr.dt
        n = len(tr.t)
        steps = plan.steps
        tau = [round(x.time / self.dt) for x in plan.transitions]
        cop_z = pivot_heights(plan)  # the single-contact step's foothold height at each sample
        self._w2 = np.maximum((plan.spec.gravity + tr.com_acceleration[:, 2]) / (tr.com[:, 2] - cop_z), MIN_OMEGA2)
        self._hold_of_step = {f.step: f for f in plan.footholds if f.step is not None}
        self._swings: dict[int, _Swing] = {}
        self._previous: dict[int, Foothold] = {}
        self._last_step = len(steps) - 1
        for side in Side:
            holds = footholds_of(plan, side)
            for prev, hold in itertools.pairwise(holds):
                self._previous[id(hold)] = prev
                j = hold.step
                if j is None or j == 0 or prev.lift_time is None or j > len(tau):
                    continue
                lift = prev.lift_time
                stance = next(
                    f
                    for f in plan.footholds
                    if f.foot is side.other and f.land_time <= lift and (f.lift_time is None or f.lift_time > lift)
                )
                k_tau = min(tau[j - 1], n - 1)
                k_apex = min(round(steps[j].apex_time / self.dt), n - 1)
                w = np.sqrt(self._w2[k_tau:k_apex])
                phi_b = np.eye(2)
                for wk in w:  # the open-loop map, sample by sample
                    c, s = math.cosh(wk * self.dt), math.sinh(wk * self.dt)
                    phi_b = np.array([[c, s / wk], [wk * s, c]]) @ phi_b
                x_range = _x_range(plan, hold, self.half_length, self.max_shift if axis == SAGITTAL else 0.0)
                self._swings[id(hold)] = _Swing(hold, stance, j, lift, k_tau, phi_b, _plane_of(plan, hold), x_range)
        self._target: dict[int, float] = {}  # id(foothold) -> O_j
        self._landed: dict[int, float] = {}  # id(foothold) -> L_j
        self._last = -math.inf
        self._windows = self._blend_windows()
        self.replans: list[Replan] = replans if replans is not None else []

    # ----------------------------------------------------------------- offsets

    def _offset(self, step: int) -> float:
        """O of a step: where it landed, else its target, else the previous step's (translation kept)."""
        for j in range(step, 0, -1):
            hold = self._hold_of_step.get(j)
            if hold is None:
                continue
            key = id(hold)
            if key in self._landed:
                return self._landed[key]
            if key in self._target:
                return self._target[key]
        hold = self._hold_of_step.get(0)
        return 0.0 if hold is None else self._landed.get(id(hold), 0.0)

    def offset(self, hold: Foothold) -> float:
        """O of a foothold (module docstring), in [m]: 0 for the footholds stood on at the start,
        the last step's for the stop stance.
        """
        if hold.land_time <= 0.0:
            return 0.0
        if hold.step is not None:
            return self._offset(hold.step)
        return self._landed.get(id(hold), self._offset(self._last_step))

    def target(self, hold: Foothold) -> tuple[float, float, float]:
        """Where the controller sends the foot for ``hold``: the plan's foothold, translated along
        this adjuster's axis (and up or down its board's plane).
        """
        d = self.offset(hold)
        out = list(hold.position)
        sw = self._swings.get(id(hold))
        if sw is not None and sw.plane is not None and d:
            x, y = hold.position[0], hold.position[1]
            moved = (x + d, y) if self.axis == SAGITTAL else (x, y + d)
            out[2] += sw.plane(*moved) - sw.plane(x, y)
        out[self.axis] += d
        return (out[0], out[1], out[2])

    def com_offset(self, t: float) -> tuple[float, float, float]:
        """O_c and its first two time derivatives at plan time ``t`` (module docstring)."""
        for i, (start, end) in enumerate(self._windows):
            if t < start:
                return self._offset(i), 0.0, 0.0
            if t < end:
                a, b = self._offset(i), self._offset(i + 1)
                span = end - start
                s, ds, dds = (float(v[0]) for v in min_jerk(np.array([(t - start) / span])))
                return a + (b - a) * s, (b - a) * ds / span, (b - a) * dds / span**2
        return self._offset(len(self._windows)), 0.0, 0.0

    def _blend_windows(self) -> list[tuple[float, float]]:
        """Per transition i, the interval over which O_c blends from step i's offset to i+1's."""
        by_index = {w.index: (w.start, w.end) for w in self.plan.double_support}
        out = []
        for i, tr_ in enumerate(self.plan.transitions):
            start, end = by_index.get(i, (tr_.time, tr_.time))
            if end - start < self.config.blend:
                mid = 0.5 * (start + end)
                start, end = mid - 0.5 * self.config.blend, mid + 0.5 * self.config.blend
            out.append((start, end))
        return out

    def swing_offset(self, hold: Foothold, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Offset (position, velocity, acceleration) of the swinging sole's reference towards
        ``hold``: from where the foot really stood to its target, by the swing's profile s(t).
        """
        previous = self._previous.get(id(hold))
        zero = np.zeros(3)
        if previous is None or previous.lift_time is None:
            return zero, zero.copy(), zero.copy()
        start = np.zeros(3)
        start[self.axis] = self._landed.get(id(previous), 0.0)
        tgt = self.target(hold)
        end = np.zeros(3)
        end[self.axis] = tgt[self.axis] - hold.position[self.axis]
        end[2] = tgt[2] - hold.position[2]
        sw_spec = self.plan.spec.swing
        profile = horizontal_profile(
            np.array([t]), previous.lift_time, hold.land_time, sw_spec.lift_fraction, sw_spec.land_fraction
        )
        s, ds, dds = (float(v[0]) for v in profile)
        d = end - start
        return start + d * s, d * ds, d * dds

    # ----------------------------------------------------------------- events

    def landed(self, hold: Foothold, position: FloatArray) -> None:
        """Record where a foot landed on ``hold`` (the sole site's position), in [m]."""
        self._landed[id(hold)] = float(position[self.axis]) - hold.position[self.axis]

    def update(
        self,
        t: float,
        k: int,
        com: FloatArray,
        com_velocity: FloatArray,
        phases: Mapping[Side, FootPhase],
        sole: Mapping[Side, FloatArray],
    ) -> None:
        """Replan a swinging foot's foothold from the measured CoM when due (module docstring).

        Args:
            t: plan time, in [s].
            k: its sample on the plan's grid.
            com: the measured CoM (world), in [m].
            com_velocity: its velocity, in [m/s].
            phases: the schedule's phases this tick.
            sole: per side the sole site's position, in [m].
        """
        if t - self._last < self.config.period - 1e-9:
            return
        for side in Side:
            phase = phases[side]
            sw = None if phase.stance else self._swings.get(id(phase.foothold))
            if sw is None:
                continue
            span = sw.hold.land_time - sw.lift
            if span <= 0 or not 0.0 <= (t - sw.lift) / span <= self.config.freeze or not phases[side.other].stance:
                continue
            self._last = t
            self._replan(t, k, sw, com, com_velocity, float(sole[side.other][self.axis]))

    def _replan(
        self, t: float, k: int, sw: _Swing, com: FloatArray, com_velocity: FloatArray, stance_at: float
    ) -> None:
        tr = self.plan.trajectory
        assert tr is not None
        ax = self.axis
        c, cd, _ = self.com_offset(t)
        e = float(com[ax] - tr.com[k, ax] - c)
        ed = float(com_velocity[ax] - tr.com_velocity[k, ax] - cd)
        e0, ed0 = e, ed
        # the stance foot really stands at its own offset; relative to the translated plan:
        cop = (stance_at - sw.stance.position[ax]) - c
        dt, kp, kd, lim = self.dt, self.kp, self.kd, self.authority
        for kk in range(k, max(sw.k_tau, k)):
            w2 = self._w2[kk]
            u = min(max(e + (kp * e + kd * ed) / w2, cop - lim), cop + lim)
            ed += w2 * (e - u) * dt
            e += ed * dt
        pb = sw.phi_b
        delta0 = e + pb[1, 1] / pb[1, 0] * ed if pb[1, 0] else 0.0
        move = self.gain * math.copysign(max(abs(delta0) - lim, 0.0), delta0)
        clamped = abs(move) > self.max_shift
        move = max(-self.max_shift, min(self.max_shift, move))
        hold = sw.hold
        new = self._offset(sw.step - 1) + move
        if ax == LATERAL:
            new, bounded = self._lateral_bounds(sw, new, stance_at)
        else:
            lo, hi = sw.x_range
            bounded = not lo <= hold.position[0] + new <= hi
            new = min(max(hold.position[0] + new, lo), hi) - hold.position[0]
        clamped = clamped or bounded
        key = id(hold)
        old = self._target.get(key, self._offset(sw.step - 1))
        if abs(new - old) < RECORD_CHANGE:
            return
        self._target[key] = new
        self.replans.append(
            Replan(
                t,
                sw.step,
                hold.foot,
                AXIS_NAMES[ax],
                (float(com[ax]), float(com_velocity[ax])),
                (e0, ed0),
                hold.position[ax],
                hold.position[ax] + old,
                hold.position[ax] + new,
                clamped,
            )
        )

    def _lateral_bounds(self, sw: _Swing, new: float, stance_y: float) -> tuple[float, bool]:
        """The lateral offset ``new`` within the step-width range from the stance foot, the soles'
        width plus the gap and the legs-uncrossed rule (module docstring); and whether it was
        bounded.
        """
        w_min, w_max = self.width_range
        previous = self._previous[id(sw.hold)]
        lift_y = previous.position[1] + self._landed.get(id(previous), 0.0)
        # the soles do not touch at landing, and the swing passes the stance foot half-way between
        # its lift-off and landing widths
        w_min = max(w_min, self.passing_width, 2.0 * self.passing_width - sw.hold.foot.sign * (lift_y - stance_y))
        hold = sw.hold
        width = hold.foot.sign * (hold.position[1] + new - stance_y)
        if w_min <= width <= w_max:
            return new, False
        width = min(max(width, w_min), w_max)
        return stance_y + hold.foot.sign * width - hold.position[1], True
