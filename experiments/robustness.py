"""``python -m experiments.robustness``: the documented robustness sweeps, and the section they
generate (``docs/robustness.md``, and a headline table in the README between its robustness
markers).

    python -m experiments.robustness --out runs/robustness [--doc docs/robustness.md] [--readme README.md]
        [--presets flat,slope] [--only FAMILY,...] [--set K=V ...] [--jobs N] [--executor process|ray]

Each family (:data:`FAMILIES`) is one ``experiments.sweep`` grid per preset, in
``OUT/PRESET/FAMILY/`` (re-running resumes every one of them; its baseline, every axis nominal,
is in the same grid):

* ``push_sagittal`` / ``push_lateral``: dv = +-0.15, +-0.3 m/s forward / sideways, at 4 phases
  (1/8, 3/8, 5/8, 7/8) of the single support of step ``DEFAULT_PUSH_STEP``; the sagittal pushes
  twice, with the plan played by the simulation clock (``controller.retime`` 0) and with its clock
  re-timed from the measured CoM (``RETIME``, :mod:`controllers.clock`); the lateral pushes
  twice, with the plan played by the clock (``controller.lateral_replan`` 0, today's controller)
  and with the lateral footholds replanned from the measured state (1, ``controllers.step_adjust``),
  in one grid, published as one row per controller (the family's ``compare`` axis) so that the two
  stand side by side;
* ``push_directions`` (``flat`` only): |dv| = 0.15, 0.3, 0.45, 0.6 m/s in 8 directions (every
  45 deg, ``push_dv`` and ``push_direction_deg``) at the same 4 phases, today's controller: the
  largest push survived at every phase, per direction (issue 12's figure);
* ``friction``: mu = 0.3, 0.4, 0.5, 0.7 (and the presets' 1.0 as the baseline), with a failed QP
  tick held (``controller.qp_fallback`` 0) and solved again (1, :mod:`controllers.qp_fallback`);
* ``friction_soft``: the same with the whole-body QP's soft friction pyramid
  (``controller.friction_hard`` 0.85, ``controller.friction_slack_weight`` 0.1; opt-in, the
  baseline is the default controller);
* ``model``: mass and inertia -15 % .. +15 %, torso CoM -2 / +2 cm (one axis each, so two
  grids in one family);
* ``sensor_noise``: sigma 0.5, 1, 2, 5 mrad (velocities 10x), over ``NOISY_SEEDS`` seeds;
* ``delay``: 1, 2, 3 ticks;
* ``terrain_noise``: 5 and 10 mm (one grid each; correlation ``TERRAIN_CORRELATION``, 0.05 m),
  over ``TERRAIN_SEEDS`` (10) seeds, four times, one row each: with swings that land at rest
  (``swing.touchdown_speed`` 0, today's plan) and descending at ``SOFT_TOUCHDOWN`` (the controller
  continuing down at that speed until contact), each with a flat stance foot pushing on all four
  sole corners (``controller.corner_sensing`` 0, today's controller) and, in double support, on the
  corners that touch (1);
* ``torque_scale``: actuator limits x 0.5, 0.7, 0.85.

The deterministic families run one seed: on ``flat`` and ``slope`` the seed changes only the
noise streams, so more seeds would repeat the same walk bitwise.
"""

from __future__ import annotations

import argparse
import itertools
import os
import shlex
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.config import EpisodeConfig
from experiments.errors import ExperimentError
from experiments.executors import EXECUTORS
from experiments.exits import exit_for
from experiments.sweep import run_sweep, write_summary
from experiments.sweep_summary import FEW_SLIPS, summarise, value_key
from experiments.trials import CONTROLLER_PREFIX, DEFAULT_PUSH_STEP, Axis, build_grid, nominal_value, parse_axis
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT
from planner import exitcodes
from planner.atomic import copy_file, write_text
from planner.errors import PlannerError
from planner.spec import parse_sets
from sim.perturb import PUSH_DURATION

