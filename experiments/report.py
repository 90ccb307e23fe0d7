"""``python -m experiments.report --out DIR``: the paper's case studies walked in physics, and the
validation report.

For every case study (:data:`CASES`: ``inclined``, ``concave``, ``convex`` and ``mocap_board``
as the paper gives them (Figs. 7 and Table I), plus ``inclined_rolls`` and ``inclined_rises``, Fig.
7a-b scaled to what the biped can reach) and every seed, walk the plan at every
``double_support_fraction`` of ``--ds`` (default 0, 0.25 and 0.5) with ``python -m experiments.walk``
in a process of its own, a few at a time (:mod:`experiments.matrix`), then write ``DIR/report.md``
with

* per terrain: metrics across seeds (median and range) and the failure reasons;
* the double-support comparison (peak CoM velocity planned and simulated, peak friction use,
  tracking error) -- the paper's Fig. 4 claim under physics;
* the feasibility prediction (``planner.feasibility``: least mu per phase, before simulation)
  against what MuJoCo measured (the largest |f_t|/f_n of a loaded foot's total force, per phase)
  and their ratio, the margin a user of ``python -m planner check`` should apply;
* per step: planned vs realised apex velocity, touchdown time, landing position, CoP excursion and
  peak friction use; figures (phase portraits with physics on top, CoM in time) and one mp4 per
  terrain.

A run directory ``DIR/runs/{case}-ds{ds}-s{seed}`` is reused only when it holds a finished run
(``done`` or ``failed``) whose configuration hash (:mod:`experiments.config`: the resolved spec,
seed, noise, robot, controller settings, code and package versions) is the one this invocation
asks for; any other run there is replaced. The report says how many runs it reused. One Ctrl-C
stops the matrix (no queued walk starts, running ones record themselves as interrupted) and no
report is written from an incomplete matrix; exit 130.

A seed is the preset's seed (random terrain of ``inclined``) and, with ``--terrain-noise``, the
seed of heightfield noise the planner does not know about. ``--readme FILE`` also rewrites the
section of FILE between ``<!-- report:begin -->`` and ``<!-- report:end -->`` with the headline
table and one video frame per terrain (copied next to FILE under ``docs/report/``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

import planner
from experiments.config import EpisodeConfig, Resolved, WalkConfig, resolve
from experiments.errors import ExperimentError
from experiments.exits import exit_for
from experiments.failure import Failure
from experiments.matrix import Job, JobResult, cpu_count, reusable, run_jobs, walk_command
from experiments.perturbations import Perturbations
from experiments.records import read_json, write_json
from experiments.rundir import FINISHED, read_status
from experiments.walklog import load_log
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT
from planner import exitcodes
from planner.atomic import copy_file, write_text
from planner.feasibility import PhaseCheck, check_plan
from planner.presets import PRESETS
from planner.spec import parse_sets


def _resolve(config: WalkConfig) -> Resolved:
    """A walk's resolved configuration (its hash decides reuse)."""
    return resolve(config.episode, video=config.video)


@dataclass(frozen=True)
class Case:
    """A case study: a preset, possibly with overrides, and why it is in the report."""

    name: str
    preset: str
    overrides: tuple[tuple[str, str], ...] = ()
    note: str = ""


WALKABLE_SWING = (("step_width", "0.225"), ("lift_fraction", "0"))  # the walkable presets' PresetParams values
CASES = (
    Case("inclined", "inclined", (), "the paper's Fig. 7a-b parameters"),
    Case(
        "inclined_rolls",
        "inclined",
        (
            ("step_length", "0.35"),
            ("apex_velocity", "0.45"),
            ("max_rise", "0"),
            ("com_height", "0.95"),
            *WALKABLE_SWING,
        ),
        "what physics allows of Fig. 7a-b: its random 10 deg foothold rolls kept, steps shortened to 0.35 m "
        "and the height differences removed (heel-to-toe, CoM 0.95 m)",
    ),
    Case(
        "inclined_rises",
        "inclined",
        (
            ("step_length", "0.35"),
            ("apex_velocity", "0.45"),
            ("max_rise", "0.03"),
            ("com_height", "0.95"),
            *WALKABLE_SWING,
        ),
        "inclined_rolls with height differences of up to 3 cm between consecutive footholds (the paper's 0.2 m "
        "scaled down 7 times)",
    ),
    Case(
        "flat_long",
        "flat",
        (("step_length", "0.5"), ("com_height", "1.0"), ("reach.rolling", "true"), ("com_surface", '"reach"')),
        "0.5 m steps (0.3 m in the flat preset) heel-to-toe: toe-off, heel strike, the reach CoM surface",
    ),
    Case(
        "flat_long_flat_feet",
        "flat",
        (("step_length", "0.5"),),
        "flat_long's 0.5 m steps with flat feet on the fixed surface (the flat preset's own gait): the baseline",
    ),
    Case("concave", "concave", (), "Fig. 7c as the authors' release shapes it"),
    Case("convex", "convex", (), "Fig. 7d as the authors' release shapes it"),
    Case("mocap_board", "mocap_board", (), "Table I"),
)
CASE_NAMES = {c.name: c for c in CASES}
DS_FRACTIONS = (0.0, 0.25, 0.5)
DEFAULT_DS = 0.25  # the paper's "25 % of each step"
SEEDS = 5
BEGIN, END = "<!-- report:begin -->", "<!-- report:end -->"
TARGETS = {  # a run "meets every target" below these: the stability tests' tracking bars
    "com_error_rms": 0.03,  # m (tests/test_stability.py)
    "landing_error_max": 0.02,  # m (tests/test_stability.py)
}
MIN_FRICTION_MARGIN_P05 = 0.15  # ... and at least 15 % of the cone left on the 5th-percentile loaded contact


