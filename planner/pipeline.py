"""The planner: spec -> plan (the paper's Fig. 8 pipeline, plus start and stop).

1. Terrain and CoM surface from the spec (:mod:`planner.terrain`, :mod:`planner.surface`).
2. Sagittal phase curves of each step by forward/backward integration from its apex
   (:mod:`planner.motion`), transitions where adjacent curves meet (:mod:`planner.transition`).
3. Lateral motion with the sagittal timing (Eq. 13) and, step by step, the lateral footholds by
   the search of Eq. 18 / Algorithm 1 (:mod:`planner.lateral`). With tilted footholds the CoP
   height depends on the lateral position tried, so each trial re-solves step k+1's sagittal
   curve and its transition.
4. Start and stop stances (:mod:`planner.stance`), multi-contact windows (Eqs. 19-23,
   :mod:`planner.quintic`), time trajectories and swing feet (:mod:`planner.swing`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from planner import reach_band
from planner.body import SOLE_MARGIN
from planner.budget import MEMORY_LIMIT, check_plan_size, samples
from planner.errors import PlanError
from planner.lateral import LateralSearchResult, search_lateral
from planner.motion import Rocker, SingleContactMotion, StepMotion
from planner.paper_integrator import PaperStepMotion
from planner.plan import (
    Foothold,
    FootTrajectory,
    LateralSearchInfo,
    Plan,
    PlannedStep,
    Stance,
    StepReach,
    Trajectory,
    Transition,
    VelocityPeaks,
    Window,
    frozen,
    quat4,
    vec3,
)
from planner.quintic import Quintic
from planner.reach import sample_legs, step_reach
from planner.reach_surface import MAX_PASSES, ReachSurface, shortfalls
from planner.rolling import Roll, Support, apply_rolls, plan_rolls
from planner.rotations import matrices_from_quats
from planner.side import Side
from planner.spec import GaitSpec
from planner.stance import stance_junction
from planner.surface import CoMSurface
from planner.swing import plan_swing
from planner.terrain import Terrain, stance_foot_x, terrain_from_spec
from planner.transition import find_transition

FloatArray = NDArray[np.float64]

DEFAULT_FIRST_WIDTH = 0.2  # m, first guess of the step width when there is no previous one
MIN_HALF_WIDTH = 0.01  # m, the least half sole width the ZMP timing of toe-offs assumes

Motion = SingleContactMotion


@dataclass
class _StepState:
    """What is known about a step while planning proceeds."""

    index: int
    foot: Side
    y: float
    cop_z: float
    motion: Motion
    apex_lateral: tuple[float, float]  # (y, ydot) at the apex
    search: LateralSearchResult | None
    apex_time: float = math.nan


@dataclass
class _Switch:
    """The transition from step ``index`` to ``index + 1``."""

    index: int
    x: float
    lateral: tuple[float, float]  # (y, ydot) at the switch
    time: float = math.nan


def build_surface(spec: GaitSpec, terrain: Terrain) -> CoMSurface:
    """The CoM surface: the spec's vertices, or by default the vertices (x_k, z_k + com_height)
    of every step plus the start and stop rest points at com_height above their two feet.
    """
    if spec.surface:
        return CoMSurface.build([(v.x, v.z) for v in spec.surface], spec.surface_blend)
    xs = [s.x for s in spec.steps]
    start_x, stop_x = stance_foot_x(spec)
    h = spec.com_height
    z_at = [terrain.height_at(x, 0.0) for x in xs]
    first = ((start_x + xs[0]) / 2, (terrain.height_at(start_x, 0.0) + z_at[0]) / 2 + h)
    last = ((xs[-1] + stop_x) / 2, (z_at[-1] + terrain.height_at(stop_x, 0.0)) / 2 + h)
    vertices = [first, *[(x, z + h) for x, z in zip(xs, z_at, strict=True)], last]
    return CoMSurface.build(vertices, spec.surface_blend)


class _Planner:
    """One planning run; keeps what succeeded so a failure can return a partial plan."""

    def __init__(self, spec: GaitSpec, memory_limit: float = MEMORY_LIMIT, surface: CoMSurface | None = None) -> None:
        self.spec = spec
        self.memory_limit = memory_limit
        self.terrain = terrain_from_spec(spec)
        self.surface = build_surface(spec, self.terrain) if surface is None else surface
        self.rolls: list[Roll] = []
        self.legs: dict[Side, tuple[FloatArray, FloatArray, FloatArray]] = {}  # reach.sample_legs of the plan
        self.xs = [s.x for s in spec.steps]
        self.start_x, self.stop_x = stance_foot_x(spec)
        self.x_rest_start = (self.start_x + self.xs[0]) / 2
        self.x_rest_stop = (self.xs[-1] + self.stop_x) / 2
        self.steps: list[_StepState] = []
        self.switches: list[_Switch] = []
        self.evaluations = 0

    # -- motions ----------------------------------------------------------------------------
    def cop_z(self, k: int, y: float) -> float:
        """CoP height of step k at lateral position y: read from the terrain at (x_k, y)."""
        return self.terrain.height_at(self.xs[k], y)

    def motion(self, k: int, y: float) -> Motion:
        n = len(self.xs)
        lo = self.xs[k - 1] if k > 0 else self.x_rest_start
        hi = self.xs[k + 1] if k < n - 1 else self.x_rest_stop
        args = (self.surface, self.xs[k], self.cop_z(k, y), self.spec.steps[k].apex_velocity, self.spec.gravity, lo, hi)
        if self.spec.integrator.method == "paper":
            return PaperStepMotion(*args, epsilon=self.spec.integrator.epsilon, label=f"steps[{k}]")
        heel, toe = self.rockers(k, y)
        return StepMotion(*args, label=f"steps[{k}]", heel=heel, toe=toe)

    def rockers(self, k: int, y: float) -> tuple[Rocker | None, Rocker | None]:
        """Step k's heel and toe rockers (``reach.rockers``, :class:`planner.motion.Rocker`): the
        pivot is the edge's midpoint while the CoM is behind the heel edge or past the toe edge
        (moved ``rocker_lead`` inside the edge: the heel lifts before the CoM is over the toes;
        ``steps[k].rocker_lead``, where given, for step k's toe and step k+1's heel).

        Rockers come in pairs across every transition, step k's toe with step k+1's heel, so that
        the two halves of the phase curves around it stay alike (a toe rocker alone slows the
        forward half, and Eq. 18's apex offsets then grow by about 40 % a step), step downs
        included: a foot that lands on its toe there (:data:`planner.rolling.STEP_DOWN`) is flat
        by the end of the double support and pushes on its heel edge as a flat sole until the CoM
        passes it. No heel rocker on the first step (its foot stands from the start), no toe
        rocker on the last (its foot does not lift).
        """
        r = self.spec.reach
        if r is None or not r.rockers:
            return None, None
        axis = matrices_from_quats(self.terrain.foot_quat(self.xs[k], y)[None])[0][:, 0]
        z = self.cop_z(k, y)

        def lead_after(j: int) -> float:
            # the lead of the rocker pair across the transition after step j
            own = self.spec.steps[j].rocker_lead
            return r.rocker_lead if own is None else own

        def at(edge: float, lead_m: float) -> Rocker:
            x_e = self.xs[k] + edge * float(axis[0])
            # the pivot moves the lead inside the edge along the sole (its x on a pitched sole)
            lead = math.copysign(lead_m, edge) * float(axis[0])
            return Rocker(x_e - lead, x_e, z + edge * float(axis[2]))

        heel = at(-r.heel, lead_after(k - 1)) if k > 0 else None
        toe = at(r.toe, lead_after(k)) if k < len(self.xs) - 1 else None
        return heel, toe

    # -- the sagittal + lateral sweep --------------------------------------------------------
    def run(self) -> Plan:
        spec = self.spec
        s0 = spec.steps[0]
        assert s0.y is not None
        m0 = self.motion(0, s0.y)
        self.steps.append(
            _StepState(0, s0.foot, s0.y, self.cop_z(0, s0.y), m0, (spec.initial.com_y, spec.initial.com_vy), None)
        )
        self.x_junction_start, self.t_start = stance_junction(m0, self.x_rest_start, spec.start.duration, "start", 0)
        self.t_move = spec.start.hold
        self.t_junction_start = self.t_move + self.t_start
        self.steps[0].apex_time = self.t_junction_start + m0.duration(self.x_junction_start, self.xs[0])
        for k in range(len(self.xs) - 1):
            self._next_step(k)
        last = self.steps[-1]
        self.x_junction_stop, self.t_stop = stance_junction(
            last.motion, self.x_rest_stop, spec.stop.duration, "stop", last.index
        )
        self.t_junction_stop = last.apex_time + last.motion.duration(self.xs[-1], self.x_junction_stop)
        self.t_rest_stop = self.t_junction_stop + self.t_stop
        self.t_end = self.t_rest_stop + spec.stop.hold
        for k, st in enumerate(self.steps):
            x_in = self.x_junction_start if k == 0 else self.switches[k - 1].x
            x_out = self.x_junction_stop if k == len(self.steps) - 1 else self.switches[k].x
            st.motion.check_support(x_in, x_out)
        check_plan_size(self.t_end, spec.dt, self.memory_limit)
        return self._assemble()

    def _next_step(self, k: int) -> None:
        spec = self.spec
        cur = self.steps[k]
        nxt = spec.steps[k + 1]
        e_apex = np.array([cur.apex_lateral[0] - cur.y, cur.apex_lateral[1]])
        cache: dict[float, tuple[Motion, float, tuple[float, float], FloatArray, FloatArray]] = {}

        def evaluate(y: float) -> float:
            """v_y at step k+1's apex with its foothold at y (Eq. 13 with sagittal timing)."""
            self.evaluations += 1
            m = self.motion(k + 1, y)
            x_s = find_transition(cur.motion, m, k)
            e_s = cur.motion.lateral_map(cur.motion.cop_x, x_s) @ e_apex
            at_switch = (float(e_s[0] + cur.y), float(e_s[1]))
            phi = m.lateral_map(x_s, m.cop_x)
            end = phi @ np.array([at_switch[0] - y, at_switch[1]])
            cache[y] = (m, x_s, at_switch, end, phi)
            return float(end[1])

        if nxt.y is not None:
            evaluate(nxt.y)
            y, result = nxt.y, None
        else:
            prev_width = abs(cur.y - self.steps[k - 1].y) if k > 0 else DEFAULT_FIRST_WIDTH
            width = min(max(prev_width, spec.lateral.step_width_min), spec.lateral.step_width_max)
            guess = cur.y + nxt.foot.sign * width
            result = search_lateral(
                evaluate, guess, lambda yv: -float(cache[yv][4][1, 0]), nxt.foot, cur.y, spec.lateral, k + 1
            )
            y = result.y
            if y not in cache:
                evaluate(y)
        m, x_s, at_switch, end, _ = cache[y]
        switch = _Switch(k, x_s, at_switch)
        switch.time = cur.apex_time + cur.motion.duration(cur.motion.cop_x, x_s)
        self.switches.append(switch)
        state = _StepState(k + 1, nxt.foot, y, self.cop_z(k + 1, y), m, (float(end[0] + y), float(end[1])), result)
        state.apex_time = switch.time + m.duration(x_s, m.cop_x)
        self.steps.append(state)

    # -- output ------------------------------------------------------------------------------
    def _planned_steps(self) -> tuple[PlannedStep, ...]:
        out = []
        for st in self.steps:
            if not math.isfinite(st.apex_time):  # a failed run's step whose timing never came
                continue
            x = self.xs[st.index]
            info = (
                None
                if st.search is None
                else LateralSearchInfo(st.search.iterations, st.search.residual, st.search.method)
            )
            out.append(
                PlannedStep(
                    index=st.index,
                    foot=st.foot,
                    cop=(x, st.y, st.cop_z),
                    quat=quat4(self.terrain.foot_quat(x, st.y)),
                    apex_time=st.apex_time,
                    apex_com=(x, st.apex_lateral[0], float(self.surface.z(x))),
                    apex_velocity=(st.motion.apex_velocity, st.apex_lateral[1]),
                    lateral_search=info,
                    heel_rocker=self._rocker_at(st.index, "heel"),
                    toe_rocker=self._rocker_at(st.index, "toe"),
                )
            )
        return tuple(out)

    def _rocker_at(self, k: int, which: str) -> tuple[float, tuple[float, float, float]] | None:
        """(time, edge midpoint) of step k's heel rocker (when the CoM passes the heel rocker's x,
        ``rocker_lead`` ahead of the heel edge, and the pivot moves to the sole centre) or toe
        rocker (when the CoM passes the toe rocker's x, ``rocker_lead`` behind the toe edge, and
        the heel lifts); ``None`` where the single-contact curve between its transitions does not
        cross it. With multi-contact windows a crossing may fall inside a window, where the CoM
        follows the quintic: the rolls then start (or end) with the window.
        """
        st = self.steps[k]
        rocker = getattr(st.motion, which, None)
        if rocker is None or not math.isfinite(st.apex_time):
            return None
        if which == "toe":
            if k >= len(self.switches) or not rocker.x < self.switches[k].x:
                return None
            t = st.apex_time + st.motion.duration(st.motion.cop_x, rocker.x)
        else:
            if k == 0 or k - 1 >= len(self.switches) or not self.switches[k - 1].x < rocker.x:
                return None
            t = st.apex_time - st.motion.duration(rocker.x, st.motion.cop_x)
        return t, (rocker.cop_x, st.y, rocker.cop_z)

    def _transitions(self) -> tuple[Transition, ...]:
        out = []
        for sw in self.switches:
            v = self.steps[sw.index].motion.velocity(sw.x)
            out.append(
                Transition(
                    index=sw.index,
                    time=sw.time,
                    com=(sw.x, sw.lateral[0], float(self.surface.z(sw.x))),
                    velocity=(v, sw.lateral[1], float(self.surface.dz(sw.x)) * v),
                )
            )
        return tuple(out)

    def partial(self, error: PlanError) -> Plan:
        """The plan of the steps that succeeded, marked incomplete."""
        return Plan(
            spec=self.spec,
            terrain=self.terrain,
            surface=self.surface,
            steps=self._planned_steps(),
            transitions=self._transitions(),
            complete=False,
            failure=str(error),
            info={"integrator": self.spec.integrator.method, "lateral_evaluations": self.evaluations},
        )

    def _windows(self) -> list[Window]:
        f = self.spec.double_support_fraction
        out = []
        for sw in self.switches:
            t_a = self.steps[sw.index].apex_time
            t_b = self.steps[sw.index + 1].apex_time
            out.append(Window(sw.index, sw.time - f * (sw.time - t_a), sw.time + f * (t_b - sw.time)))
        return out

    def _single_contact(self, k: int) -> tuple[float, float, float, tuple[float, float]]:
        """(x_in, x_out, t_in, (y - y_c, ydot) at x_in) of step k's single-contact solution."""
        st = self.steps[k]
        if k == 0:
            x_in, t_in = self.x_junction_start, self.t_junction_start
            e = np.linalg.solve(
                st.motion.lateral_map(x_in, st.motion.cop_x), [st.apex_lateral[0] - st.y, st.apex_lateral[1]]
            )
            lat_in = (float(e[0]), float(e[1]))
        else:
            sw = self.switches[k - 1]
            x_in, t_in = sw.x, sw.time
            lat_in = (sw.lateral[0] - st.y, sw.lateral[1])
        x_out = self.x_junction_stop if k == len(self.steps) - 1 else self.switches[k].x
        return x_in, x_out, t_in, lat_in

    def _sample_single(self, k: int, t: FloatArray) -> dict[str, FloatArray]:
        x_in, x_out, t_in, lat_in = self._single_contact(k)
        st = self.steps[k]
        out = st.motion.sample(x_in, x_out, t - t_in, lat_in)
        out["y"] = out.pop("e") + st.y
        return out

    def _state(self, k: int, t: float) -> FloatArray:
        """(x, y), (xd, yd), (xdd, ydd) of step k's single-contact solution at time t: (3, 2)."""
        s = self._sample_single(k, np.array([t]))
        return np.array([[s["x"][0], s["y"][0]], [s["xd"][0], s["yd"][0]], [s["xdd"][0], s["ydd"][0]]])

    def _assemble(self) -> Plan:
        spec = self.spec
        dt = spec.dt
        n = samples(self.t_end, dt)
        t = np.arange(n, dtype=np.float64) * dt
        xy = np.full((n, 2), np.nan)
        vxy = np.full((n, 2), np.nan)
        axy = np.full((n, 2), np.nan)
        windows = self._windows()
        first, last = self.steps[0], self.steps[-1]
        start_y = spec.start.foot_y if spec.start.foot_y is not None else self.steps[1].y
        stop_y = spec.stop.foot_y if spec.stop.foot_y is not None else self.steps[-2].y
        rest_start = np.array([self.x_rest_start, (start_y + first.y) / 2])
        rest_stop = np.array([self.x_rest_stop, (last.y + stop_y) / 2])

        def fill(
            mask: slice | NDArray[np.intp], p: FloatArray | float, v: FloatArray | float, a: FloatArray | float
        ) -> None:
            xy[mask], vxy[mask], axy[mask] = p, v, a

        def span(lo: float, hi: float) -> slice:
            """Samples with lo <= t < hi."""
            return slice(int(np.searchsorted(t, lo, "left")), int(np.searchsorted(t, hi, "left")))

        # standing still
        fill(span(-np.inf, self.t_move), rest_start, 0.0, 0.0)
        fill(span(self.t_rest_stop, np.inf), rest_stop, 0.0, 0.0)
        # start and stop quintics
        j_start = self._state(0, self.t_junction_start)
        q_start = Quintic.fit(self.t_start, rest_start, 0.0, 0.0, j_start[0], j_start[1], j_start[2])
        m = span(self.t_move, self.t_junction_start)
        fill(m, q_start(t[m] - self.t_move), q_start(t[m] - self.t_move, 1), q_start(t[m] - self.t_move, 2))
        j_stop = self._state(len(self.steps) - 1, self.t_junction_stop)
        q_stop = Quintic.fit(self.t_stop, j_stop[0], j_stop[1], j_stop[2], rest_stop, 0.0, 0.0)
        m = span(self.t_junction_stop, self.t_rest_stop)
        fill(
            m,
            q_stop(t[m] - self.t_junction_stop),
            q_stop(t[m] - self.t_junction_stop, 1),
            q_stop(t[m] - self.t_junction_stop, 2),
        )
        # single contact (outside the windows) and the multi-contact windows: one sampling call
        # per step covers its whole single-contact solution (the part inside the windows feeds
        # the velocity-peak report) plus the exact window boundary states
        n_steps = len(self.steps)
        single_peak = [0.0, 0.0]
        bounds: dict[tuple[int, float], FloatArray] = {}
        for k in range(n_steps):
            _x_in, _x_out, t_in, _ = self._single_contact(k)
            t_out = self.t_junction_stop if k == n_steps - 1 else self.switches[k].time
            grid = span(t_in, t_out)
            extra = [t_in if k == 0 else windows[k - 1].end, t_out if k == n_steps - 1 else windows[k].start]
            s = self._sample_single(k, np.concatenate([t[grid], extra]))
            cols = {key: val[:-2] for key, val in s.items()}
            for j, te in enumerate(extra):
                bounds[(k, te)] = np.array(
                    [
                        [s["x"][-2 + j], s["y"][-2 + j]],
                        [s["xd"][-2 + j], s["yd"][-2 + j]],
                        [s["xdd"][-2 + j], s["ydd"][-2 + j]],
                    ]
                )
            lo = self.t_junction_start if k == 0 else windows[k - 1].end
            hi = self.t_junction_stop if k == n_steps - 1 else windows[k].start
            tg = t[grid]
            keep = (tg >= lo) & (tg < hi)
            idx = np.arange(grid.start, grid.stop)
            fill(
                idx[keep],
                np.column_stack([cols["x"][keep], cols["y"][keep]]),
                np.column_stack([cols["xd"][keep], cols["yd"][keep]]),
                np.column_stack([cols["xdd"][keep], cols["ydd"][keep]]),
            )
            if np.any(~keep):
                single_peak[0] = max(single_peak[0], float(np.max(np.abs(cols["xd"][~keep]))))
                single_peak[1] = max(single_peak[1], float(np.max(np.abs(cols["yd"][~keep]))))
        for w in windows:
            if w.end <= w.start:
                continue
            m = span(w.start, w.end)
            a, b = bounds[(w.index, w.start)], bounds[(w.index + 1, w.end)]
            q = Quintic.fit(w.end - w.start, a[0], a[1], a[2], b[0], b[1], b[2])
            fill(m, q(t[m] - w.start), q(t[m] - w.start, 1), q(t[m] - w.start, 2))
        if not np.all(np.isfinite(xy)):
            raise PlanError("internal error: some trajectory samples were not covered by any phase")
        x, xd, xdd = xy[:, 0], vxy[:, 0], axy[:, 0]
        z = self.surface.z(x)
        dz, ddz = self.surface.dz(x), self.surface.ddz(x)
        com = np.column_stack([x, xy[:, 1], z])
        com_v = np.column_stack([xd, vxy[:, 1], dz * xd])
        com_a = np.column_stack([xdd, axy[:, 1], ddz * xd * xd + dz * xdd])
        moving = np.zeros(n, dtype=bool)
        moving[span(self.t_junction_start, self.t_junction_stop)] = True
        outside = moving.copy()
        for w in windows:
            outside[span(w.start, w.end)] = False
        peaks = VelocityPeaks(
            sagittal_single_contact=max(single_peak[0], float(np.max(np.abs(xd[outside])))),
            sagittal_with_windows=float(np.max(np.abs(xd[moving]))),
            lateral_single_contact=max(single_peak[1], float(np.max(np.abs(vxy[outside, 1])))),
            lateral_with_windows=float(np.max(np.abs(vxy[moving, 1]))),
        )
        footholds = self._footholds(windows, start_y, stop_y)
        feet = self._feet(t, footholds, com, com_a)
        start = Stance(
            foot=first.foot.other,
            position=footholds[0].position,
            quat=footholds[0].quat,
            rest_until=self.t_move,
            rest_from=self.t_move,
            com_rest=(rest_start[0], rest_start[1], float(self.surface.z(rest_start[0]))),
            junction_time=self.t_junction_start,
            junction_com=(float(j_start[0, 0]), float(j_start[0, 1]), float(self.surface.z(j_start[0, 0]))),
        )
        stop = Stance(
            foot=last.foot.other,
            position=footholds[-1].position,
            quat=footholds[-1].quat,
            rest_until=self.t_end,
            rest_from=self.t_rest_stop,
            com_rest=(rest_stop[0], rest_stop[1], float(self.surface.z(rest_stop[0]))),
            junction_time=self.t_junction_stop,
            junction_com=(float(j_stop[0, 0]), float(j_stop[0, 1]), float(self.surface.z(j_stop[0, 0]))),
        )
        traj = Trajectory(
            dt=dt, t=frozen(t), com=frozen(com), com_velocity=frozen(com_v), com_acceleration=frozen(com_a), feet=feet
        )
        reach: tuple[StepReach, ...] = ()
        if spec.reach is not None:
            self.legs = sample_legs(traj, spec.reach)
            rolls = [(r.kind, r.t_top, r.pitch) for r in self.rolls]
            reach = step_reach(traj, footholds, len(self.steps), rolls, spec.reach, self.legs)
        return Plan(
            spec=spec,
            terrain=self.terrain,
            surface=self.surface,
            steps=self._planned_steps(),
            transitions=self._transitions(),
            double_support=tuple(windows),
            start=start,
            stop=stop,
            footholds=footholds,
            trajectory=traj,
            velocity_peaks=peaks,
            complete=True,
            info={"integrator": spec.integrator.method, "lateral_evaluations": self.evaluations},
            reach=reach,
        )

    def _footholds(self, windows: list[Window], start_y: float, stop_y: float) -> tuple[Foothold, ...]:
        def place(side: Side, x: float, y: float, land: float, lift: float | None, step: int | None) -> Foothold:
            return Foothold(
                side, vec3((x, y, self.terrain.height_at(x, y))), quat4(self.terrain.foot_quat(x, y)), land, lift, step
            )

        n = len(self.steps)
        out = [place(self.steps[0].foot.other, self.start_x, start_y, 0.0, self.t_junction_start, None)]
        for k, st in enumerate(self.steps):
            land = 0.0 if k == 0 else windows[k - 1].start
            lift = windows[k].end if k < n - 1 else None
            out.append(place(st.foot, self.xs[k], st.y, land, lift, k))
        out.append(place(self.steps[-1].foot.other, self.stop_x, stop_y, self.t_junction_stop, None, None))
        return tuple(out)

    def _feet(
        self, t: FloatArray, footholds: tuple[Foothold, ...], com: FloatArray, com_acceleration: FloatArray
    ) -> dict[Side, FootTrajectory]:
        """Flat-foot sole trajectories (footholds and swings), then the rolls planned on them."""
        flat: dict[Side, tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]] = {}
        for side in (Side.LEFT, Side.RIGHT):
            mine = [f for f in footholds if f.foot is side]
            pos = np.empty((len(t), 3))
            quat = np.empty((len(t), 4))
            vel = np.zeros((len(t), 3))
            acc = np.zeros((len(t), 3))
            omega = np.zeros((len(t), 3))
            contact = np.ones(len(t), dtype=bool)
            begin = 0
            for a, b in zip(mine, [*mine[1:], None], strict=True):
                if b is None:
                    pos[begin:], quat[begin:] = a.position, a.quat
                    break
                assert a.lift_time is not None
                lift = int(np.searchsorted(t, a.lift_time, "right"))
                land = int(np.searchsorted(t, b.land_time, "left"))
                pos[begin:lift], quat[begin:lift] = a.position, a.quat
                swing = plan_swing(
                    np.array(a.position),
                    np.array(a.quat),
                    np.array(b.position),
                    np.array(b.quat),
                    a.lift_time,
                    b.land_time,
                    self.terrain,
                    self.spec.swing,
                )
                ev = swing.evaluate(t[lift:land])
                pos[lift:land], quat[lift:land] = ev["position"], ev["quat"]
                vel[lift:land], acc[lift:land], omega[lift:land] = (
                    ev["velocity"],
                    ev["acceleration"],
                    ev["angular_velocity"],
                )
                contact[lift:land] = False
                begin = land
            flat[side] = (pos, quat, vel, acc, omega, contact)
        spec = self.spec
        if spec.reach is not None and spec.reach.rolling:
            poses = {side: (flat[side][0], matrices_from_quats(flat[side][1]), flat[side][5]) for side in flat}
            rockers = {
                (k, which): h[0]
                for k in range(len(self.steps))
                for which in ("heel", "toe")
                if (h := self._rocker_at(k, which)) is not None
            }
            support = None
            if spec.reach.rockers:  # time the other toe-offs by the plan's ZMP (planner.rolling)
                half = max(0.5 * (spec.swing.sole_width - SOLE_MARGIN), MIN_HALF_WIDTH)
                support = Support(com_acceleration, spec.gravity, half)
            self.rolls = plan_rolls(footholds, t, com, spec.reach, self.t_move, poses, rockers, support)
        feet: dict[Side, FootTrajectory] = {}
        for side, (pos, quat, vel, acc, omega, contact) in flat.items():
            pitch, mode = apply_rolls(self.rolls, side, t, pos, quat, vel, acc, omega, contact)
            mode.setflags(write=False)
            feet[side] = FootTrajectory(
                frozen(pos),
                frozen(quat),
                frozen(vel),
                frozen(acc),
                frozen(omega),
                _frozen_bool(contact),
                mode,
                frozen(pitch),
            )
        return feet