NOISY_SEEDS = 3
TERRAIN_SEEDS = 10  # issue 12's targets are over at least 10 seeds
TERRAIN_CORRELATION = 0.05  # m, the terrain noise's smoothing length in issue 12's targets
PHASES = "0.125,0.375,0.625,0.875"
DIRECTIONS = "0,45,90,135,180,225,270,315"  # deg, 0 forward, 90 to the left (issue 12: 8 directions)
SOFT_TOUCHDOWN = 0.25  # m/s, the swing's downward speed at landing compared on noisy terrain
RETIME = 2.0  # 1/s, the re-timed plan clock's gain compared on sagittal pushes (controllers.clock)
BEGIN = "<!-- robustness:begin -->"
END = "<!-- robustness:end -->"


@dataclass(frozen=True)
class Family:
    """One kind of disturbance: one or more grids (each a list of axes) and its seeds.

    ``compare`` names some of the grid's axes (controller or spec settings); each combination of
    their values is published as a separate row, each against the grid's one baseline (every axis
    nominal): before and after, measured in the same sweep. ``presets`` limits the family to those
    presets (empty: every preset swept).
    """

    name: str
    grids: tuple[tuple[str, ...], ...]
    seeds: int = 1
    what: str = ""
    compare: tuple[str, ...] = ()
    presets: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        axes = {a.partition("=")[0] for grid in self.grids for a in grid}
        if isinstance(self.compare, str) or not set(self.compare) <= axes:
            raise ValueError(
                f"Family {self.name!r}: compare must be a tuple of its grids' axis names, got {self.compare!r}; "
                f"hint: one of {sorted(axes)}"
            )


FAMILIES = (
    Family(
        "push_sagittal",
        (("push_dvx=-0.3,-0.15,0.15,0.3", f"push_fraction={PHASES}", f"controller.retime=0,{RETIME:g}"),),
        what="pushes forward/back",
        compare=("controller.retime",),
    ),
    Family(
        "push_lateral",
        (("push_dvy=-0.3,-0.15,0.15,0.3", f"push_fraction={PHASES}", "controller.lateral_replan=0,1"),),
        what="pushes sideways",
        compare=("controller.lateral_replan",),
    ),
    Family(
        "push_directions",
        (("push_dv=0.15,0.3,0.45,0.6", f"push_direction_deg={DIRECTIONS}", f"push_fraction={PHASES}"),),
        what="pushes in 8 directions",
        presets=("flat",),
    ),
    Family(
        "friction",
        (("friction=0.3,0.4,0.5,0.7", "controller.qp_fallback=0,1"),),
        what="terrain friction",
        compare=("controller.qp_fallback",),
    ),
    Family(
        "friction_soft",
        (("friction=0.3,0.4,0.5,0.7", "controller.friction_hard=0.85", "controller.friction_slack_weight=0.1"),),
        what="terrain friction, soft QP friction pyramid (opt-in)",
    ),
    Family("model", (("mass_error=-0.15,-0.075,0.075,0.15",), ("com_offset=-0.02,0.02",)), what="model error"),
    Family("sensor_noise", (("sensor_noise=0.0005,0.001,0.002,0.005",),), NOISY_SEEDS, "sensor noise"),
    Family("delay", (("delay=1,2,3",),), what="actuation delay (ticks)"),
    Family(
        "terrain_noise",
        tuple(
            (
                f"terrain_noise={noise}",
                f"terrain_correlation={TERRAIN_CORRELATION:g}",
                f"swing.touchdown_speed=0,{SOFT_TOUCHDOWN}",
                "controller.corner_sensing=0,1",
            )
            for noise in ("0.005", "0.01")  # one grid per level: issue 12 sets a target for each
        ),
        TERRAIN_SEEDS,
        "unknown terrain noise (m)",
        compare=("swing.touchdown_speed", "controller.corner_sensing"),
    ),
    Family("torque_scale", (("torque_scale=0.5,0.7,0.85",),), what="actuator limits"),
)


def _grid_dir(out: Path, preset: str, family: Family, i: int) -> Path:
    return out / preset / (family.name if len(family.grids) == 1 else f"{family.name}-{i}")


