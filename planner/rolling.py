"""Heel-to-toe: toe-off of the trailing foot, heel or toe strike of the leading foot (not in the
paper; the paper's feet are points).

A *roll* pitches a sole about one of its edges, the edge staying on the foothold
(:func:`planner.reach.rolled`): about the toe (``mode`` ``toe``, pitch > 0, toes down) or the heel
(``heel``, pitch < 0, toes up). Without ``reach.rockers`` rolls happen only in double support and
in the air, never in single support, so the PIPM's pivot in single support is always a flat sole's
CoP and the phase curves, transitions and the lateral search are the paper's; in double support
the CoM follows the quintic window (Eqs. 19-23), which needs no pivot, and the friction check puts
a rolling foot's forces on its edge (:mod:`planner.feasibility`). With ``reach.rockers`` the
single-support pivot follows the sole's heel and toe edges (:class:`planner.motion.Rocker`), and
the rolls with it: a heel strike lasts until the CoM passes the heel edge, a toe-off starts when
the CoM passes the toe edge (the heel lifts), each pitched by at least ``rocker_min``, so the
stance foot is on the edge its pivot is on (after a toe strike on a step down the foot is flat
by the end of the double support and pushes on its heel edge as a flat sole).

* **Toe-off.** The foot that lifts at the end of a double support (and the start stance's rear
  foot) rolls about its toe from the window's start with the minimum-jerk profile
  p(t) = P s(u), u = (t - t_start) / (t_peak - t_start), through lift-off to its peak at
  ``toe_off_peak`` of the swing (the foot keeps turning about its toe as it leaves the ground, so
  the ankle rises towards the hip instead of the knee straightening), and back to flat by
  ``toe_off_swing`` of the swing, p = P (1 - s(u')). P is the least pitch that keeps, at every
  sample of the window, the leg's slack >= ``margin`` and the ankle ``ankle_margin`` inside its
  limits (:func:`planner.reach.least_pitch`), capped at ``toe_off_max``; 0 when the flat foot
  needs none (then nothing changes). The roll starts as late in the window as that allows (the
  latest of 12 starts between the need's onset and the window's start whose pitch covers the
  need): a foot on its toe has no heel to push from, so the double support keeps its whole
  support polygon for as long as it can.
* **In the air** (a ``"swing"`` roll) the sole pitches further toes-down about its toe where the
  swinging ankle needs more dorsiflexion than the toe-off leaves it (the knee flexes most in
  mid-swing): from lift-off to ``toe_off_peak``, held, and back at zero by the earliest time up
  to ``1 - strike_swing`` of the swing that covers the need, capped at ``toe_off_max``.
* **Heel strike / toe strike.** The foot that lands at a window's start builds up a pitch over
  the last ``strike_swing`` of its swing and rolls flat over the window, p = P (1 - s(u)): about
  its heel (toes up), or about its toe on a step down of more than :data:`STEP_DOWN` (the
  landing foothold that much below the trailing one), with P the least pitch the leading leg
  needs in the window, capped at ``strike_max``; it is flat again as early as that allows (the
  earliest of 12 ends between the need's end and the trailing foot's lift-off).

s(u) = 10 u^3 - 15 u^4 + 6 u^5 (zero rate and acceleration at both ends), so the sole pose is
C2 through lift-off and touchdown.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner.plan import ContactMode, Foothold
from planner.reach import hips, least_pitch
from planner.rotations import matrices_from_quats, matrix_from_quat, quat_multiply
from planner.side import Side
from planner.spec import ReachSpec
from planner.swing import min_jerk
from planner.zmp import hull_margin, zmp

FloatArray = NDArray[np.float64]

STEP_DOWN = 0.1  # m: a landing this far below the trailing foothold strikes toe first (IHMC's 0.10 m)
ZMP_MARGIN = 0.005  # m the planned ZMP keeps inside the feet when a toe-off is timed by it
_TINY = 1e-12  # rad, pitches below this are flat


@dataclass(frozen=True)
class Roll:
    """One roll of a foot about an edge (module docstring).

    Attributes:
        foot: which foot.
        kind: ``"toe_off"``, ``"strike"`` or ``"swing"`` (a pitch about the toe in the air only,
            from lift-off, for what the swinging ankle cannot do flat).
        edge: the edge's x ahead of the sole centre, m (toe > 0, heel < 0).
        pitch: the peak pitch P, rad (> 0 toes down, < 0 toes up).
        t_start, t_peak, t_end: the profile rises on [t_start, t_peak] and falls on
            [t_top, t_end] (t_top: t_hold, or t_peak without one), s; t_peak is in the early
            swing (toe-off, swing) or the touchdown (strike).
        foothold: the foothold the foot rolls on (lifts from or lands on).
        t_hold: the pitch stays at its peak on [t_peak, t_hold] (a toe rocker's toe-off, whose
            pitch may rise before lift-off); ``None``: t_peak, no plateau.
    """

    foot: Side
    kind: str
    edge: float
    pitch: float
    t_start: float
    t_peak: float
    t_end: float
    foothold: Foothold
    t_hold: float | None = None

    @property
    def t_top(self) -> float:
        """When the pitch starts to fall from its peak, s."""
        return self.t_peak if self.t_hold is None else self.t_hold

    def profile(self, t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """p, dp/dt, d2p/dt2 at times t (zero outside [t_start, t_end])."""
        t = np.asarray(t, dtype=float)
        p, dp, ddp = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
        top = self.t_top
        rise = (t >= self.t_start) & (t <= self.t_peak)
        fall = (t > top) & (t <= self.t_end)
        if self.t_peak > self.t_start:
            span = self.t_peak - self.t_start
            s, ds, dds = min_jerk((t[rise] - self.t_start) / span)
            p[rise], dp[rise], ddp[rise] = self.pitch * s, self.pitch * ds / span, self.pitch * dds / span**2
        if top > self.t_peak:
            p[(t > self.t_peak) & (t <= top)] = self.pitch
        if self.t_end > top:
            span = self.t_end - top
            s, ds, dds = min_jerk((t[fall] - top) / span)
            p[fall], dp[fall], ddp[fall] = self.pitch * (1 - s), -self.pitch * ds / span, -self.pitch * dds / span**2
        return p, dp, ddp


def _peak(need: FloatArray, share: FloatArray, cap: float) -> float:
    """Least P with P share_i >= need_i for every sample (capped)."""
    want = need > _TINY
    if not np.any(want):
        return 0.0
    with np.errstate(divide="ignore"):
        ratio = np.where(share[want] > 0, need[want] / share[want], np.inf)
    return float(min(cap, np.max(ratio)))


_CANDIDATES = 12  # roll starts (toe-off) or ends (strike) tried, from the latest / earliest


def _first_need(t: FloatArray, need: FloatArray, lift: float) -> float:
    """When the need for a toe-off begins (the lift-off if it never does before)."""
    i = np.flatnonzero(need > _TINY)
    return float(min(t[i[0]], lift)) if len(i) else lift


def _last_need(t: FloatArray, need: FloatArray, land: float) -> float:
    """When the need for a strike ends (the touchdown if it never does after)."""
    i = np.flatnonzero(need > _TINY)
    return float(max(t[i[-1]], land)) if len(i) else land


def _candidates(bound: float, need: float) -> FloatArray:
    """Roll starts (or ends) from the one nearest the need's onset (or end) back to ``bound``."""
    return np.linspace(need, bound, _CANDIDATES)