def _frozen_bool(a: NDArray[np.bool_]) -> NDArray[np.bool_]:
    out = np.array(a, dtype=bool)
    out.setflags(write=False)
    return out


def _run(spec: GaitSpec, memory_limit: float, surface: CoMSurface | None = None) -> tuple[_Planner, Plan]:
    """One planning run on ``surface`` (default: the spec's); a :class:`PlanError` leaves with the
    plan of the steps that succeeded as its ``partial``.
    """
    planner = _Planner(spec, memory_limit, surface)
    try:
        return planner, planner.run()
    except PlanError as exc:
        if planner.steps and exc.partial is None:
            exc.partial = planner.partial(exc)
        raise


def _plan_within_reach(spec: GaitSpec, memory_limit: float) -> Plan:
    """Plan on the ``"reach"`` surface (:mod:`planner.reach_surface`): plan, lower where short, repeat."""
    assert spec.reach is not None
    fit = ReachSurface.initial(spec, terrain_from_spec(spec))
    passes = 0
    while True:
        planner, result = _run(spec, memory_limit, fit.surface())
        passes += 1
        assert result.trajectory is not None
        x, dz = shortfalls(result.trajectory.com[:, 0], planner.legs, spec.reach)
        if len(x) == 0 or passes >= MAX_PASSES or not fit.lower(x, dz):
            return replace(result, info={**result.info, "reach_passes": passes})