def run_all(
    out: Path,
    presets: Sequence[str],
    families: Sequence[Family],
    overrides: Mapping[str, str],
    robot: Path,
    *,
    executor: str,
    jobs: int | None,
) -> tuple[dict[str, dict[str, dict[str, Any]]], bool]:
    """Run every grid; returns per preset, per grid directory name, its summary (and whether a
    Ctrl-C stopped it).
    """
    results: dict[str, dict[str, dict[str, Any]]] = {}
    for preset in presets:
        base = EpisodeConfig(preset=preset, overrides=dict(overrides), robot=robot)
        results[preset] = {}
        for family in families:
            if family.presets and preset not in family.presets:
                continue
            for i, grid in enumerate(family.grids):
                axes = [parse_axis(a) for a in grid]
                trials = build_grid(base, axes, family.seeds)
                where = _grid_dir(out, preset, family, i)
                sys.stderr.write(f"== {preset} / {where.name}\n")
                records, stopped = run_sweep(trials, where, executor=executor, jobs=jobs)
                if stopped:
                    return results, True
                command = _command(preset, axes, family.seeds, overrides, where)
                nominal = {a.name: nominal_value(a, base) for a in axes}
                summary = write_summary(records, axes, nominal, where, command)
                entry = {"family": family, "axes": axes, "summary": summary, "dir": where}
                if not family.compare:
                    results[preset][where.name] = entry
                else:
                    results[preset].update(_compared(where.name, entry, records, nominal))
    return results, False


def _compared(
    name: str, entry: Mapping[str, Any], records: Sequence[Mapping[str, Any]], nominal: Mapping[str, Any]
) -> dict[str, dict[str, Any]]:
    """One entry per combination of values of the family's ``compare`` axes: its trials and the
    grid's baseline.
    """
    family, axes = entry["family"], entry["axes"]
    compared = [next(a for a in axes if a.name == c) for c in family.compare]
    rest = [a for a in axes if a not in compared]
    out = {}
    for values in itertools.product(*(a.values for a in compared)):
        pairs = tuple((a.name, v) for a, v in zip(compared, values, strict=True))
        subset = [
            r
            for r in records
            if r.get("baseline") or all(value_key(r["axes"].get(n)) == value_key(v) for n, v in pairs)
        ]
        summary = summarise(subset, [a.name for a in rest], nominal)
        label = f"{name} [{'; '.join(f'{n.removeprefix(CONTROLLER_PREFIX)} {v}' for n, v in pairs)}]"
        out[label] = {**entry, "axes": rest, "summary": summary, "compare": pairs, "grid": name}
    return out


def _command(preset: str, axes: Sequence[Axis], seeds: int, overrides: Mapping[str, str], out: Path) -> str:
    sets = " ".join(f"--set {k}={v}" for k, v in overrides.items())
    ax = " ".join(f"--axis {a.name}={','.join(str(v) for v in a.values)}" for a in axes)
    return f"python -m experiments.sweep --preset {preset} {sets} {ax} --seeds {seeds} --out {out}".replace("  ", " ")


def _pct(s: Mapping[str, Any]) -> str:
    return "n/a" if not s.get("trials") else f"{s['survived']}/{s['trials']}"


def _few(s: Mapping[str, Any]) -> str:
    """Surviving trials with at most ``FEW_SLIPS`` slip events, of all."""
    return "n/a" if not s.get("trials") else f"{s.get('survived_few_slips', 'n/a')}/{s['trials']}"


def _mm(v: Any) -> str:
    return "n/a" if v is None else f"{v * 1e3:.1f}"


def _count(v: Any) -> str:
    return "n/a" if v is None else f"{v:g}"