MIN_RISE = 0.15  # s, the fastest a toe rocker's toe-off reaches its peak


def rise_candidates(template: Roll) -> FloatArray:
    """A toe rocker's toe-off peak times tried, from the latest (the template's) to the fastest."""
    fastest = min(template.t_start + MIN_RISE, template.t_peak)
    return np.linspace(template.t_peak, fastest, _CANDIDATES)


def _fit_rise(need: FloatArray, t: FloatArray, template: Roll, reach: ReachSpec) -> Roll:
    """A toe rocker's toe-off: ``template`` with the latest peak time whose least covering pitch
    covers ``need`` (the pitch then holds until the template's peak time), at least
    ``rocker_min``; the fastest rise at the cap when none does.
    """
    cap = reach.toe_off_max
    last = template
    for t_peak in rise_candidates(template).tolist():
        trial = replace(template, pitch=1.0, t_peak=t_peak, t_hold=template.t_peak)
        shape = trial.profile(t)[0]
        peak = _peak(need, shape, cap)
        last = replace(trial, pitch=max(peak, reach.rocker_min))
        if np.all(peak * shape >= need - _TINY):
            return last
    return replace(last, pitch=cap)


def _fit_air(
    deficit: FloatArray, t: FloatArray, lift: Foothold, t_peak: float, t_end: float, reach: ReachSpec
) -> Roll | None:
    """The swinging sole's extra toes-down pitch about its toe (a ``"swing"`` roll) covering
    ``deficit`` (what the toe-off leaves of the airborne ankle's need at times ``t``): rising from
    lift-off to ``t_peak``, held, falling by a time from ``t_end`` to the last of ``t``: the
    earliest fall that covers, with the least peak there (or, capped at ``toe_off_max``, the least
    uncovered need); ``None`` when nothing is needed.
    """
    if not np.any(deficit > _TINY):
        return None
    assert lift.lift_time is not None
    last = float(t[-1])
    # ranked by (not covered, least peak if covered else least uncovered need)
    best: tuple[tuple[bool, float], Roll] | None = None
    for t_fall in np.linspace(max(t_end, t_peak + MIN_RISE), max(last, t_end), _CANDIDATES).tolist():
        for t_hold in np.linspace(t_peak, max(t_peak, t_fall - MIN_RISE), _CANDIDATES).tolist():
            roll = Roll(lift.foot, "swing", reach.toe, 1.0, lift.lift_time, t_peak, t_fall, lift, t_hold=t_hold)
            shape = roll.profile(t)[0]
            peak = _peak(deficit, shape, reach.toe_off_max)
            uncovered = float(np.max(np.maximum(deficit - peak * shape, 0.0)))
            key = (uncovered > _TINY, uncovered if uncovered > _TINY else peak)
            if best is None or key < best[0]:
                best = (key, replace(roll, pitch=peak))
        if best is not None and not best[0][0]:
            break  # the earliest fall that covers
    assert best is not None
    return best[1] if best[1].pitch > 0 else None