def _plan_within_band(spec: GaitSpec, memory_limit: float) -> Plan:
    """Plan on the ``"reach"`` surface fitted to the legs' band (:mod:`planner.reach_band`): plan,
    fit, repeat; the pass with the fewest steps out of reach (then the least shortfall) is kept.
    """
    r = spec.reach
    assert r is not None
    fit = reach_band.BandSurface.from_skeleton(ReachSurface.initial(spec, terrain_from_spec(spec)))
    best: tuple[tuple[int, float], Plan] | None = None
    passes = 0
    while True:
        try:
            planner, result = _run(spec, memory_limit, fit.surface())
        except PlanError:
            if best is not None:  # a later pass failed: keep the best earlier one
                break
            raise
        passes += 1
        score = (sum(not x.ok for x in result.reach), reach_band.shortfall(planner.legs, r))
        if best is None or score < best[0]:
            best = (score, result)
        if score[0] == 0 or passes >= reach_band.MAX_PASSES:
            break
        assert result.trajectory is not None
        x, lo, hi = reach_band.bands(result.trajectory, planner.rolls, r)
        try:
            v = reach_band.fit_heights(fit.x, fit.floor, fit.ceiling, x, lo, hi, fit.blend)
        except reach_band.FitError:
            break  # keep the best pass so far
        moved = float(np.max(np.abs(v - fit.v)))
        fit.v = v
        if moved < reach_band.CONVERGED:
            break
    assert best is not None
    return replace(best[1], info={**best[1].info, "reach_passes": passes})


def plan(spec: GaitSpec, *, memory_limit: float = MEMORY_LIMIT) -> Plan:
    """Plan a 3D gait for ``spec``.

    Args:
        spec: the step spec.
        memory_limit: bytes the plan may take (:mod:`planner.budget`); checked before sampling.

    Raises:
        planner.budget.PlanTooLarge: the plan would exceed ``memory_limit`` (a ``SpecError``).
        PlanError: (or a subclass) when some step cannot be planned; its ``partial`` attribute
            holds the plan of the steps that succeeded, marked ``complete=False``.
        SurfaceError: the CoM surface cannot carry the pendulum.
    """
    if spec.com_surface == "reach":
        assert spec.reach is not None
        if spec.reach.surface_fit == "band":
            return _plan_within_band(spec, memory_limit)
        return _plan_within_reach(spec, memory_limit)
    return _run(spec, memory_limit)[1]
