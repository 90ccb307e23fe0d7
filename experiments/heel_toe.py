"""``python -m experiments.heel_toe``: issue 11's acceptance walks, today's gait and the heel-to-toe
gait side by side, and the section they generate (``docs/heel_toe.md``, and a table in the README
between its heel-to-toe markers).

    python -m experiments.heel_toe --out runs/heel_toe [--doc docs/heel_toe.md] [--readme README.md]
        [--seeds 5] [--only CASE,...] [--jobs N]

Every case (:data:`CASES`) is walked with ``python -m experiments.walk`` twice per seed: as
``today`` (the preset with the case's own overrides, the default controller) and as
``heel_toe`` (plus the case's heel-to-toe overrides, :data:`HEEL_TOE`, and the lateral footholds
replanned from the measured state, ``--lateral-replan 1``, and the CoM corrected by the dynamic
filter, ``--dynamic-filter 2``: :mod:`controllers.dynamic_filter`). A run *meets every target* as in the
report (:func:`experiments.report.meets_targets`: no fall, every step, no QP failure, no slip
event, CoM error rms <= 30 mm, landing error max <= 20 mm, friction margin p05 >= 0.15).
Re-running reuses every run whose configuration hash is unchanged. Presets without a random
terrain are one walk whatever the seed, so they run one seed.

The heel-to-toe gait (:data:`HEEL_TOE`): the sole's rockers (``reach.rockers``), the reach surface
fitted to the legs' band (``reach.surface_fit = "band"``), the hips placed by the segments' masses
(``reach.hip_model = "segments"``: the legs' mass moves with the feet), no multi-contact window
(``double_support_fraction = 0``: with a foot rolling on an edge the quintic windows put the
point-mass ZMP up to 20-70 mm outside the feet) and a 0.65 s start (the first launch from rest is
gentler), with each case's own extras (:attr:`Case.heel_toe`: on flat 0.6 m steps the start
stance's rear foot three quarters of a step back, a shorter start where the first apex is near;
on the paper's terrain :data:`INCLINED_EXTRAS`; onto Table I's board :data:`MOCAP_EXTRAS`).
``inclined_level`` is ``inclined`` with level boards (``tilt_deg = 0``), the same rises and steps:
what the 10 deg rolls cost.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controllers.wbc import WBCConfig
from experiments.config import EpisodeConfig, WalkConfig
from experiments.errors import ExperimentError
from experiments.exits import exit_for
from experiments.matrix import Job, cpu_count, reusable, run_jobs, walk_command
from experiments.report import CASE_NAMES as REPORT_CASES
from experiments.report import _resolve, finished_metrics, meets_targets
from models.errors import RobotError
from planner import exitcodes
from planner.atomic import write_text
from planner.errors import PlannerError

BEGIN = "<!-- heel_toe:begin -->"
END = "<!-- heel_toe:end -->"
LATERAL_REPLAN = 1.0  # the heel-to-toe runs' controller.lateral_replan (controllers.step_adjust)
# the heel-to-toe runs' controller.dynamic_filter (controllers.dynamic_filter): IK passes along the
# CoM corrected for the whole body's angular momentum (on a rolling sole the CoP has no room to
# absorb it); 2: the fixed point's residual 4 mm (rms) on `inclined` seed 2, 16 mm after 1 (on a
# flat plan MuJoCo's inverse dynamics puts the whole body's ZMP 6 mm from the pivot after 2)
DYNAMIC_FILTER = 2
HEEL_TOE = (
    ("reach.rolling", "true"),
    ("com_surface", '"reach"'),
    ("reach.rockers", "true"),
    ("reach.surface_fit", '"band"'),
    ("reach.hip_model", '"segments"'),
    ("double_support_fraction", "0"),
    ("start.duration", "0.65"),
)
GAITS = ("today", "heel_toe")
# the paper's terrain: the start stance's rear foot a step back and a 0.4 s start (the first swing
# then lasts 0.7 s, not 0.44 s: its leg's momentum surged the CoM forward), 30 mm of leg slack,
# swings onto lower boards at their apex at 65 % of the swing (the foot stays within the leg's
# reach while the stance heel is down) and moving forward from lift-off (lift_fraction 0: a
# slower horizontal profile)
INCLINED_EXTRAS = (
    ("start.foot_x", "-0.6"),
    ("start.duration", "0.4"),
    ("reach.margin", "0.03"),
    ("swing.down_apex_share", "0.65"),
    ("lift_fraction", "0"),
)

# Table I's 0.385 m step up: the first swing rises mostly after it has passed under the hip (its
# apex as late as 70 % of the swing, swing.up_apex_share; at mid-swing its knee folded to 146 deg
# against the 137.5 deg joint) and moves forward from lift-off (lift_fraction 0: 135 deg, 137 with
# the preset's 0.15), the first stance's heel lifts 0.1 m before the CoM is over its toes
# (steps[0].rocker_lead: the stance leg lifts the hip over the folding swing leg; with that lead
# on every step the toe pivots braked the CoM on the board's ramp down and the walk fell at step
# 2), and 30 mm of leg slack as on the paper's terrain
MOCAP_EXTRAS = (
    ("reach.margin", "0.03"),
    ("lift_fraction", "0"),
    ("swing.up_apex_share", "0.7"),
    ("steps[0].rocker_lead", "0.1"),
)
# ... and the plan's clock re-timed from the measured CoM (controllers.clock, gain 5 1/s): by the
# clock the walk met every target too (CoM rms 16.6 mm), but fell at step 3 with the masses +10 %,
# with sensor noise 1e-3 and a 2-tick delay, and with the torso's CoM 2 cm forward (on the board's
# ramp down, the CoM slow at its pivots); re-timed, all three and -10 % meet every target
MOCAP_RETIME = 5.0


@dataclass(frozen=True)
class Case:
    """An acceptance walk of issue 11 §5: a preset, its own overrides, the heel-to-toe extras."""

    name: str
    preset: str
    overrides: tuple[tuple[str, str], ...]
    heel_toe: tuple[tuple[str, str], ...]
    target: str
    random_terrain: bool = False
    retime: float = 0.0  # the heel-to-toe runs' controller.retime (controllers.clock; 0: the plan's clock)


CASES = (
    Case(
        "flat_0.6",
        "flat",
        (("step_length", "0.6"), ("apex_velocity", "0.7"), ("com_height", "1.0")),
        (("start.foot_x", "-0.45"), ("start.duration", "0.6")),
        "0.6 m steps at 0.8 m/s average: every target",
    ),
    Case(
        "inclined",
        "inclined",
        (),
        INCLINED_EXTRAS,
        "the paper's Fig. 7a-b parameters: every target on >= 4 of 5 seeds",
        random_terrain=True,
    ),
    Case(
        "inclined_level",
        "inclined",
        (("tilt_deg", "0"),),
        INCLINED_EXTRAS,
        "the same rises and steps on level boards (no 10 deg rolls): what the rolls cost",
        random_terrain=True,
    ),
    Case(
        "inclined_rises",
        "inclined",
        REPORT_CASES["inclined_rises"].overrides,  # the report's case, as it walks today
        (),
        "3 cm rises at 0.35 m steps: every target",
        random_terrain=True,
    ),
    Case("mocap_board", "mocap_board", (), MOCAP_EXTRAS, "Table I's board: every target", retime=MOCAP_RETIME),
    Case(
        "flat_0.7",
        "flat",
        (("apex_velocity", "0.7"),),
        (("start.duration", "0.4"),),  # the 0.15 m to the first apex allow < 0.43 s at 0.7 m/s
        "0.3 m steps at 0.7 m/s apex: no fall",
    ),
)
CASE_NAMES = {c.name: c for c in CASES}


@dataclass(frozen=True)
class Run:
    """One walk: a case, a gait, a seed."""

    case: Case
    gait: str
    seed: int

    @property
    def name(self) -> str:
        """Stable directory name."""
        return f"{self.case.name}-{self.gait}-s{self.seed}"

    def overrides(self) -> dict[str, str]:
        """The run's ``--set`` values, in order: the case's, then the heel-to-toe gait's."""
        extra = (*HEEL_TOE, *self.case.heel_toe) if self.gait == "heel_toe" else ()
        return dict((*self.case.overrides, *extra))

    def config(self, root: Path) -> WalkConfig:
        """The walk this run is."""
        controller = (
            WBCConfig(lateral_replan=LATERAL_REPLAN, dynamic_filter=DYNAMIC_FILTER, retime=self.case.retime)
            if self.gait == "heel_toe"
            else WBCConfig()
        )
        episode = EpisodeConfig(
            preset=self.case.preset, seed=self.seed, overrides=self.overrides(), controller=controller
        )
        return WalkConfig(out=root / self.name, episode=episode, video=False, progress=False, force=True)

    def command(self, root: Path) -> tuple[str, ...]:
        """The ``experiments.walk`` command line of this run (it resolves to :meth:`config`)."""
        args = ["--preset", self.case.preset, "--seed", str(self.seed)]
        args += [f"--set={k}={v}" for k, v in self.overrides().items()]
        if self.gait == "heel_toe":
            args += ["--lateral-replan", f"{LATERAL_REPLAN:g}", "--dynamic-filter", str(DYNAMIC_FILTER)]
            if self.case.retime > 0:
                args += ["--retime", f"{self.case.retime:g}"]
        return walk_command([*args, "--out", str(root / self.name), "--no-progress", "--force"])