def _fit(
    need: FloatArray, t: FloatArray, cap: float, times: FloatArray, bound: float, template: Roll, moving: str
) -> Roll | None:
    """``template`` (its pitch's sign kept) with its ``moving`` time (``t_start`` or ``t_end``) at
    the first of ``times`` whose least covering pitch (:func:`_peak`, capped) covers ``need`` at the
    samples ``t``; when none does, the first candidate's pitch with that time at ``bound``;
    ``None`` when nothing is needed. A strike's end shapes only its fall after touchdown
    (``t_peak``), so a strike is fitted to the need from touchdown on: a need beyond the cap in
    the air (a landing leg reaching for its foothold) is left uncovered by every end alike, and
    the bound's end held ``inclined``'s stop foot on its heel edge to the end of the plan, the
    plan's ZMP then up to 21 mm outside the support.
    """
    sign = math.copysign(1.0, template.pitch)

    def at(time: float, pitch: float) -> Roll:
        if moving == "t_start":
            return replace(template, pitch=sign * pitch, t_start=time)
        return replace(template, pitch=sign * pitch, t_end=time)

    judged = t >= template.t_peak if moving == "t_end" else np.ones(len(t), dtype=bool)
    fallback: Roll | None = None
    for time in times.tolist():
        shape = np.abs(at(time, 1.0).profile(t)[0])
        peak = _peak(need, shape, cap)
        if peak <= 0:
            return None
        if np.all(peak * shape[judged] >= need[judged] - _TINY):
            return at(time, peak)
        fallback = fallback or at(bound, peak)
    return fallback


