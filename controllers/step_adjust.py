r"""Lateral foothold replanning from the measured CoM state (Eq. 18 closed around the plan).

The planner chooses each lateral foothold so that the lateral CoM velocity is zero when the CoM
crosses that step's apex (Sec. III-B, Eq. 18, Algorithm 1), from the *planned* state at the
transition. Here the same condition is solved again while a foot swings, from the *measured*
state, and the rest of the walk becomes the plan *translated* laterally.

**The translated plan.** Every foothold j gets a lateral offset O_j from the plan's (its target
is the planned foothold + O_j, and the vertical change of its board's plane there). By default
O_j is the offset L_{j-1} at which the previous step really landed (the translation persists).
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
spec's step-width range from where the stance foot really is, and so that the swinging sole passes
the stance sole with ``foot_gap`` between them: the swing's lateral and horizontal profiles are the
same min-jerk s(t), so it passes the stance foot (s = 1/2) half-way between its lift-off and
landing widths, and that mean must be at least the sole's width plus the gap (the legs do not
cross). It is recomputed every ``period``
while the swing is younger than ``freeze``, then held.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from controllers.phases import footholds_of
from controllers.schedule import FootPhase
from planner.plan import Foothold, Plan
from planner.side import Side
from planner.swing import horizontal_profile, min_jerk

FloatArray = NDArray[np.float64]

RECORD_CHANGE = 1e-3  # m: a replan that would move a target less than this keeps the old one
MIN_OMEGA2 = 1e-3  # 1/s^2: floor of the pendulum's omega^2 (never met on a valid plan)


@dataclass(frozen=True)
class StepAdjustConfig:
    """Settings of :class:`StepAdjuster` (module docstring); its gain is ``WBCConfig.lateral_replan``.

    Attributes:
        period: time between replans of a swinging foot's foothold, in [s].
        freeze: fraction of the swing after which the foothold is held, in (0, 1].
        max_shift: largest move of a foothold from the previous step's offset, in [m].
        cop_fraction: the ankle's authority d as a fraction of the sole's half width, in [0, 1].
        blend: shortest CoM reference blend between two steps' offsets, in [s].
        foot_gap: least lateral gap between the two soles' inner edges as the swinging foot
            passes the stance foot, in [m] (module docstring).
    """

    period: float = 0.01
    freeze: float = 0.8
    max_shift: float = 0.2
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
        if not (math.isfinite(self.max_shift) and self.max_shift >= 0):
            raise ValueError(f"StepAdjustConfig.max_shift must be finite and >= 0, got {self.max_shift!r}")
        if not (math.isfinite(self.foot_gap) and self.foot_gap >= 0):
            raise ValueError(f"StepAdjustConfig.foot_gap must be finite and >= 0, got {self.foot_gap!r}")
        if not (0 <= self.cop_fraction <= 1):
            raise ValueError(f"StepAdjustConfig.cop_fraction must be in [0, 1], got {self.cop_fraction!r}")


@dataclass(frozen=True)
class Replan:
    """One move of a foothold by the replanning.

    Attributes:
        time: when, in [s].
        step: the spec step whose foothold moved.
        side: the foot travelling to it.
        com: the measured CoM (y, ẏ), in [m], [m/s].
        deviation: the measured deviation (e, ė) from the translated plan, in [m], [m/s].
        planned_y: the plan's lateral foothold, in [m].
        old_y, new_y: the target before and after, in [m].
        clamped: the move was bounded (``max_shift`` or the step-width range).
    """

    time: float
    step: int
    side: Side
    com: tuple[float, float]
    deviation: tuple[float, float]
    planned_y: float
    old_y: float
    new_y: float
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


def _plane_of(plan: Plan, hold: Foothold) -> Callable[[float, float], float] | None:
    index = plan.terrain.board_index(hold.position[0], hold.position[1])
    if index is None:
        return None
    board = plan.terrain.boards[index]
    return lambda x, y: float(np.asarray(board.plane_height(x, y)).item())


class StepAdjuster:
    """Stateful per run (module docstring): call :meth:`update` once per tick with the measured
    CoM, :meth:`landed` at each touchdown, then read :meth:`com_offset`, :meth:`swing_offset` and
    :meth:`target`.

    Args:
        plan: the plan being walked.
        gain: the replanning gain (``WBCConfig.lateral_replan``), > 0.
        kp, kd: the CoM task's PD gains, in [1/s^2], [1/s].
        half_width: the sole's half width, in [m].
        config: settings.
    """

    def __init__(
        self, plan: Plan, gain: float, kp: float, kd: float, half_width: float, config: StepAdjustConfig | None = None
    ):
        tr = plan.trajectory
        if tr is None:
            raise ValueError("plan has no trajectory")
        self.plan = plan
        self.gain = float(gain)
        self.config = config or StepAdjustConfig()
        self.kp, self.kd = float(kp), float(kd)
        self.authority = self.config.cop_fraction * float(half_width)
        lat = plan.spec.lateral
        self.width_range = (lat.step_width_min, lat.step_width_max)
        self.passing_width = 2.0 * half_width + self.config.foot_gap
        self.dt = tr.dt
        n = len(tr.t)
        steps = plan.steps
        tau = [round(x.time / self.dt) for x in plan.transitions]
        bounds = [0, *tau, n]
        cop_z = np.empty(n)  # the single-contact step's foothold height at each sample
        for i, step in enumerate(steps):
            cop_z[min(bounds[i], n) : min(bounds[i + 1], n)] = step.cop[2]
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
                self._swings[id(hold)] = _Swing(hold, stance, j, lift, k_tau, phi_b, _plane_of(plan, hold))
        self._target: dict[int, float] = {}  # id(foothold) -> O_j
        self._landed: dict[int, float] = {}  # id(foothold) -> L_j
        self._last = -math.inf
        self._windows = self._blend_windows()
        self.replans: list[Replan] = []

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
        """Where the controller sends the foot for ``hold``: the plan's foothold, translated."""
        d = self.offset(hold)
        sw = self._swings.get(id(hold))
        dz = 0.0
        if sw is not None and sw.plane is not None and d:
            x, y = hold.position[0], hold.position[1]
            dz = sw.plane(x, y + d) - sw.plane(x, y)
        return (hold.position[0], hold.position[1] + d, hold.position[2] + dz)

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
        start[1] = self._landed.get(id(previous), 0.0)
        tgt = self.target(hold)
        end = np.array([0.0, tgt[1] - hold.position[1], tgt[2] - hold.position[2]])
        profile = horizontal_profile(
            np.array([t]), previous.lift_time, hold.land_time, self.plan.spec.swing.lift_fraction
        )
        s, ds, dds = (float(v[0]) for v in profile)
        d = end - start
        return start + d * s, d * ds, d * dds

    # ----------------------------------------------------------------- events

    def landed(self, hold: Foothold, y: float) -> None:
        """Record where a foot landed on ``hold`` (the sole site's y), in [m]."""
        self._landed[id(hold)] = float(y) - hold.position[1]

    def update(
        self,
        t: float,
        k: int,
        com: FloatArray,
        com_velocity: FloatArray,
        phases: Mapping[Side, FootPhase],
        sole_y: Mapping[Side, float],
    ) -> None:
        """Replan a swinging foot's foothold from the measured CoM when due (module docstring).

        Args:
            t: plan time, in [s].
            k: its sample on the plan's grid.
            com: the measured CoM (world), in [m].
            com_velocity: its velocity, in [m/s].
            phases: the schedule's phases this tick.
            sole_y: per side the sole site's lateral position, in [m].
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
            self._replan(t, k, sw, com, com_velocity, sole_y[side.other])

    def _replan(self, t: float, k: int, sw: _Swing, com: FloatArray, com_velocity: FloatArray, stance_y: float) -> None:
        tr = self.plan.trajectory
        assert tr is not None
        c, cd, _ = self.com_offset(t)
        e = float(com[1] - tr.com[k, 1] - c)
        ed = float(com_velocity[1] - tr.com_velocity[k, 1] - cd)
        e0, ed0 = e, ed
        # the stance foot really stands at its own offset; relative to the translated plan:
        cop = (stance_y - sw.stance.position[1]) - c
        dt, kp, kd, lim = self.dt, self.kp, self.kd, self.authority
        for kk in range(k, max(sw.k_tau, k)):
            w2 = self._w2[kk]
            u = min(max(e + (kp * e + kd * ed) / w2, cop - lim), cop + lim)
            ed += w2 * (e - u) * dt
            e += ed * dt
        pb = sw.phi_b
        delta0 = e + pb[1, 1] / pb[1, 0] * ed if pb[1, 0] else 0.0
        move = self.gain * math.copysign(max(abs(delta0) - lim, 0.0), delta0)
        cfg = self.config
        w_min, w_max = self.width_range
        previous = self._previous[id(sw.hold)]
        lift_y = previous.position[1] + self._landed.get(id(previous), 0.0)
        # the swing passes the stance foot half-way between its lift-off and landing widths
        w_min = max(w_min, 2.0 * self.passing_width - sw.hold.foot.sign * (lift_y - stance_y))
        clamped = abs(move) > cfg.max_shift
        move = max(-cfg.max_shift, min(cfg.max_shift, move))
        hold = sw.hold
        new = self._offset(sw.step - 1) + move
        width = hold.foot.sign * (hold.position[1] + new - stance_y)
        if not w_min <= width <= w_max:
            width = min(max(width, w_min), w_max)
            new = stance_y + hold.foot.sign * width - hold.position[1]
            clamped = True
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
                (float(com[1]), float(com_velocity[1])),
                (e0, ed0),
                hold.position[1],
                hold.position[1] + old,
                hold.position[1] + new,
                clamped,
            )
        )
