r"""The legs' reach, as the planner sees it: hip-to-ankle distance and ankle pitch of every foot in
contact, for a plan's CoM and sole poses (a kinematic check of the PIPM plan; the paper has none,
and the authors' animation hides over-extension by taking the real part of the knee angle).

Model (stated; the numbers come from the spec's ``[reach]`` table, :class:`~planner.spec.ReachSpec`,
which the presets fill from the robot's description):

* the hip joint centres are the CoM moved back by ``com_ahead_of_hip``, lowered by
  ``com_above_hip`` and moved ``hip_width`` to either side along the world y axis (an upright
  pelvis facing +x). The presets take both offsets at the robot's standing keyframe, near which
  the IK's walking postures stay: on a 0.4 m heel-to-toe walk the IK's hips were on average 19 mm
  behind and 11.5 mm below a model with the straight-leg offsets (0 and 98 mm; the keyframe's
  are 21.9 and 107.1 mm);
* the ankle joint centre of a sole with pose (c, R) is a = c + R (ankle_x, 0, ankle_height);
* the leg is a thigh-shank chain whose knee flexes forward, at least ``knee_min``, so the
  hip-to-ankle distance d reaches at most

  .. math:: L = \sqrt{l_t^2 + l_s^2 + 2 l_t l_s \cos(\text{knee}_{min})},

  and the *slack* of a foot is L - d (the reach left; the plan wants at least ``margin``);
* in the sole's x-z plane the hip-ankle line leans forward from the sole normal by
  lean = atan2(v_x, v_z), v = R^T (hip - a), and the shank leans a further
  beta = acos((l_s^2 + d^2 - l_t^2) / (2 l_s d)), so the ankle's dorsiflexion is lean + beta
  (negative: plantarflexion). A foot rolled toes-down about its toe by p tilts its normal
  forward by p, which is how toe-off relieves the trailing ankle (:mod:`planner.rolling`);
* the knee's flexion is the chain's interior angle's supplement,
  knee = pi - acos((l_t^2 + l_s^2 - d^2) / (2 l_t l_s)), and a leg folds at most to
  ``knee_flexion - knee_margin``: d >= F, the :func:`fold_length` (a swinging leg passing close
  under its hip, over a riser, folds most).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from planner.hip_model import hip_centres
from planner.plan import ContactMode, Foothold, StepReach, Trajectory
from planner.rotations import matrices_from_quats
from planner.side import Side
from planner.spec import ReachSpec

FloatArray = NDArray[np.float64]
Soles = Mapping[Side, tuple[FloatArray, FloatArray]]  # per side: sole positions (N, 3), rotations (N, 3, 3)


def reach_length(r: ReachSpec) -> float:
    """L of the module docstring: the longest hip-to-ankle distance, m."""
    return math.sqrt(r.thigh**2 + r.shank**2 + 2.0 * r.thigh * r.shank * math.cos(r.knee_min))


def fold_length(r: ReachSpec) -> float:
    """F of the module docstring: the shortest hip-to-ankle distance, m (the knee flexed to
    ``knee_flexion - knee_margin``).
    """
    knee = r.knee_flexion - r.knee_margin
    return math.sqrt(r.thigh**2 + r.shank**2 + 2.0 * r.thigh * r.shank * math.cos(knee))


def knee_of(distance: FloatArray, r: ReachSpec) -> FloatArray:
    """The knee flexion (rad) of legs whose hip-to-ankle distance is ``distance``, m (clipped to
    the chain's range).
    """
    cos_inner = (r.thigh**2 + r.shank**2 - np.asarray(distance, dtype=float) ** 2) / (2.0 * r.thigh * r.shank)
    return np.pi - np.arccos(np.clip(cos_inner, -1.0, 1.0))


def hips(com: FloatArray, side: Side, r: ReachSpec, soles: Soles | None = None) -> FloatArray:
    """Hip joint centres (N, 3) of ``side`` for CoM positions (N, 3), m. ``soles`` (per side, the
    sole positions (N, 3) and rotations (N, 3, 3) at the same samples) are needed by
    ``r.hip_model = "segments"`` (:mod:`planner.hip_model`); the keyframe model ignores them.
    """
    if r.hip_model != "keyframe":
        return hip_pair(com, r, soles)[side]
    out = np.array(com, dtype=float, copy=True)
    out[:, 0] -= r.com_ahead_of_hip
    out[:, 2] -= r.com_above_hip
    out[:, 1] += side.sign * r.hip_width
    return out


def hip_pair(com: FloatArray, r: ReachSpec, soles: Soles | None = None) -> dict[Side, FloatArray]:
    """:func:`hips` of both sides (the segment model's fixed point solved once)."""
    if r.hip_model == "keyframe":
        return {side: hips(com, side, r) for side in Side}
    if soles is None:
        raise ValueError("hip_model 'segments' needs the soles")
    feet = {s: (ankles(pos, rot, r), np.asarray(rot, dtype=float)) for s, (pos, rot) in soles.items()}
    return hip_centres(com, r, feet)


def ankles(position: FloatArray, rotation: FloatArray, r: ReachSpec) -> FloatArray:
    """Ankle joint centres (N, 3) of soles at ``position`` (N, 3) with ``rotation`` (N, 3, 3), m."""
    local = np.array([r.ankle_x, 0.0, r.ankle_height])
    return np.asarray(position, dtype=float) + np.asarray(rotation, dtype=float) @ local


def leg(hip: FloatArray, ankle: FloatArray, rotation: FloatArray, r: ReachSpec) -> tuple[FloatArray, FloatArray]:
    """(slack L - d, dorsiflexion lean + beta) per sample (module docstring): m and rad."""
    v = np.asarray(hip, dtype=float) - np.asarray(ankle, dtype=float)
    d = np.linalg.norm(v, axis=-1)
    local = np.einsum("nji,nj->ni", np.asarray(rotation, dtype=float), v)
    lean = np.arctan2(local[:, 0], local[:, 2])
    cos_beta = (r.shank**2 + d**2 - r.thigh**2) / (2.0 * r.shank * np.maximum(d, 1e-9))
    beta = np.arccos(np.clip(cos_beta, -1.0, 1.0))
    return reach_length(r) - d, lean + beta


def rolled(
    position: FloatArray, rotation: FloatArray, edge: float | FloatArray, pitch: FloatArray
) -> tuple[FloatArray, FloatArray]:
    r"""Sole poses of soles (N, 3), (N, 3, 3) rolled by ``pitch`` (N,) (about the sole's y axis,
    positive toes-down) about the edge ``edge`` m ahead of the sole centre (the toe: ``toe``; the
    heel: ``-heel``), the edge staying put.

    .. math:: c' = c + R (e (1 - \cos p), 0, e \sin p), \qquad R' = R R_y(p).
    """
    p = np.asarray(pitch, dtype=float)
    c, s = np.cos(p), np.sin(p)
    rot = np.asarray(rotation, dtype=float)
    offset = np.column_stack([edge * (1.0 - c), np.zeros_like(p), edge * s])
    ry = np.zeros((len(p), 3, 3))
    ry[:, 0, 0], ry[:, 0, 2], ry[:, 1, 1], ry[:, 2, 0], ry[:, 2, 2] = c, s, 1.0, -s, c
    return np.asarray(position, dtype=float) + np.einsum("nij,nj->ni", rot, offset), rot @ ry


def least_pitch(
    hip: FloatArray,
    position: FloatArray,
    rotation: FloatArray,
    edge: float,
    direction: float,
    cap: float,
    r: ReachSpec,
    ankle: NDArray[np.bool_] | None = None,
    grid: int = 31,
) -> FloatArray:
    """Per sample, the least |pitch| in [0, cap] (sign ``direction``) of a sole rolled about
    ``edge`` at which the leg keeps ``margin`` of slack and the ankle stays ``ankle_margin``
    inside both limits (only where ``ankle`` is True, default everywhere: a swinging ankle is
    free); ``cap`` where none does. Sampled on ``grid`` pitches (1 deg for 30 deg).
    """
    n = len(hip)
    if n == 0:
        return np.zeros(0)
    pitches = np.linspace(0.0, cap, grid)
    rep = (grid, 1)
    pos, rot = rolled(np.tile(position, rep), np.tile(rotation, (grid, 1, 1)), edge, np.repeat(direction * pitches, n))
    slack, dorsi = leg(np.tile(hip, rep), ankles(pos, rot, r), rot, r)
    in_limits = (dorsi <= r.dorsiflexion - r.ankle_margin) & (dorsi >= -(r.plantarflexion - r.ankle_margin))
    if ankle is not None:
        in_limits |= ~np.tile(np.asarray(ankle, dtype=bool), grid)
    ok = ((slack >= r.margin) & in_limits).reshape(grid, n)
    first = np.argmax(ok, axis=0)
    found = ok[first, np.arange(n)]
    return np.where(found, pitches[first], cap)


def sample_legs(tr: Trajectory, r: ReachSpec) -> dict[Side, tuple[FloatArray, FloatArray, FloatArray]]:
    """Per side, (slack, dorsiflexion, hip - ankle (N, 3)) at every sample (the dorsiflexion NaN
    where the foot swings: a swinging ankle is free, but its leg must reach the planned sole at the
    ends of the swing). Sole poses are the trajectory's (rolled where it rolls).
    """
    out = {}
    rots = {side: matrices_from_quats(tr.feet[side].quat) for side in Side}
    pair = hip_pair(tr.com, r, {side: (np.asarray(tr.feet[side].position, dtype=float), rots[side]) for side in Side})
    for side in Side:
        foot = tr.feet[side]
        rot = rots[side]
        hip = pair[side]
        ankle = ankles(foot.position, rot, r)
        slack, dorsi = leg(hip, ankle, rot, r)
        swing = np.asarray(foot.mode) == ContactMode.SWING
        dorsi[swing] = np.nan  # a swinging foot's ankle is free; its leg must still reach
        out[side] = (slack, dorsi, hip - ankle)
    return out


def step_reach(
    tr: Trajectory,
    footholds: tuple[Foothold, ...],
    n_steps: int,
    rolls: list[tuple[str, float, float]],
    r: ReachSpec,
    legs: dict[Side, tuple[FloatArray, FloatArray, FloatArray]],
) -> tuple[StepReach, ...]:
    """The per-step report of :class:`~planner.plan.StepReach`; ``rolls`` are (kind, t_top,
    pitch) of the plan's rolls (:mod:`planner.rolling`), ``legs`` :func:`sample_legs` of ``tr``.
    """
    lands = [next(f.land_time for f in footholds if f.step == k) for k in range(n_steps)]
    bounds = [0.0, *lands[1:], math.inf]
    out = []
    for k in range(n_steps):
        lo, hi = bounds[k], bounds[k + 1]
        sel = (tr.t >= lo) & (tr.t < hi)
        best = (math.inf, math.nan, Side.LEFT)
        dorsi_max, plantar_max, knee_max = -math.inf, -math.inf, 0.0
        for side in Side:
            slack, dorsi, _ = legs[side]
            s, d = slack[sel], dorsi[sel]
            if np.all(np.isnan(s)):
                continue
            knee_max = max(knee_max, float(np.nanmax(knee_of(reach_length(r) - s, r))))
            i = int(np.nanargmin(s))
            if s[i] < best[0]:
                best = (float(s[i]), float(tr.t[sel][i]), side)
            if np.isfinite(d).any():  # the foot is in contact somewhere in the span
                dorsi_max = max(dorsi_max, float(np.nanmax(d)))
                plantar_max = max(plantar_max, float(np.nanmax(-d)))
        toe_off = max((p for kind, tp, p in rolls if kind == "toe_off" and lo <= tp < hi), default=0.0)
        strike = next((p for kind, tp, p in rolls if kind == "strike" and tp == lands[k]), 0.0)
        ok = (
            best[0] >= r.margin - 1e-9
            and dorsi_max <= r.dorsiflexion - r.ankle_margin + 1e-9
            and plantar_max <= r.plantarflexion - r.ankle_margin + 1e-9
            and knee_max <= r.knee_flexion - r.knee_margin + 1e-9
        )
        out.append(StepReach(k, best[0], best[1], best[2], dorsi_max, plantar_max, toe_off, strike, ok, knee_max))
    return tuple(out)


def format_reach(rows: tuple[StepReach, ...], r: ReachSpec) -> str:
    """A text table of a plan's reach report, one line per step."""
    lines = [
        f"reach: legs {reach_length(r):.3f} m hip to ankle (knee >= {math.degrees(r.knee_min):.1f} deg), "
        f"margin {r.margin * 1000:.0f} mm; ankle -{math.degrees(r.plantarflexion):.1f} .. "
        f"+{math.degrees(r.dorsiflexion):.1f} deg dorsiflexion, {math.degrees(r.ankle_margin):.1f} deg kept; "
        f"knee <= {math.degrees(r.knee_flexion):.1f} deg, {math.degrees(r.knee_margin):.1f} deg kept",
        f"{'step':>4s} {'margin mm':>9s} {'at (s)':>7s} {'foot':>5s} {'dorsi deg':>9s} {'plantar deg':>11s} "
        f"{'toe-off deg':>11s} {'strike deg':>10s} {'knee deg':>8s}  verdict",
    ]
    for x in rows:
        why = []
        if x.margin < r.margin - 1e-9:
            why.append(f"{(r.margin - x.margin) * 1000:.1f} mm short of reach")
        if x.dorsiflexion > r.dorsiflexion - r.ankle_margin + 1e-9:
            why.append(
                f"ankle dorsiflexion {math.degrees(x.dorsiflexion - r.dorsiflexion + r.ankle_margin):.1f} deg over"
            )
        if x.plantarflexion > r.plantarflexion - r.ankle_margin + 1e-9:
            over = math.degrees(x.plantarflexion - r.plantarflexion + r.ankle_margin)
            why.append(f"ankle plantarflexion {over:.1f} deg over")
        if x.knee_flexion > r.knee_flexion - r.knee_margin + 1e-9:
            why.append(f"knee flexion {math.degrees(x.knee_flexion - r.knee_flexion + r.knee_margin):.1f} deg over")
        lines.append(
            f"{x.step:4d} {x.margin * 1000:9.1f} {x.time:7.3f} {x.foot.value:>5s} {math.degrees(x.dorsiflexion):9.1f} "
            f"{math.degrees(x.plantarflexion):11.1f} {math.degrees(x.toe_off):11.1f} {math.degrees(x.strike):10.1f} "
            f"{math.degrees(x.knee_flexion):8.1f}  " + ("ok" if x.ok else "OUT OF REACH: " + "; ".join(why))
        )
    bad = [x.step for x in rows if not x.ok]
    lines.append(f"{len(rows)} steps, {len(bad)} out of reach" + (f": {bad}" if bad else ""))
    return "\n".join(lines)


__all__ = [
    "ankles",
    "fold_length",
    "format_reach",
    "hips",
    "knee_of",
    "least_pitch",
    "leg",
    "reach_length",
    "rolled",
    "sample_legs",
    "step_reach",
]