@dataclass(frozen=True)
class Support:
    """What timing a toe-off by the plan's ZMP needs (:func:`plan_rolls`).

    Attributes:
        acceleration: the CoM acceleration samples (N, 3), m/s^2.
        gravity: g, m/s^2.
        half_width: half the sole's width, m (the planner takes the spec's ``swing.sole_width``
            less the presets' clearance margin, :data:`planner.body.SOLE_MARGIN`).
    """

    acceleration: FloatArray
    gravity: float
    half_width: float


def _soles(
    flat: Mapping[Side, tuple[FloatArray, FloatArray, NDArray[np.bool_]]], window: NDArray[np.bool_]
) -> dict[Side, tuple[FloatArray, FloatArray]]:
    """Both soles' flat poses over ``window``: the segment hip model's feet (a roll moves an ankle
    by centimetres, which moves the hips by a few millimetres; the check measures the rolled
    soles).
    """
    return {s: (flat[s][0][window], flat[s][1][window]) for s in Side}


def _zmp_start(
    side: Side,
    window: NDArray[np.bool_],
    t: FloatArray,
    com: FloatArray,
    flat: Mapping[Side, tuple[FloatArray, FloatArray, NDArray[np.bool_]]],
    reach: ReachSpec,
    support: Support,
    lift: float,
) -> float:
    """The earliest toe-off start after which the plan's ZMP stays :data:`ZMP_MARGIN` inside the
    support (this foot's toe edge and the other foot's sole while it stands) until ``lift``
    (:mod:`planner.zmp`); the window's start if it always does.
    """
    idx = np.flatnonzero(window & (t <= lift) & flat[side][2])
    if len(idx) == 0:
        return float(t[window][0])
    hw = support.half_width
    toe = np.array([[reach.toe, hw, 0.0], [reach.toe, -hw, 0.0]])
    sole = np.array([[reach.toe, hw, 0.0], [reach.toe, -hw, 0.0], [-reach.heel, hw, 0.0], [-reach.heel, -hw, 0.0]])
    pos, rot = flat[side][0], flat[side][1]
    opos, orot, oon = flat[side.other]
    bad = []
    for i in idx.tolist():
        corners = pos[i] + toe @ rot[i].T
        if oon[i]:
            corners = np.vstack([corners, opos[i] + sole @ orot[i].T])
        p = zmp(com[i : i + 1], support.acceleration[i : i + 1], np.array([corners[:, 2].mean()]), support.gravity)[0]
        bad.append(hull_margin(p, corners[:, :2]) < ZMP_MARGIN)
    late = idx[np.array(bad)]
    return float(t[window][0]) if len(late) == 0 else float(min(t[late[-1]] + (t[1] - t[0]), lift))