@dataclass(frozen=True)
class Options:
    """What every run of the matrix shares.

    Attributes:
        noise: heightfield noise std unknown to the planner, m.
        overrides: ``KEY=VALUE`` applied to every run after the case's own.
        robot: the robot.
    """

    noise: float = 0.0
    overrides: tuple[tuple[str, str], ...] = ()
    robot: Path = DEFAULT_ROBOT


@dataclass(frozen=True)
class Run:
    """One walk of the report's matrix."""

    case: Case
    seed: int
    ds: float
    video: bool = False

    @property
    def name(self) -> str:
        """Stable directory name (independent of the matrix it belongs to)."""
        return f"{self.case.name}-ds{self.ds:g}-s{self.seed}"

    def overrides(self, options: Options) -> dict[str, str]:
        """The run's ``--set`` values, in order: the case's, the double support, the report's."""
        return dict((*self.case.overrides, ("double_support_fraction", f"{self.ds:g}"), *options.overrides))

    def config(self, root: Path, options: Options) -> WalkConfig:
        """The walk this run is."""
        episode = EpisodeConfig(
            preset=self.case.preset,
            seed=self.seed,
            overrides=self.overrides(options),
            robot=options.robot,
            perturbations=Perturbations(terrain_noise=options.noise),
        )
        return WalkConfig(out=root / self.name, episode=episode, video=self.video, progress=False, force=True)

    def command(self, root: Path, options: Options) -> tuple[str, ...]:
        """The ``experiments.walk`` command line of this run (it resolves to :meth:`config`)."""
        args = ["--preset", self.case.preset, "--seed", str(self.seed)]
        args += [f"--set={k}={v}" for k, v in self.overrides(options).items()]
        args += ["--terrain-noise", repr(options.noise), "--robot", str(options.robot)]
        args += ["--out", str(root / self.name), "--no-progress", "--force"]
        return walk_command(args + (["--video"] if self.video else []))


@dataclass
class MatrixSummary:
    """How the matrix went: reused, run now, stopped."""

    total: int = 0
    reused: int = 0
    ran: list[JobResult] = field(default_factory=list)
    stopped_by: str | None = None
    interrupted: int = 0
    not_started: int = 0
    mismatched: list[str] = field(default_factory=list)


def execute(runs: Sequence[Run], root: Path, jobs: int, options: Options) -> MatrixSummary:
    """Run what is not already there with the same configuration hash, printing progress."""
    todo: list[Job] = []
    summary = MatrixSummary(total=len(runs))
    for r in runs:
        config_hash = _resolve(r.config(root, options)).hash
        out = root / r.name
        if reusable(out, config_hash):
            summary.reused += 1
            continue
        todo.append(Job(r.name, out, r.command(root, options), config_hash, root / f"{r.name}.log"))
    print(
        f"{summary.reused} of {len(runs)} runs reused (same configuration hash); running {len(todo)} on {jobs} cores",
        flush=True,
    )
    t0 = time.perf_counter()

    def done(result: JobResult, i: int, n: int) -> None:
        elapsed = time.perf_counter() - t0
        print(
            f"[{i}/{n}] {result.job.name}: {result.status} (exit {result.exit_code}, {result.wall:.0f} s; "
            f"{elapsed:.0f} s elapsed)",
            flush=True,
        )

    outcome = run_jobs(todo, jobs, done)
    summary.ran = outcome.results
    summary.stopped_by = outcome.stopped_by
    summary.interrupted = len(outcome.interrupted)
    summary.not_started = len(outcome.not_started)
    for result in outcome.results:
        recorded = (read_status(result.job.out) or {}).get("config_hash")
        if recorded != result.job.config_hash:
            summary.mismatched.append(f"{result.job.name}: recorded {recorded}, expected {result.job.config_hash}")
    return summary