def runs_of(cases: Sequence[Case], seeds: int) -> list[Run]:
    """Every run of the section: per case, gait and seed (one seed without a random terrain)."""
    return [Run(c, g, s) for c in cases for g in GAITS for s in range(seeds if c.random_terrain else 1)]


def execute(runs: Sequence[Run], root: Path, jobs: int) -> str | None:
    """Run what is not already there with the same configuration hash; returns what stopped the
    runs early (a signal's name), if anything did.
    """
    todo = []
    for r in runs:
        config_hash = _resolve(r.config(root)).hash
        if not reusable(root / r.name, config_hash):
            todo.append(Job(r.name, root / r.name, r.command(root), config_hash, root / f"{r.name}.log"))
    print(f"{len(runs) - len(todo)} of {len(runs)} runs reused; running {len(todo)} on {jobs} cores", flush=True)
    outcome = run_jobs(
        todo, jobs, lambda result, i, n: print(f"[{i}/{n}] {result.job.name}: {result.status}", flush=True)
    )
    return outcome.stopped_by


def _median(values: Sequence[float | None], scale: float = 1.0) -> str:
    v = sorted(x * scale for x in values if x is not None and math.isfinite(x))
    if not v:
        return "n/a"
    mid = v[len(v) // 2] if len(v) % 2 else 0.5 * (v[len(v) // 2 - 1] + v[len(v) // 2])
    return f"{mid:.3g}" if len(v) == 1 else f"{mid:.3g} [{v[0]:.3g}, {v[-1]:.3g}]"


def _failure(m: Mapping[str, Any]) -> str:
    """A short name of a run's failure: its kind, the step, what failed and the joints at a limit."""
    f = m.get("failure")
    if not isinstance(f, dict):
        return ""
    where = f" at step {f['step']}" if f.get("step") is not None else ""
    what = f" ({f['quantity']}{', ' + ', '.join(f['joints']) if f.get('joints') else ''})" if f.get("quantity") else ""
    return f"{f.get('kind', 'failure')}{where}{what}"


def table(root: Path, cases: Sequence[Case], seeds: int) -> list[str]:
    """The section's table: per case and gait, the runs meeting every target and their figures."""
    lines = [
        "| case | gait | runs meeting every target | steps | CoM error rms (mm) | landing error max (mm) "
        "| slip events | friction margin p05 | failures |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cases:
        for g in GAITS:
            rs = [r for r in runs_of([c], seeds) if r.gait == g]
            ms = [m for r in rs if (m := finished_metrics(root / r.name)) is not None]
            if not ms:
                lines.append(f"| {c.name} | {g} | not run | | | | | | |")
                continue
            ok = sum(meets_targets(m) for m in ms)
            steps = ", ".join(f"{m.get('steps_completed')}/{m.get('steps_planned')}" for m in ms)
            fails = (
                "; ".join(f"{n}x {f}" if n > 1 else f for f, n in _counts(_failure(m) for m in ms).items()) or "none"
            )
            rms = _median([m.get("com_error_rms") for m in ms], 1e3)
            landing = _median([m.get("landing_error_max") for m in ms], 1e3)
            slips = _median([m.get("slip_events") for m in ms])
            p05 = _median([m.get("friction_margin_p05") for m in ms])
            row = f"| {c.name} | {g} | {ok} of {len(ms)} | {steps} | {rms} | {landing} | {slips} | {p05} | {fails} |"
            lines.append(row)
    return lines


def _counts(items: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for x in items:
        if x:
            out[x] = out.get(x, 0) + 1
    return out


def _sets(pairs: Sequence[tuple[str, str]]) -> str:
    return ", ".join(f"{k}={v}" for k, v in pairs) or "as the preset"


def _extras(c: Case) -> str:
    """The case's heel-to-toe extras, as the doc lists them."""
    parts = [f"`{k}={v}`" for k, v in c.heel_toe] + ([f"`--retime {c.retime:g}`"] if c.retime > 0 else [])
    return f"; heel-to-toe extras: {', '.join(parts)}" if parts else ""


def write_doc(doc: Path, root: Path, cases: Sequence[Case], seeds: int, command: str) -> list[str]:
    """Write the section's document; returns its table."""
    rows = table(root, cases, seeds)
    text = [
        "# Heel-to-toe walking: issue 11's acceptance walks",
        "",
        f"Generated by `{command}`; do not edit by hand. Runs in `{root}` (one `python -m experiments.walk` each).",
        "",
        "What each case must show:",
        "",
        *[f"- **{c.name}** (`{c.preset}`, {_sets(c.overrides)}): {c.target}{_extras(c)}" for c in cases],
        "",
        "`today`: the preset as the planner builds it today, the default controller. `heel_toe`: plus "
        + ", ".join(f"`{k}={v}`" for k, v in HEEL_TOE)
        + f" and the case's own extras, `--lateral-replan {LATERAL_REPLAN:g}` and `--dynamic-filter {DYNAMIC_FILTER}`"
        " (the CoM corrected so that the whole body's ZMP is on the plan's pivot, `controllers.dynamic_filter`).",
        "",
        *rows,
        "",
    ]
    write_text(doc, "\n".join(text))
    return rows


def update_readme(readme: Path, rows: Sequence[str], doc: Path, command: str) -> None:
    """Replace the README's heel-to-toe block with the table."""
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise ExperimentError(f"--readme {readme}: no {BEGIN} ... {END} block to replace")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    block = [BEGIN, f"Generated by `{command}`; do not edit by hand; the section is [{doc}]({doc}).", "", *rows, END]
    write_text(readme, head + "\n".join(block) + tail)


def build_parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m experiments.heel_toe", description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, type=Path, help="runs directory (re-running resumes it)")
    p.add_argument("--doc", type=Path, help="write the section here (e.g. docs/heel_toe.md)")
    p.add_argument("--readme", type=Path, help="replace the README's heel-to-toe block")
    p.add_argument("--seeds", type=int, default=5, help="seeds per case with a random terrain (default 5)")
    p.add_argument("--only", default="", help="comma-separated case names (default: all)")
    p.add_argument("--jobs", type=int, default=cpu_count(), help="walks at once (default: one per core)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; exit codes as every command's (:mod:`planner.exitcodes`)."""
    args = build_parser().parse_args(argv)
    try:
        if not 1 <= args.seeds <= 100:  # noqa: PLR2004
            raise ExperimentError(f"--seeds: expected 1 .. 100, got {args.seeds}")
        if args.jobs < 1:
            raise ExperimentError(f"--jobs: expected >= 1, got {args.jobs}")
        names = [n for n in args.only.split(",") if n]
        if args.readme is not None and args.doc is None:
            raise ExperimentError("--readme needs --doc (the README links the section's document)")
        if args.readme is not None and names:
            raise ExperimentError("--readme with --only would publish a partial table; hint: drop --only")
        unknown = [n for n in names if n not in CASE_NAMES]
        if unknown:
            raise ExperimentError(f"--only: unknown case(s) {unknown}; hint: one of {sorted(CASE_NAMES)}")
        cases = [CASE_NAMES[n] for n in names] if names else list(CASES)
        stopped = execute(runs_of(cases, args.seeds), args.out, args.jobs)
        if stopped is not None:
            print(f"interrupted ({stopped}); nothing written (the same command continues)", file=sys.stderr)
            return exitcodes.INTERRUPTED
        command = "python -m experiments.heel_toe " + " ".join(sys.argv[1:] if argv is None else argv)
        if args.doc is not None:
            rows = write_doc(args.doc, args.out, cases, args.seeds, command)
            if args.readme is not None:
                update_readme(args.readme, rows, args.doc, command)
        else:
            print("\n".join(table(args.out, cases, args.seeds)))
    except (PlannerError, RobotError, ExperimentError, OSError) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code
    return exitcodes.OK


if __name__ == "__main__":
    sys.exit(main())