def plan_rolls(
    footholds: Sequence[Foothold],
    t: FloatArray,
    com: FloatArray,
    reach: ReachSpec,
    t_move: float,
    flat: Mapping[Side, tuple[FloatArray, FloatArray, NDArray[np.bool_]]],
    rockers: Mapping[tuple[int, str], float] | None = None,
    support: Support | None = None,
) -> list[Roll]:
    """The rolls of a plan (module docstring): its footholds in time order, the sample times, the
    CoM samples (N, 3), ``t_move``, when the start stance stops resting, and per side the flat
    feet's sole positions (N, 3), rotations (N, 3, 3) and contact (N,) (footholds and swings).
    The pitches are chosen over every sample the roll covers, the swing's included (there the edge
    is taken on the swinging sole; for a strike only the leg's reach counts in the air, for a
    toe-off the ankle too: a flat sole far behind the hip early in the swing needs a dorsiflexion
    the ankle does not have). ``rockers`` maps (step, ``"heel"`` or ``"toe"``) to the time the CoM
    passes that step's rocker edge (``reach.rockers``): the toe-off then starts there and the
    strike ends there, each by at least ``rocker_min``. With ``support`` a toe-off without a
    rocker starts no earlier than the plan's ZMP allows (:func:`_zmp_start`): a foot on its toe
    leaves the ZMP only its toe edge and the other sole, and the start stance's toe-off, timed by
    the legs' reach alone, put the ZMP up to 55 mm outside the feet (0.6 m steps at 0.63 m/s).
    """
    rolls: list[Roll] = []
    rockers = rockers or {}
    by_side = {side: [f for f in footholds if f.foot is side] for side in Side}
    for side in Side:
        mine = by_side[side]
        for a, b in itertools.pairwise(mine):
            if a.lift_time is None:
                continue
            other = [f for f in by_side[side.other] if f.land_time <= a.lift_time and f.land_time > a.land_time]
            lead = other[-1] if other else None
            # toe-off: from the landing of the foot ahead (or the end of the rest) to lift-off
            t0 = max(t_move, lead.land_time) if lead is not None and a.land_time < lead.land_time else t_move
            t0 = max(t0, a.land_time)
            swing = b.land_time - a.lift_time
            t_peak = a.lift_time + reach.toe_off_peak * swing
            t_end = a.lift_time + reach.toe_off_swing * swing
            t_toe = rockers.get((a.step, "toe")) if a.step is not None else None
            if t_toe is not None:
                t0 = min(t0, t_toe)
            window = (t >= t0) & (t <= t_end)
            if np.any(window) and a.lift_time > t0:
                pos, rot, on = flat[side][0][window], flat[side][1][window], flat[side][2][window]
                hip = hips(com[window], side, reach, _soles(flat, window))
                need = least_pitch(hip, pos, rot, reach.toe, 1.0, reach.toe_off_max, reach, on)
                tw = t[window]
                template = Roll(side, "toe_off", reach.toe, 1.0, t0, t_peak, t_end, a)
                best: Roll | None
                if t_toe is not None:
                    # toe rocker: the pivot is on the toe edge from t0 on (the heel lifts), so the
                    # roll starts there, by at least rocker_min; it reaches its peak as late as
                    # the need allows (at the latest in the early swing, at the earliest
                    # MIN_RISE after t0) and holds it until then
                    best = _fit_rise(need, tw, template, reach)
                else:
                    bound = t0
                    if support is not None:
                        bound = _zmp_start(side, window, t, com, flat, reach, support, a.lift_time)
                    best = _fit(
                        need,
                        tw,
                        reach.toe_off_max,
                        _candidates(bound, max(_first_need(tw, need, a.lift_time), bound)),
                        bound,
                        replace(template, t_start=bound),
                        "t_start",
                    )
                if best is not None:
                    rolls.append(best)
                # in the air the ankle counts too: a flat sole far behind the hip early in the
                # swing needs more dorsiflexion than the ankle has, so the sole pitches further
                # toes-down about its toe after lift-off (never on the ground: no CoP on the toe
                # for an air-borne need), for as long into the swing as the knee's flexion needs
                # it (at most until the strike may begin)
                air = (t > a.lift_time) & (t <= a.lift_time + (1.0 - reach.strike_swing) * swing) & ~flat[side][2]
                if np.any(air):
                    hip_air = hips(com[air], side, reach, _soles(flat, air))
                    need_air = least_pitch(
                        hip_air, flat[side][0][air], flat[side][1][air], reach.toe, 1.0, reach.toe_off_max, reach
                    )
                    have = best.profile(t[air])[0] if best is not None else np.zeros(int(np.sum(air)))
                    extra = _fit_air(np.maximum(need_air - have, 0.0), t[air], a, t_peak, t_end, reach)
                    if extra is not None:
                        rolls.append(extra)
            # strike: b lands at b.land_time; it rolls flat by the lift of the trailing foot
            trailing = [f for f in by_side[side.other] if f.land_time <= b.land_time]
            if not trailing:
                continue
            rear = trailing[-1]
            t1 = rear.lift_time if rear.lift_time is not None else t[-1]
            down = rear.position[2] - b.position[2] > STEP_DOWN
            # heel rocker: a heel strike lasts until the CoM passes the heel edge (after a toe
            # strike on a step down the flat sole pushes on its heel edge meanwhile)
            t_heel = rockers.get((b.step, "heel")) if b.step is not None and not down else None
            if t_heel is not None:
                t1 = max(t1, t_heel)
            t_start = b.land_time - reach.strike_swing * swing
            window = (t >= t_start) & (t <= t1)
            if not np.any(window) or t1 <= b.land_time:
                continue
            edge, direction = (reach.toe, 1.0) if down else (-reach.heel, -1.0)
            pos, rot, on = flat[side][0][window], flat[side][1][window], flat[side][2][window]
            hip = hips(com[window], side, reach, _soles(flat, window))
            need = least_pitch(hip, pos, rot, edge, direction, reach.strike_max, reach, on)
            tw = t[window]
            template = Roll(side, "strike", edge, direction, t_start, b.land_time, t1, b)
            strike: Roll | None
            if t_heel is not None:
                # heel rocker: the pivot is on the heel edge until t_heel, so the foot is flat
                # again only then, by at least rocker_min
                peak = _peak(need, np.abs(template.profile(tw)[0]), reach.strike_max)
                strike = replace(template, pitch=-max(peak, reach.rocker_min))
            else:
                strike = _fit(
                    need,
                    tw,
                    reach.strike_max,
                    _candidates(t1, _last_need(tw, need, b.land_time)),
                    t1,
                    template,
                    "t_end",
                )
            if strike is not None:
                rolls.append(strike)
    return rolls


