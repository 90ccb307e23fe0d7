"""The per-tick record of a closed-loop walk: preallocated arrays, filled in place (cheap at 1 kHz),
saved as ``log.npz``; plus the events detected from MuJoCo's side (touchdowns, apex crossings).

Channel names and shapes are listed in :mod:`experiments.metrics`.

While a walk runs, :meth:`TickLog.flush` appends the rows recorded since the last flush to a new
part file ``log.partial/part-NNNNN.npz`` (uncompressed), so the bytes written grow linearly with
the walk (rewriting the whole log at every flush grew quadratically: about 0.7 GB written for a
100-step walk). At the end :func:`finish_log` writes ``log.npz`` (compressed, whole) and removes
the parts; :func:`load_log` reads either, so a killed run's log is still there up to its last
flush.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from controllers.qp_fallback import STAGES
from controllers.schedule import ScheduleConfig
from controllers.step_adjust import Replan
from controllers.wbc import TickResult
from experiments.metrics import ApexCrossing, Touchdown
from experiments.records import write_npz
from planner.plan import Plan
from planner.side import Side
from sim.measure import LOAD_THRESHOLD, Measurement

FloatArray = NDArray[np.float64]

LOG_FILE = "log.npz"
PARTIAL_DIR = "log.partial"  # the parts written while the walk runs
MAX_CONTACTS = 32  # columns of the per-contact margin log (the feet make 8-16 on a heightfield)
MODES = {"ok": 0, "hold": 1, "safe": 2}
FALLBACK_STAGES = STAGES  # qp_fallback: 0 OSQP's solution (or none), 1 DAQP's exact, 2 DAQP's relaxed
_SIDES = tuple(Side)  # the index order of sim.measure.Contacts.side
LOADED_CONTACT_FORCE = LOAD_THRESHOLD  # N: a contact is loaded under the same 15 N as a foot
REPORTED_SHIFT = 1e-3  # m: a replanned foothold moved at least this is named in the touchdown's event text
LIFT_HEIGHT = 0.005  # m the sole must rise above where it stood before a reload counts as a touchdown
EARLY_WINDOW = ScheduleConfig().early_window  # s before a planned landing a reload counts as the touchdown
SHARE_FOR_NET_USE = 0.2  # a foot's total-force friction use is logged when it carries this share
# of the normal load (a barely loaded foot at touchdown or lift-off has an ill-defined ratio)


@dataclass
class WalkEvents:
    """Events seen in the simulation, and the controller's replans of footholds."""

    touchdowns: list[Touchdown] = field(default_factory=list)
    apexes: list[ApexCrossing] = field(default_factory=list)
    replans: list[Replan] = field(default_factory=list)