# ---------------------------------------------------------------------------------------------
# reading the runs


def finished_metrics(out: Path) -> dict[str, Any] | None:
    """The metrics of the run in ``out`` if it finished (done or failed), else ``None``."""
    data = read_json(out / "metrics.json")
    finished = (read_status(out) or {}).get("status") in FINISHED
    return data if finished and isinstance(data, dict) else None


class Reader:
    """The finished runs of a report (interrupted or incomplete ones are not read), each file read
    once.
    """

    def __init__(self, root: Path) -> None:
        self.root = root
        self._metrics: dict[Path, dict[str, Any] | None] = {}
        self._logs: dict[Path, dict[str, np.ndarray] | None] = {}
        self._plans: dict[str, planner.Plan] = {}

    def metrics(self, r: Run) -> dict[str, Any] | None:
        """A finished run's metrics, or ``None``."""
        out = self.root / r.name
        if out not in self._metrics:
            self._metrics[out] = finished_metrics(out)
        return self._metrics[out]

    def plan(self, r: Run) -> dict[str, Any] | None:
        """A finished run's plan JSON, or ``None``."""
        if self.metrics(r) is None:
            return None
        data = read_json(self.root / r.name / "plan.json")
        return data if isinstance(data, dict) else None

    def manifest(self, r: Run) -> dict[str, Any] | None:
        """A run's manifest, or ``None``."""
        data = read_json(self.root / r.name / "manifest.json")
        return data if isinstance(data, dict) else None

    def log(self, r: Run) -> dict[str, np.ndarray] | None:
        """A finished run's log, or ``None``."""
        out = self.root / r.name
        if out not in self._logs:
            self._logs[out] = load_log(out) if self.metrics(r) is not None else None
        return self._logs[out]

    def replan(self, spec: dict[str, Any]) -> planner.Plan:
        """The plan of a recorded spec (planning is deterministic), once per spec."""
        key = json.dumps(spec, sort_keys=True)
        if key not in self._plans:
            self._plans[key] = planner.plan(planner.spec_from_dict(spec))
        return self._plans[key]


def _fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{v * scale:.{digits}g}"


def _median_range(values: list[Any], scale: float = 1.0) -> str:
    vals = [float(v) for v in values if v is not None and not (isinstance(v, float) and not math.isfinite(v))]
    if not vals:
        return "n/a"
    med, lo, hi = float(np.median(vals)), min(vals), max(vals)
    if lo == hi:
        return _fmt(med, scale)
    return f"{_fmt(med, scale)} [{_fmt(lo, scale)}, {_fmt(hi, scale)}]"


def failure_of(m: dict[str, Any]) -> Failure | None:
    """The typed failure recorded in a run's metrics."""
    data = m.get("failure")
    return Failure.from_json(data) if isinstance(data, dict) else None


def meets_targets(m: dict[str, Any]) -> bool:
    """Whether a run met every target (module constants)."""
    p05 = m.get("friction_margin_p05")
    return (
        not m.get("fell")
        and m.get("failure") is None
        and m.get("steps_completed") == m.get("steps_planned")
        and m.get("qp_failures") == 0
        and m.get("slip_events") == 0
        and (m.get("com_error_rms") or math.inf) <= TARGETS["com_error_rms"]
        and (m.get("landing_error_max") or math.inf) <= TARGETS["landing_error_max"]
        and p05 is not None
        and p05 >= MIN_FRICTION_MARGIN_P05
    )


def distinct_terrains(case: Case, seeds: int, noise: float, options: Options | None = None) -> int:
    """How many different walks the seeds of a case are: the seed draws the random terrain of a
    preset that has one (``inclined``) and the heightfield noise; a preset without either gives
    the same spec for every seed, and runs are bitwise deterministic, so its seeds are one walk.
    """
    if noise > 0 or seeds <= 1:
        return seeds
    options = options or Options()
    root = Path(".")
    specs = {
        json.dumps(_resolve(Run(case, s, DEFAULT_DS).config(root, options)).config["spec"], sort_keys=True)
        for s in range(seeds)
    }
    return len(specs)


def seed_note(passed: int, runs: int, distinct: int) -> str:
    """``"5 of 5"``, or ``"5 of 5 (1 terrain)"`` when the seeds are fewer distinct walks."""
    return f"{passed} of {runs}" + (f" ({distinct} terrain{'s' if distinct != 1 else ''})" if distinct < runs else "")


@dataclass(frozen=True)
class Layout:
    """The matrix a report reads: cases, seeds, double-support fractions, options, and the reader
    of its runs.
    """

    root: Path
    cases: tuple[Case, ...]
    seeds: int
    ds: tuple[float, ...]
    options: Options
    reader: Reader = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "reader", Reader(self.root))

    @property
    def main_ds(self) -> float:
        """The fraction the per-terrain tables use: the paper's 0.25 if walked, else the first."""
        return DEFAULT_DS if DEFAULT_DS in self.ds else self.ds[0]