def apply_rolls(
    rolls: Sequence[Roll],
    side: Side,
    t: FloatArray,
    position: FloatArray,
    quat: FloatArray,
    velocity: FloatArray,
    acceleration: FloatArray,
    angular_velocity: FloatArray,
    contact: NDArray[np.bool_],
) -> tuple[FloatArray, NDArray[np.int8]]:
    """Add ``side``'s rolls to its flat-foot trajectory in place; returns (pitch, mode) per sample.

    On the foothold the sole rolls about the edge exactly (:func:`planner.reach.rolled`); in the
    air the same offset and pitch are added to the swing's pose (the swing's orientation R_sw(t)
    then rotated by R_y(p), the offset taken in the foothold's frame), so the pose is continuous
    at lift-off and touchdown. Velocities and accelerations are the analytic derivatives.
    """
    pitch = np.zeros(len(t))
    edge_of = np.zeros(len(t))
    for roll in (r for r in rolls if r.foot is side):
        sel = np.flatnonzero((t >= roll.t_start) & (t <= roll.t_end))
        if len(sel) == 0:
            continue
        p, dp, ddp = roll.profile(t[sel])
        r_f = matrix_from_quat(np.array(roll.foothold.quat))
        e = roll.edge
        c, s = np.cos(p), np.sin(p)
        off = np.column_stack([e * (1 - c), np.zeros_like(p), e * s])
        d_off = np.column_stack([e * s * dp, np.zeros_like(p), e * c * dp])
        dd_off = np.column_stack([e * (c * dp**2 + s * ddp), np.zeros_like(p), e * (-s * dp**2 + c * ddp)])
        position[sel] += off @ r_f.T
        velocity[sel] += d_off @ r_f.T
        acceleration[sel] += dd_off @ r_f.T
        r_now = matrices_from_quats(quat[sel])
        angular_velocity[sel] += r_now[:, :, 1] * dp[:, None]
        qy = np.column_stack([np.cos(p / 2), np.zeros_like(p), np.sin(p / 2), np.zeros_like(p)])
        quat[sel] = quat_multiply(quat[sel], qy)
        pitch[sel] += p
        edge_of[sel] = np.where(np.abs(p) > _TINY, e, edge_of[sel])
    mode = np.full(len(t), ContactMode.SWING, dtype=np.int8)
    mode[contact] = ContactMode.FLAT
    mode[contact & (np.abs(pitch) > _TINY) & (edge_of > 0)] = ContactMode.TOE
    mode[contact & (np.abs(pitch) > _TINY) & (edge_of < 0)] = ContactMode.HEEL
    return pitch, mode


__all__ = ["STEP_DOWN", "ZMP_MARGIN", "Roll", "Support", "apply_rolls", "plan_rolls"]
