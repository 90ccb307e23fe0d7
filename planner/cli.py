"""Command line: ``python -m planner {plan,presets,preset,check,bench} ...``.

Errors print a message and exit non-zero, never a traceback (the exit codes of
:mod:`planner.exitcodes`, shared by every footplace command):

* exit 1: ``check --strict`` found an infeasible phase, a step out of reach or a foothold near a
  height jump;
* exit 2: bad arguments, an invalid spec (every problem listed) or a plan above the memory limit;
* exit 3: planning failed (the partial plan, marked ``"complete": false``, is written to --out);
* exit 4: an output file could not be written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner import exitcodes
from planner.atomic import write_text as write_atomic
from planner.body import REFERENCE_BODY
from planner.errors import PlanError, PlannerError, SpecError
from planner.spec import parse_sets


def _cmd_plan(args: argparse.Namespace) -> int:
    from planner.pipeline import plan  # noqa: PLC0415 (keep --help fast)
    from planner.spec import load_spec  # noqa: PLC0415

    spec = load_spec(args.spec)
    out = Path(args.out)
    try:
        result = plan(spec)
    except PlanError as exc:
        if exc.partial is not None:
            write_atomic(out, exc.partial.to_json())
            print(
                f"partial plan ({len(exc.partial.steps)} of {len(spec.steps)} steps, complete: false) written to {out}",
                file=sys.stderr,
            )
        raise
    write_atomic(out, result.to_json())
    peaks = result.velocity_peaks
    print(f"planned {len(result.steps)} steps, {result.duration:.3f} s -> {out}")
    if peaks is not None:
        print(
            f"velocity peaks (sagittal / lateral, m/s): single contact {peaks.sagittal_single_contact:.4f} / "
            f"{peaks.lateral_single_contact:.4f}, with multi-contact windows {peaks.sagittal_with_windows:.4f} / "
            f"{peaks.lateral_with_windows:.4f}"
        )
    for s in result.steps:
        if s.lateral_search is not None:
            print(
                f"  steps[{s.index}] {s.foot.value:5s} y = {s.cop[1]:+.5f} m  "
                f"({s.lateral_search.iterations} iterations, |v_y| = {s.lateral_search.residual:.2e} m/s)"
            )
    if args.plot:
        from planner.plots import plot_plan  # noqa: PLC0415

        for p in plot_plan(result, args.plot):
            print(f"  plot {p}")
    return 0


def _cmd_presets(args: argparse.Namespace) -> int:
    del args
    from dataclasses import fields  # noqa: PLC0415

    from planner.presets import PRESETS, PresetParams  # noqa: PLC0415

    for p in PRESETS.values():
        print(f"{p.name:12s} {p.description}")
        print(f"{'':12s} source: {p.source}")
    print("\nparameters (--set KEY=VALUE), with the flat preset's defaults:")
    for f in fields(PresetParams):
        print(f"  {f.name} = {getattr(PresetParams(), f.name)}")
    print("any other KEY is a spec path, e.g. --set lateral.tolerance=1e-8 or --set steps[3].apex_velocity=0.5")
    return 0


def _cmd_preset(args: argparse.Namespace) -> int:
    from planner.presets import build_preset  # noqa: PLC0415
    from planner.spec import spec_to_toml  # noqa: PLC0415

    spec = build_preset(args.name, seed=args.seed, overrides=parse_sets(args.set or []))
    out = Path(args.out)
    write_atomic(out, spec_to_toml(spec))
    print(f"preset {args.name} (seed {args.seed}, {len(spec.steps)} steps) -> {out}")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from planner.feasibility import check_plan, format_report  # noqa: PLC0415
    from planner.footing import footings, format_footing  # noqa: PLC0415
    from planner.pipeline import plan  # noqa: PLC0415
    from planner.reach import format_reach  # noqa: PLC0415
    from planner.spec import load_spec  # noqa: PLC0415

    result = plan(load_spec(args.spec))
    checks = check_plan(result, sole_length=args.sole_length, sole_width=args.sole_width)
    print(format_report(checks))
    if result.spec.reach is not None:
        print(format_reach(result.reach, result.spec.reach))
    feet = footings(result, args.sole_length, args.sole_width)
    print(format_footing(feet, args.sole_length, args.sole_width))
    if args.json:
        import dataclasses  # noqa: PLC0415
        import json  # noqa: PLC0415
        import math  # noqa: PLC0415

        def row(obj: Any) -> dict[str, Any]:  # a report row as JSON: enums by value, non-finite as null
            return {
                k: (v.value if hasattr(v, "value") else None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in dataclasses.asdict(obj).items()
            }

        rows = [row(c) for c in checks]
        reach = [row(x) for x in result.reach]
        footing = [{**row(f), "at": None if f.ok else list(f.at)} for f in feet]
        write_atomic(
            Path(args.json),
            json.dumps({"phases": rows, "reach": reach, "footing": footing}, indent=2, allow_nan=False),
        )
    infeasible = sum(not c.feasible for c in checks) + sum(not x.ok for x in result.reach) + sum(not f.ok for f in feet)
    return exitcodes.FAILED if infeasible and args.strict else exitcodes.OK


def _cmd_bench(args: argparse.Namespace) -> int:
    from planner.bench import run_bench  # noqa: PLC0415

    run_bench(repeats=args.repeats, paper=not args.no_paper)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``python -m planner``."""
    parser = argparse.ArgumentParser(
        prog="python -m planner", description="3D foot placement planner (Zhao & Sentis 2012)"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan a step spec (TOML or JSON) into a plan JSON")
    p.add_argument("spec", help="step spec file (.toml, or .json with the same structure)")
    p.add_argument("--out", required=True, help="plan JSON to write")
    p.add_argument("--plot", metavar="DIR", help="also write phase portraits and time profiles into DIR")
    p.set_defaults(func=_cmd_plan)
    p = sub.add_parser("presets", help="list the preset terrains")
    p.set_defaults(func=_cmd_presets)
    p = sub.add_parser("preset", help="write a preset's step spec")
    p.add_argument("name")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a preset parameter or a spec field")
    p.add_argument("--out", required=True, help="TOML spec file to write")
    p.set_defaults(func=_cmd_preset)
    p = sub.add_parser(
        "check",
        help="least friction coefficient each phase of a plan needs (point-mass model), each step's reach margin "
        "and footholds near a height jump",
    )
    p.add_argument("spec", help="step spec file")
    p.add_argument(
        "--sole-length", type=float, default=REFERENCE_BODY.sole_length, help="m (default: models/biped's sole)"
    )
    p.add_argument("--sole-width", type=float, default=REFERENCE_BODY.sole_width, help="m")
    p.add_argument("--json", metavar="FILE", help="also write the table as JSON")
    p.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 if any phase is infeasible, any step out of reach or any foothold near a height jump",
    )
    p.set_defaults(func=_cmd_check)
    p = sub.add_parser("bench", help="time plan() on the 25-step inclined preset and check exactness")
    p.add_argument("--repeats", type=int, default=21)
    p.add_argument("--no-paper", action="store_true", help="skip the (slow) paper-integrator baseline")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except SpecError as exc:
        print(f"error: invalid spec: {exc}", file=sys.stderr)
        return exitcodes.USAGE
    except PlanError as exc:
        print(f"error: planning failed: {exc}", file=sys.stderr)
        return exitcodes.PLAN
    except PlannerError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exitcodes.PLAN
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exitcodes.IO
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return exitcodes.INTERRUPTED