def _limits(entry: Mapping[str, Any]) -> str:
    """The extremes of a grid's first axis in words."""
    summary, axes = entry["summary"], entry["axes"]
    parts = []
    if summary.get("push_directions"):
        for deg, ext in summary["push_directions"].items():
            parts.append(f"{deg} deg: {ext['largest_survived'] if ext['largest_survived'] is not None else 'none'}")
        return "largest dv survived at every phase: " + ", ".join(parts)
    info = summary["per_axis"][axes[0].name]
    for direction, ext in info["extremes"].items():
        parts.append(
            f"{direction}: survived to {ext['largest_survived'] if ext['largest_survived'] is not None else 'none'}"
            + (f", failed from {ext['smallest_failed']}" if ext["smallest_failed"] is not None else "")
        )
    return "; ".join(parts)


def table(results: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> list[str]:
    """The headline table: per preset and grid, survival, baseline, limits, margins."""
    rows = [
        f"| preset | disturbance | values | survived (perturbed) | of them with <= {FEW_SLIPS} slip | baseline | "
        "limits | friction margin p05, worst | CoM error rms, worst (mm) | slip events, worst | failures |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for preset, grids in results.items():
        for e in grids.values():
            s, fam = e["summary"], e["family"]
            values = "; ".join(f"{a.name} {','.join(str(v) for v in a.values)}" for a in e["axes"])
            if "compare" in e:
                values += "".join(f"; {n} {v}" for n, v in e["compare"])
            m = s["perturbed"]["margins"]
            fails = ", ".join(f"{k} {n}" for k, n in sorted(s["failures"].items())) or "none"
            worst_mu = m["friction_margin_p05"]["worst"]
            rows.append(
                f"| {preset} | {fam.what} | {values} | {_pct(s['perturbed'])} | {_few(s['perturbed'])} | "
                f"{_pct(s['baseline'])} | "
                f"{_limits(e)} | {'n/a' if worst_mu is None else f'{worst_mu:.2f}'} | "
                f"{_mm(m['com_error_rms']['worst'])} | {_count(m['slip_events']['worst'])} | {fails} |"
            )
    return rows


def publish(results: Mapping[str, Mapping[str, Mapping[str, Any]]], doc: Path) -> dict[tuple[str, str], Path]:
    """Copy every grid's ``sweep.md``, ``summary.json`` and heat maps next to the document
    (``DOC_DIR/robustness/PRESET/GRID/``); returns where each went.
    """
    where = {}
    for preset, grids in results.items():
        for name, e in grids.items():
            dest = doc.parent / "robustness" / preset / e.get("grid", name)
            dest.mkdir(parents=True, exist_ok=True)
            for f in [e["dir"] / "sweep.md", e["dir"] / "summary.json", *sorted(e["dir"].glob("heat_*.png"))]:
                if f.is_file():
                    copy_file(f, dest / f.name)
            where[(preset, name)] = dest
    return where


def document(
    results: Mapping[str, Mapping[str, Mapping[str, Any]]],
    command: str,
    out: Path,
    published: Mapping[tuple[str, str], Path] | None = None,
    doc: Path | None = None,
) -> str:
    """``docs/robustness.md``."""
    lines = [
        "# Robustness",
        "",
        f"Generated by `{command}`; do not edit by hand. Each row is one `python -m experiments.sweep` grid, "
        "its baseline (no perturbation, the same seeds) in the same grid. A trial survives when the robot does "
        "not fall, nothing fails (controller, IK, simulation) and every planned step is completed. Margins are "
        "over the surviving trials. The controller plays the plan by the clock and never replans, and swings "
        "land at rest (today's default, the baseline for closing the loop), except in the rows that name a "
        "compared setting, each in the same grid as its `0` row beside it: `controller.lateral_replan 1`, the "
        "lateral footholds replanned from the measured CoM state (`controllers.step_adjust`, opt-in); "
        f"`controller.retime {RETIME:g}`, the plan's clock re-timed from the measured sagittal CoM "
        "(`controllers.clock`, opt-in); "
        "`controller.qp_fallback 1`, a failed QP tick solved again by DAQP, exactly or with the stance rows "
        "relaxed (`controllers.qp_fallback`, the default since the 2 ms contact; `0` holds the last torques); "
        f"`swing.touchdown_speed {SOFT_TOUCHDOWN:g}`, swings that reach their planned landing descending at "
        f"{SOFT_TOUCHDOWN:g} m/s and keep descending at that speed until contact (opt-in); "
        "`controller.corner_sensing 1`, a flat stance foot in double support pushing only on the sole corners "
        "whose contact switches are closed (`WBCConfig.corner_sensing`, opt-in).",
        "",
        f"Pushes fall at a fraction of the single support of step {DEFAULT_PUSH_STEP} (0 = forward, 90 = the "
        f"robot's left), each an impulse over {PUSH_DURATION * 1e3:.0f} ms distributed by link mass; sensor noise "
        "sigma on joint angles and base orientation (rad), 10 sigma on rates; terrain noise is a heightfield "
        f"unknown to the planner (standard deviation, correlation {TERRAIN_CORRELATION:g} m). The limits column: "
        "going out from the "
        "nominal value, the largest deviation every trial survived and the first with a failure.",
        "",
        *table(results),
        "",
        "## Each grid",
        "",
    ]
    for preset, grids in results.items():
        listed = set()
        for name, e in grids.items():
            dest = (published or {}).get((preset, name))
            name = e.get("grid", name)  # noqa: PLW2901 (a compared grid is listed once)
            if name in listed:
                continue
            listed.add(name)
            if dest is not None and doc is not None:
                rel = os.path.relpath(dest / "sweep.md", doc.parent)
                lines.append(f"- {preset} / {name}: [{rel}]({rel}) (trials in `{e['dir']}`)")
            else:
                lines.append(f"- {preset} / {name}: `{e['dir'] / 'sweep.md'}`")
    return "\n".join(lines) + "\n"


def update_readme(readme: Path, rows: Sequence[str], command: str) -> None:
    """Rewrite the README's robustness block.

    Raises:
        ExperimentError: the README has no robustness markers.
    """
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        raise ExperimentError(f"{readme} has no {BEGIN} ... {END} section to update")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    note = f"Generated by `{command}`; do not edit by hand. Details: [docs/robustness.md](docs/robustness.md)."
    body = [BEGIN, note, "", *rows, END]
    write_text(readme, head + "\n".join(body) + tail)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (module docstring)."""
    p = argparse.ArgumentParser(prog="python -m experiments.robustness", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--doc", type=Path, default=None, help="write the section here (e.g. docs/robustness.md)")
    p.add_argument("--readme", type=Path, default=None, help="README whose robustness block to rewrite")
    p.add_argument("--presets", default="flat,slope")
    p.add_argument("--only", default=None, help="comma-separated families (default: all)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT)
    p.add_argument("--jobs", type=int, default=None)
    p.add_argument("--executor", choices=EXECUTORS, default="process")
    args = p.parse_args(argv)
    given = sys.argv[1:] if argv is None else list(argv)
    command = "python -m experiments.robustness " + " ".join(shlex.quote(a) for a in given)
    try:
        names = {f.name for f in FAMILIES}
        only = [n.strip() for n in args.only.split(",")] if args.only else sorted(names)
        unknown = [n for n in only if n not in names]
        if unknown:
            raise ExperimentError(f"--only: unknown families {unknown}; expected some of {sorted(names)}")
        families = [f for f in FAMILIES if f.name in only]
        presets = [s.strip() for s in args.presets.split(",") if s.strip()]
        results, stopped = run_all(
            args.out, presets, families, parse_sets(args.set), args.robot, executor=args.executor, jobs=args.jobs
        )
        if stopped:
            return exitcodes.INTERRUPTED
        rows = table(results)
        if args.doc is not None:
            args.doc.parent.mkdir(parents=True, exist_ok=True)
            published = publish(results, args.doc)
            write_text(args.doc, document(results, command, args.out, published, args.doc))
        if args.readme is not None:
            update_readme(args.readme, rows, command)
    except (PlannerError, RobotError, ExperimentError, OSError) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code
    print("\n".join(rows))
    return exitcodes.OK


if __name__ == "__main__":
    sys.exit(main())