def terrain_table(layout: Layout, case: Case) -> tuple[list[str], dict[str, Any]]:
    """Markdown rows of one terrain's metrics across seeds at the main double support."""
    rd = layout.reader
    ms = [m for s in range(layout.seeds) if (m := rd.metrics(Run(case, s, layout.main_ds))) is not None]
    rows = [
        ("runs", str(len(ms))),
        ("fell", f"{sum(bool(m.get('fell')) for m in ms)} of {len(ms)}"),
        ("failed", f"{sum(m.get('failure') is not None for m in ms)} of {len(ms)}"),
        (
            "steps completed / planned",
            _median_range([m.get("steps_completed") for m in ms]) + f" / {ms[0].get('steps_planned') if ms else 'n/a'}",
        ),
        ("CoM error rms (mm)", _median_range([m.get("com_error_rms") for m in ms], 1e3)),
        ("CoM error max (mm)", _median_range([m.get("com_error_max") for m in ms], 1e3)),
        ("landing error max (mm)", _median_range([m.get("landing_error_max") for m in ms], 1e3)),
        ("slip events", _median_range([m.get("slip_events") for m in ms])),
        ("slip max speed, loaded (mm/s)", _median_range([m.get("slip_max_speed") for m in ms], 1e3)),
        ("touchdown skid max speed (mm/s)", _median_range([m.get("touchdown_skid_max_speed") for m in ms], 1e3)),
        ("friction margin p05", _median_range([m.get("friction_margin_p05") for m in ms])),
        ("friction margin min", _median_range([m.get("friction_margin_min") for m in ms])),
        ("QP failures", _median_range([m.get("qp_failures") for m in ms])),
        ("CoP offset max (mm)", _median_range([m.get("cop_offset_max") for m in ms], 1e3)),
        ("real-time factor", _median_range([m.get("real_time_factor") for m in ms])),
    ]
    failures = [f for m in ms if (f := failure_of(m)) is not None]
    lines = ["| metric | median [min, max] over seeds |", "|---|---|", *[f"| {k} | {v} |" for k, v in rows]]
    summary = {
        "runs": len(ms),
        "passed": sum(meets_targets(m) for m in ms),
        "failures": sorted({f.message for f in failures}),
        "reasons": sorted({f.short() for f in failures}),
        "rows": dict(rows),
    }
    return lines, summary


def _peak_sim_velocity(rd: Reader, r: Run) -> float | None:
    log = rd.log(r)
    if log is None or not log["com_velocity_sim"].size:
        return None
    return float(np.max(log["com_velocity_sim"][:, 0]))


def swing_figures(plan: dict[str, Any]) -> tuple[float | None, float | None]:
    """(median swing duration [s], peak swing-foot acceleration norm [m/s^2]) of a plan's JSON.

    A swing runs from a foothold's ``lift_time`` to the ``land_time`` of the same foot's next
    foothold (``footholds``, in time order); the acceleration is the plan's
    ``{side}_foot_acceleration`` over the samples where ``{side}_contact`` is false. The
    multi-contact windows take their time from the swing (the apex-to-apex time is fixed by the
    phase curves), so these show what a longer window asks of the swing leg.
    """
    try:
        footholds = [(f["foot"], f["land_time"], f["lift_time"]) for f in plan["footholds"]]
        tr = plan["trajectory"]
        swinging = {side: ~np.asarray(tr[f"{side}_contact"], dtype=bool) for side in ("left", "right")}
        acc = {side: np.asarray(tr[f"{side}_foot_acceleration"], dtype=float) for side in swinging}
    except (KeyError, TypeError, ValueError):
        return None, None
    durations = [
        land - lift
        for side in swinging
        for (_, _, lift), (_, land, _) in pairwise(f for f in footholds if f[0] == side)
        if lift is not None
    ]
    peaks = [float(np.linalg.norm(acc[s][swinging[s]], axis=1).max()) for s in swinging if swinging[s].any()]
    return (float(np.median(durations)) if durations else None), (max(peaks) if peaks else None)