class TickLog:
    """Arrays for ``capacity`` ticks; :meth:`record` fills row ``i``."""

    def __init__(self, capacity: int, plan: Plan) -> None:
        self.capacity = capacity
        self.n = 0
        self.flushed = 0  # rows already in part files
        self.parts = 0
        self.bytes_written = 0
        self.plan = plan
        n = capacity

        def f(*shape: int) -> FloatArray:
            return np.full((n, *shape), np.nan)

        self.arrays: dict[str, np.ndarray] = {
            "t": f(),
            "plan_time": f(),
            "com_plan": f(3),
            "com_reference": f(3),
            "com_sim": f(3),
            "com_velocity_plan": f(3),
            "com_velocity_sim": f(3),
            "margins": np.full((n, MAX_CONTACTS), np.nan, dtype=np.float32),
            "margins_all": np.full((n, MAX_CONTACTS), np.nan, dtype=np.float32),
            "qp_margin_min": f(),
            "qp_ok": np.zeros(n, dtype=bool),
            "qp_mode": np.zeros(n, dtype=np.int8),
            "qp_iterations": np.zeros(n, dtype=np.int32),
            "qp_solve_time": f(),
            "qp_friction_slack": f(),
            "qp_fallback": np.zeros(n, dtype=np.int8),
            "qp_stance_slack": f(),
            "tick_time": f(),
            "pelvis_height": f(),
            "torso_tilt": f(),
        }
        for s in Side:
            p = s.value
            self.arrays |= {
                f"{p}_foot_plan": f(3),
                f"{p}_foot_sim": f(3),
                f"{p}_planned_contact": np.zeros(n, dtype=bool),
                f"{p}_loaded": np.zeros(n, dtype=bool),
                f"{p}_force": f(3),
                f"{p}_cop": f(3),
                f"{p}_slip_speed": f(),
                f"{p}_slip_distance": f(),
                f"{p}_skidding": np.zeros(n, dtype=bool),
                f"{p}_skid_distance": f(),
                f"{p}_slipping": np.zeros(n, dtype=bool),
                f"{p}_friction_use": f(),
                f"{p}_net_friction_use": f(),
                f"{p}_qp_force": f(3),
            }

    def record(
        self, tick: TickResult, m: Measurement, data: mujoco.MjData, sole_sites: dict[Side, int], torso: int
    ) -> None:
        """Fill the next row from this tick's controller result and measurement."""
        i = self.n
        a = self.arrays
        tr = self.plan.trajectory
        assert tr is not None
        plan_time = tick.time if tick.plan_time is None else tick.plan_time
        j = min(round(plan_time / tr.dt), len(tr.t) - 1)
        a["t"][i] = tick.time
        a["plan_time"][i] = plan_time
        a["com_plan"][i] = tr.com[j]
        a["com_reference"][i] = tick.com_reference if np.isfinite(tick.com_reference).all() else tr.com[j]
        a["com_velocity_plan"][i] = tr.com_velocity[j]
        a["com_sim"][i] = m.com
        a["com_velocity_sim"][i] = m.com_velocity
        k = min(m.contacts.margin.size, MAX_CONTACTS)
        loaded = [j for j, s in enumerate(_SIDES) if m.feet[s].loaded]
        if k and loaded:
            sides = m.contacts.side[:k]
            of_loaded = sides == loaded[0] if len(loaded) == 1 else np.ones(k, dtype=bool)
            margin = m.contacts.margin[:k]
            a["margins_all"][i, : int(np.count_nonzero(of_loaded))] = margin[of_loaded]
            carrying = of_loaded & (m.contacts.normal_force[:k] >= LOADED_CONTACT_FORCE)
            a["margins"][i, : int(np.count_nonzero(carrying))] = margin[carrying]
        qp_margins = [
            float(np.nanmin(tick.friction_margin[s])) for s in Side if np.isfinite(tick.friction_margin[s]).any()
        ]
        a["qp_margin_min"][i] = min(qp_margins) if qp_margins else math.nan
        a["qp_ok"][i] = tick.mode == "ok" and tick.qp.success
        a["qp_mode"][i] = MODES.get(tick.mode, -1)
        a["qp_iterations"][i] = tick.qp.iterations
        a["qp_solve_time"][i] = tick.qp.solve_time
        a["qp_friction_slack"][i] = tick.friction_slack
        a["qp_fallback"][i] = FALLBACK_STAGES.index(tick.qp.fallback)
        a["qp_stance_slack"][i] = tick.qp.stance_slack
        a["tick_time"][i] = tick.tick_time
        a["pelvis_height"][i] = data.qpos[2]
        a["torso_tilt"][i] = math.acos(max(-1.0, min(1.0, float(data.xmat[torso][8]))))
        total_normal = sum(m.feet[s].normal_force for s in Side)
        for s in Side:
            p = s.value
            foot = m.feet[s]
            carries = foot.loaded and foot.normal_force >= SHARE_FOR_NET_USE * total_normal
            a[f"{p}_foot_plan"][i] = tr.feet[s].position[j]
            a[f"{p}_foot_sim"][i] = data.site_xpos[sole_sites[s]]
            a[f"{p}_planned_contact"][i] = tr.feet[s].contact[j]
            a[f"{p}_loaded"][i] = foot.loaded
            a[f"{p}_force"][i] = foot.force
            a[f"{p}_cop"][i] = foot.cop
            a[f"{p}_slip_speed"][i] = foot.slip_speed  # zero unless loaded (sim.measure)
            a[f"{p}_slip_distance"][i] = foot.slip_distance
            a[f"{p}_skidding"][i] = foot.skidding
            a[f"{p}_skid_distance"][i] = foot.skid_distance
            a[f"{p}_slipping"][i] = foot.slipping
            a[f"{p}_friction_use"][i] = 1.0 - foot.min_margin if foot.loaded else math.nan
            a[f"{p}_net_friction_use"][i] = 1.0 - foot.net_margin if carries else math.nan
            a[f"{p}_qp_force"][i] = tick.forces[s]
        self.n = i + 1

    def view(self) -> dict[str, np.ndarray]:
        """The filled rows of every channel."""
        return {k: v[: self.n] for k, v in self.arrays.items()}

    @property
    def bytes_per_tick(self) -> int:
        """Memory of one row of every channel, in bytes."""
        return sum(v.itemsize * (v.size // max(len(v), 1)) for v in self.arrays.values())

    def flush(self, run_dir: Path) -> int:
        """Write the rows recorded since the last flush to the next part file; returns its size in
        bytes (0 when there is nothing new).
        """
        if self.n == self.flushed:
            return 0
        rows = {k: v[self.flushed : self.n] for k, v in self.arrays.items()}
        size = write_npz(run_dir / PARTIAL_DIR / f"part-{self.parts:05d}.npz", rows, compress=False)
        self.flushed, self.parts, self.bytes_written = self.n, self.parts + 1, self.bytes_written + size
        return size


def finish_log(run_dir: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write the whole log as ``log.npz`` (compressed) and remove the part files."""
    write_npz(run_dir / LOG_FILE, arrays)
    shutil.rmtree(run_dir / PARTIAL_DIR, ignore_errors=True)


def load_log(run_dir: Path) -> dict[str, np.ndarray] | None:
    """A run's log: ``log.npz``, or the concatenated part files of a run that did not finish;
    ``None`` when there is neither.
    """
    full = run_dir / LOG_FILE
    if full.is_file():
        with np.load(full) as data:
            return {k: data[k] for k in data.files}
    parts = sorted((run_dir / PARTIAL_DIR).glob("part-*.npz"))
    if not parts:
        return None
    chunks: dict[str, list[np.ndarray]] = {}
    for part in parts:
        with np.load(part) as data:
            for k in data.files:
                chunks.setdefault(k, []).append(data[k])
    return {k: np.concatenate(v) for k, v in chunks.items()}


class EventDetector:
    """Touchdowns and apex crossings, from MuJoCo's state.

    A foot is *airborne* once, after its foothold's planned lift-off, it is unloaded and the
    lowest point of its sole is more than ``LIFT_HEIGHT`` above where it stood. Where it stood is
    measured, not planned: the lowest point at the first sample and at every sample the foot is
    loaded and not airborne, so that a start stance on a bump of terrain the plan does not know,
    or a foot that settles after the start, is where the foot stood. So a load flicker of a foot
    still on the ground, as when it unloads for lift-off, slides, or rolls on its toe with the
    sole centre raised, is not a swing. Its next *touchdown* is when it is loaded again,
    attributed to its next planned foothold, from ``early_window`` before that foothold's planned
    landing on (the controller's rule, :class:`controllers.schedule.ScheduleConfig`); a load
    before it is a scuff (a swinging sole catching a bump just after lift-off), and the foot stays
    airborne.

    Args:
        plan: the plan walked.
        early_window: how long before its planned landing a reload counts as the touchdown, in [s].
    """

    def __init__(self, plan: Plan, early_window: float = EARLY_WINDOW) -> None:
        self.plan = plan
        self.early_window = early_window
        self.events = WalkEvents()
        self._next_hold = {s: 0 for s in Side}  # index into that side's footholds
        self._holds = {s: [i for i, f in enumerate(plan.footholds) if f.foot is s] for s in Side}
        self._airborne = {s: False for s in Side}
        self._stood: dict[Side, float] = {}  # sole bottom height where each foot stood, from the first sample
        self._apex = 0

    def update(
        self,
        t: float,
        m: Measurement,
        sole_pos: dict[Side, FloatArray],
        sole_bottom: dict[Side, float] | None = None,
        targets: Mapping[Side, tuple[float, float, float]] | None = None,
        plan_time: float | None = None,
    ) -> list[str]:
        """Process one sample at simulation time ``t``; returns short descriptions of new events
        (for the event log).

        ``sole_pos``: per side the sole site's position; ``sole_bottom``: per side the height of
        the sole's lowest corner point (default: the site's height, right for a flat sole);
        ``targets``: per side where the controller sends that foot's foothold (default: the plan's);
        ``plan_time``: the plan time the controller is at, when it re-times the plan
        (:mod:`controllers.clock`; default ``t``), against which planned lift-offs are compared.
        """
        bottom = sole_bottom if sole_bottom is not None else {s: float(sole_pos[s][2]) for s in Side}
        if not self._stood:
            self._stood = {s: float(bottom[s]) for s in Side}
        now = t if plan_time is None else plan_time
        out = []
        plan = self.plan
        for s in Side:
            holds = self._holds[s]
            k = self._next_hold[s]
            foot = m.feet[s]
            if foot.loaded and not self._airborne[s]:
                self._stood[s] = float(bottom[s])
            if not foot.loaded and k + 1 < len(holds):
                lift = plan.footholds[holds[k]].lift_time
                if lift is not None and now > lift and bottom[s] > self._stood[s] + LIFT_HEIGHT:
                    self._airborne[s] = True
            if (
                foot.loaded
                and self._airborne[s]
                and k + 1 < len(holds)
                and now >= plan.footholds[holds[k + 1]].land_time - self.early_window
            ):
                hold_index = holds[k + 1]
                hold = plan.footholds[hold_index]
                target = None if targets is None else tuple(float(v) for v in targets[s])
                td = Touchdown(
                    hold_index,
                    s,
                    hold.land_time,
                    t,
                    hold.position,
                    tuple(float(v) for v in sole_pos[s]),  # type: ignore[arg-type]
                    target,  # type: ignore[arg-type]
                )
                self.events.touchdowns.append(td)
                self._next_hold[s] = k + 1
                self._airborne[s] = False
                self._stood[s] = float(bottom[s])
                out.append(
                    f"touchdown {s.value} foothold {hold_index} at {t:.3f} s "
                    f"(planned {hold.land_time:.3f}), error {td.error * 1e3:.1f} mm"
                    + (f", foothold moved {td.shift * 1e3:.1f} mm by replanning" if td.shift >= REPORTED_SHIFT else "")
                )
        while self._apex < len(plan.steps) and m.com[0] >= plan.steps[self._apex].cop[0]:
            step = plan.steps[self._apex]
            ap = ApexCrossing(
                self._apex, step.apex_time, t, step.apex_velocity, (float(m.com_velocity[0]), float(m.com_velocity[1]))
            )
            self.events.apexes.append(ap)
            out.append(f"apex {self._apex} at {t:.3f} s (planned {step.apex_time:.3f}), v = {ap.velocity[0]:.3f} m/s")
            self._apex += 1
        return out