def ds_table(layout: Layout, case: Case) -> list[str]:
    """The double-support comparison of one terrain: medians [ranges] over seeds."""
    rd = layout.reader
    lines = [
        "| double_support_fraction | planned peak xdot, single contact (m/s) | planned peak xdot, with windows (m/s) "
        "| simulated peak xdot (m/s) | planned swing duration (s) | planned peak swing-foot acceleration (m/s^2) "
        "| peak friction use | CoM error rms (mm) | runs without failure |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for ds in layout.ds:
        cols: dict[str, list[Any]] = {k: [] for k in ("single", "windows", "sim", "swing", "swing_acc", "use", "rms")}
        ok = total = 0
        for seed in range(layout.seeds):
            r = Run(case, seed, ds)
            m = rd.metrics(r)
            if m is None:
                continue
            total += 1
            ok += m.get("failure") is None
            plan = rd.plan(r) or {}
            peaks = plan.get("velocity_peaks") or {}
            swing, swing_acc = swing_figures(plan)
            use = [s["peak_friction_use"] for s in m.get("per_step", []) if s.get("peak_friction_use") is not None]
            cols["single"].append(peaks.get("sagittal_single_contact"))
            cols["windows"].append(peaks.get("sagittal_with_windows"))
            cols["sim"].append(_peak_sim_velocity(rd, r))
            cols["swing"].append(swing)
            cols["swing_acc"].append(swing_acc)
            cols["use"].append(max(use) if use else None)
            cols["rms"].append(m.get("com_error_rms"))
        lines.append(
            f"| {ds:g} | {_median_range(cols['single'])} | {_median_range(cols['windows'])} | {_median_range(cols['sim'])} | "
            f"{_median_range(cols['swing'])} | {_median_range(cols['swing_acc'])} | "
            f"{_median_range(cols['use'])} | {_median_range(cols['rms'], 1e3)} | {ok} of {total} |"
        )
    return lines


def friction_rows(layout: Layout, case: Case) -> list[tuple[PhaseCheck, float | None]] | None:
    """Per phase: the planner's least-mu prediction (with the robot's sole) and MuJoCo's measured
    demand (seed 0, main ds): the largest |F_t|/F_n of a loaded foot's total force, in single
    support of the stance foot only (the lifting foot's last milliseconds, where it slides as it
    unloads, are not what the point-mass prediction is about); ``None`` when the run never started.
    """
    rd = layout.reader
    r = Run(case, 0, layout.main_ds)
    manifest = rd.manifest(r)
    if manifest is None or rd.metrics(r) is None:
        return None
    plan = rd.replan(manifest["config"]["spec"])
    sole = manifest.get("body", {}).get("sole") or [None, None]
    kwargs = {} if None in sole else {"sole_length": float(sole[0]), "sole_width": float(sole[1])}
    mu = plan.terrain.friction
    log = rd.log(r)
    if log is not None:
        t = log["t"]
        use = {side: log[f"{side}_net_friction_use"] * mu for side in ("left", "right")}
    else:  # the run ended before simulating (e.g. an unreachable plan): prediction only
        t, use = np.zeros(0), {side: np.zeros(0) for side in ("left", "right")}
    rows = []
    for c in check_plan(plan, **kwargs):
        sel = (t >= c.start) & (t <= c.end)
        net = use[plan.steps[c.step].foot.value] if c.kind == "single" else np.fmax(use["left"], use["right"])
        rows.append((c, float(np.nanmax(net[sel])) if np.any(sel) and np.isfinite(net[sel]).any() else None))
    return rows


def feasibility_table(layout: Layout, case: Case) -> list[str]:
    """Planner's least-mu prediction per phase vs MuJoCo's measured friction use (seed 0, main ds)."""
    rows = friction_rows(layout, case)
    if rows is None:
        return ["(no run)"]
    lines = [
        "| phase | step | t (s) | predicted least mu | measured max \\|F_t\\|/F_n of a loaded foot's total force "
        "(the stance foot's in single support) "
        "| measured / predicted | available mu | prediction |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c, measured in rows:
        verdict = "feasible" if c.feasible else "**infeasible**"
        ratio = measured / c.mu_required if measured is not None and c.mu_required > 0 else None
        lines.append(
            f"| {c.kind} | {c.step} | {c.start:.2f}-{c.end:.2f} | {_fmt(c.mu_required)} | {_fmt(measured)} | "
            f"{_fmt(ratio)} | {_fmt(c.mu_available)} | {verdict} |"
        )
    return lines


def key_figures(layout: Layout) -> list[str]:
    """Bullet points of the numbers the README's discussion rests on (medians over seeds)."""
    rd = layout.reader
    out = []
    for case in layout.cases:
        ms = {
            ds: [
                m
                for s in range(layout.seeds)
                if (m := rd.metrics(Run(case, s, ds))) and m.get("com_error_rms") is not None
            ]
            for ds in layout.ds
        }
        if not ms[layout.main_ds]:
            continue
        planned, simulated, rms, swing, swing_acc = [], [], [], [], []
        for ds in layout.ds:
            peaks, sims, durations, accelerations = [], [], [], []
            for s in range(layout.seeds):
                r = Run(case, s, ds)
                plan = rd.plan(r)
                vp = (plan or {}).get("velocity_peaks")
                if plan is None or not isinstance(vp, dict):
                    continue
                peaks.append(vp.get("sagittal_with_windows") if ds else vp.get("sagittal_single_contact"))
                sims.append(_peak_sim_velocity(rd, r))
                duration, acceleration = swing_figures(plan)
                durations.append(duration)
                accelerations.append(acceleration)
            planned.append(_median_range(peaks))
            simulated.append(_median_range(sims))
            rms.append(_median_range([m["com_error_rms"] for m in ms[ds]], 1e3))
            swing.append(_median_range(durations))
            swing_acc.append(_median_range(accelerations))
        line = (
            f"**{case.name}**: peak sagittal CoM velocity planned {' / '.join(planned)} m/s and simulated "
            f"{' / '.join(simulated)} m/s, CoM error rms {' / '.join(rms)} mm, planned swing "
            f"{' / '.join(swing)} s with peak swing-foot acceleration {' / '.join(swing_acc)} m/s^2 at "
            f"double_support_fraction {' / '.join(f'{d:g}' for d in layout.ds)}"
        )
        rows = friction_rows(layout, case) or []
        ratio = {
            k: [meas / c.mu_required for c, meas in rows if c.kind == k and meas is not None and c.mu_required > 0]
            for k in ("single", "double")
        }
        if ratio["single"] and ratio["double"]:
            line += (
                f"; MuJoCo's friction demand per phase over the planner's prediction: median {np.median(ratio['single']):.2f} "
                f"(max {max(ratio['single']):.2f}) in single support, {np.median(ratio['double']):.2f} "
                f"(max {max(ratio['double']):.2f}) in double support"
            )
        cop = [
            st["cop_excursion"] for m in ms[layout.main_ds] for st in m.get("per_step", []) if st.get("cop_excursion")
        ]
        manifest = rd.manifest(Run(case, 0, layout.main_ds)) or {}
        sole = (manifest.get("body") or {}).get("sole")
        if cop:
            line += f"; CoP excursion from the planned point foothold: median {np.median(cop) * 1e3:.0f} mm"
            if sole:
                line += f" (the sole's half length is {sole[0] / 2 * 1e3:.0f} mm)"
        out.append(f"- {line}.")
    return out


def per_step_table(layout: Layout, case: Case) -> list[str]:
    """Plan vs physics per step (seed 0, main ds)."""
    m = layout.reader.metrics(Run(case, 0, layout.main_ds))
    if m is None:
        return ["(no run)"]
    lines = [
        "| step | foot | apex xdot plan / sim (m/s) | apex ydot plan / sim (m/s) | touchdown t plan / sim (s) "
        "| landing error (mm) | CoP excursion (mm) | peak friction use |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in m.get("per_step", []):
        pv, sv = s.get("planned_apex_velocity") or [None, None], s.get("apex_velocity") or [None, None]
        lines.append(
            f"| {s['step']} | {s['foot']} | {_fmt(pv[0])} / {_fmt(sv[0])} | {_fmt(pv[1], 1, 2)} / {_fmt(sv[1], 1, 2)} "
            f"| {_fmt(s.get('planned_touchdown_time'))} / {_fmt(s.get('touchdown_time'))} "
            f"| {_fmt(s.get('landing_error'), 1e3)} | {_fmt(s.get('cop_excursion'), 1e3)} | {_fmt(s.get('peak_friction_use'))} |"
        )
    return lines


def extract_frame(video: Path, out: Path, fraction: float = 0.5) -> bool:
    """Save the frame ``fraction`` of the way through ``video`` as a PNG (atomically)."""
    try:
        import imageio.v2 as iio  # noqa: PLC0415

        from planner.atomic import atomic_path  # noqa: PLC0415

        frames = list(iio.mimread(str(video), memtest=False))
        frame = frames[max(0, min(len(frames) - 1, int(fraction * len(frames))))]
        with atomic_path(out) as tmp:
            iio.imwrite(str(tmp), frame)
        return True
    except (OSError, ValueError, RuntimeError, IndexError):
        return False


def write_report(layout: Layout, out: Path, matrix: MatrixSummary | None = None) -> dict[str, Any]:
    """Assemble report.md (and its figures, videos and frames) from the finished runs."""
    rd = layout.reader
    figs, vids, frames = out / "figures", out / "videos", out / "frames"
    for d in (figs, vids, frames):
        d.mkdir(parents=True, exist_ok=True)
    reuse = ""
    if matrix is not None:
        reuse = (
            f"{matrix.reused} of {matrix.total} runs were reused from earlier invocations (same configuration "
            f"hash) and {len(matrix.ran)} were run now. "
        )
    noise = layout.options.noise
    md = [
        "# footplace validation report: the paper's very rough terrains, walked in physics",
        "",
        f"Generated by `python -m experiments.report` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
        f"Seeds per terrain: {layout.seeds}; double_support_fraction {', '.join(f'{d:g}' for d in layout.ds)}; "
        f"heightfield noise unknown to the planner: {noise * 1e3:g} mm; robot `{layout.options.robot}`. "
        f"{reuse}Each run: plan -> mink IK -> OSQP whole-body QP at 1 kHz -> MuJoCo (`python -m experiments.walk`); "
        f"the raw run directories are under `{layout.root.name}/`. A run meets every target when it neither fell "
        f"nor failed, completed every step with no QP failure and no slip event, its CoM error rms is at most "
        f"{TARGETS['com_error_rms'] * 1e3:g} mm, its largest landing error at most {TARGETS['landing_error_max'] * 1e3:g} mm "
        f"and its friction margin p05 at least {MIN_FRICTION_MARGIN_P05:g}.",
        "",
    ]
    figures = key_figures(layout)
    md += ["## Key figures", "", *figures, ""]
    summary: dict[str, Any] = {"_key_figures": figures}
    if matrix is not None:
        summary["_matrix"] = {"runs": matrix.total, "reused": matrix.reused, "ran": len(matrix.ran)}
    for case in layout.cases:
        lines, s = terrain_table(layout, case)
        s["distinct"] = distinct_terrains(case, layout.seeds, noise, layout.options)
        summary[case.name] = s
        changes = " ".join(f"{k}={v}" for k, v in case.overrides)
        md += [
            f"## {case.name}",
            "",
            f"Preset `{case.preset}`{f' with `{changes}`' if changes else ''}: {case.note}. "
            f"Source: {PRESETS[case.preset].source}.",
            "",
        ]
        same = ""
        if s["distinct"] < s["runs"]:
            same = (
                f" The preset has no random element and no heightfield noise was asked, so the {s['runs']} seeds "
                f"are {s['distinct']} distinct walk{'s' if s['distinct'] != 1 else ''} (runs are bitwise deterministic); "
                "`--terrain-noise M` makes each seed a different terrain."
            )
        md += [
            f"Across seeds at double_support_fraction {layout.main_ds:g}: **{s['passed']} of {s['runs']}** runs meet "
            f"every target.{same}",
            "",
            *lines,
            "",
        ]
        if s["failures"]:
            md += ["Failures (exactly why):", ""] + [f"- {f}" for f in s["failures"]] + [""]
        md += ["### Multi-contact windows (medians [ranges] over seeds)", "", *ds_table(layout, case), ""]
        md += [
            "### Friction: prediction before simulation vs MuJoCo (seed 0)",
            "",
            "The prediction is the planner's point-mass check (`python -m planner check`); it leaves out the swing "
            "leg's momentum, the touchdown impact and the QP's friction safety factor (0.7), so the measured over "
            "predicted ratio is the margin to apply to it.",
            "",
            *feasibility_table(layout, case),
            "",
        ]
        md += ["### Plan vs physics per step (seed 0)", "", *per_step_table(layout, case), ""]
        src = layout.root / Run(case, 0, layout.main_ds, video=True).name
        for name in ("phase.png", "com.png"):
            if rd.metrics(Run(case, 0, layout.main_ds)) is not None and (src / "plots" / name).is_file():
                copy_file(src / "plots" / name, figs / f"{case.name}_{name}")
                md += [f"![{case.name} {name}](figures/{case.name}_{name})", ""]
        video = next((p for p in (src / "walk.mp4", src / "walk.partial.mp4") if p.is_file()), None)
        if video is None:
            md += ["No video: the run ended before any simulation (see the failures above).", ""]
        else:
            copy_file(video, vids / f"{case.name}.mp4")
            partial = " (partial: the run ended early)" if video.name.endswith(".partial.mp4") else ""
            md += [f"Video{partial}: [videos/{case.name}.mp4](videos/{case.name}.mp4)", ""]
            if extract_frame(vids / f"{case.name}.mp4", frames / f"{case.name}.png"):
                summary[case.name]["frame"] = str(frames / f"{case.name}.png")
    write_text(out / "report.md", "\n".join(md) + "\n")
    write_json(out / "summary.json", summary)
    return summary


def update_readme(readme: Path, summary: dict[str, Any], out: Path) -> None:
    """Rewrite the README section between the report markers (table and frames).

    Raises:
        ExperimentError: the README has no report section.
    """
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise ExperimentError(f"{readme} has no {BEGIN} ... {END} section to update")
    docs = readme.parent / "docs" / "report"
    docs.mkdir(parents=True, exist_ok=True)
    rows = [
        "| terrain | runs meeting every target | CoM error rms (mm) | landing error max (mm) | slip events | friction margin p05 | failures |",
        "|---|---|---|---|---|---|---|",
    ]
    images = []
    for preset, s in summary.items():
        if preset.startswith("_"):
            continue
        r = s["rows"]
        fails = "; ".join(s.get("reasons", [])) or "none"
        rows.append(
            f"| {preset} | {seed_note(s['passed'], s['runs'], s.get('distinct', s['runs']))} | {r['CoM error rms (mm)']} | {r['landing error max (mm)']} | {r['slip events']} | {r['friction margin p05']} | {fails} |"
        )
        if s.get("frame"):
            copy_file(s["frame"], docs / f"{preset}.png")
            images.append(f"![{preset}](docs/report/{preset}.png)")
    # publish the report next to the README (figures and frames; videos stay in the report directory)
    copy_file(out / "summary.json", docs / "summary.json")
    videos = os.path.relpath(out / "videos", docs)
    write_text(docs / "report.md", (out / "report.md").read_text(encoding="utf-8").replace("(videos/", f"({videos}/"))
    for fig in sorted((out / "figures").glob("*.png")):
        copy_file(fig, docs / "figures" / fig.name)
    body = [
        BEGIN,
        f"Generated by `python -m experiments.report --out {out} --readme {readme.name}`; do not edit by hand. "
        "The full report (tables per terrain, the double-support comparison, the friction prediction against "
        "MuJoCo, plan vs physics per step, figures) is [docs/report/report.md](docs/report/report.md); the videos "
        f"are in `{out}/videos/`.",
        "",
        *rows,
        "",
        *summary.get("_key_figures", []),
        "",
        " ".join(images),
        END,
    ]
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    write_text(readme, head + "\n".join(body) + tail)


def _ds_list(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ExperimentError(f"--ds: expected comma-separated numbers in [0, 1), got {text!r}") from None
    if not values or any(not (0 <= v < 1) for v in values) or len(set(values)) != len(values):
        raise ExperimentError(f"--ds: expected distinct numbers in [0, 1), got {text!r}")
    return values


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m experiments.report``."""
    p = argparse.ArgumentParser(prog="python -m experiments.report", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="report directory (runs go to DIR/runs)")
    p.add_argument(
        "--cases",
        default=",".join(c.name for c in CASES),
        help="comma-separated case studies: " + ", ".join(CASE_NAMES),
    )
    p.add_argument("--seeds", type=int, default=SEEDS)
    p.add_argument("--ds", default=",".join(f"{d:g}" for d in DS_FRACTIONS), help="double_support_fraction list")
    p.add_argument("--jobs", type=int, default=cpu_count())
    p.add_argument("--terrain-noise", type=float, default=0.0, metavar="M")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="applied to every run")
    p.add_argument("--robot", default=str(DEFAULT_ROBOT), metavar="PATH", help="robot folder or scene XML")
    p.add_argument("--readme", help="README file whose report section to rewrite")
    return p


def _layout(args: argparse.Namespace) -> Layout:
    names = [x for x in args.cases.split(",") if x]
    unknown = [x for x in names if x not in CASE_NAMES]
    if unknown or not names:
        raise ExperimentError(f"--cases: unknown {unknown or names} (valid: {', '.join(CASE_NAMES)})")
    if args.seeds < 1 or args.jobs < 1:
        raise ExperimentError(f"--seeds and --jobs: expected integers >= 1, got {args.seeds} and {args.jobs}")
    options = Options(noise=args.terrain_noise, overrides=tuple(parse_sets(args.set).items()), robot=Path(args.robot))
    return Layout(Path(args.out) / "runs", tuple(CASE_NAMES[x] for x in names), args.seeds, _ds_list(args.ds), options)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit codes as every command's (:mod:`planner.exitcodes`)."""
    args = build_parser().parse_args(argv)
    out = Path(args.out)
    try:
        layout = _layout(args)
        main_ds = layout.main_ds
        runs = [
            Run(case, s, ds, video=(s == 0 and ds == main_ds))
            for case in layout.cases
            for s in range(layout.seeds)
            for ds in layout.ds
        ]
        # validate the configuration once before anything runs (bad robot, spec, seed: exit 2)
        _resolve(runs[0].config(layout.root, layout.options))
        matrix = execute(runs, layout.root, args.jobs, layout.options)
        if matrix.stopped_by is not None:
            print(
                f"interrupted ({matrix.stopped_by}): {len(matrix.ran)} runs finished, {matrix.interrupted} "
                f"interrupted, {matrix.not_started} not started; no report written (the same command continues)",
                file=sys.stderr,
            )
            return exitcodes.INTERRUPTED
        for line in matrix.mismatched:
            print(f"warning: a run resolved to another configuration hash than expected: {line}", file=sys.stderr)
        summary = write_report(layout, out, matrix)
        if args.readme:
            update_readme(Path(args.readme), summary, out)
    except (planner.PlannerError, RobotError, ExperimentError, OSError) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code
    print(f"report: {out / 'report.md'}")
    return exitcodes.OK


if __name__ == "__main__":
    sys.exit(main())
