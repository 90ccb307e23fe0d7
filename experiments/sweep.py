"""``python -m experiments.sweep``: robustness sweeps, a grid of perturbed episodes.

    python -m experiments.sweep --preset P [--spec F] [--set K=V ...] [--robot PATH]
        --axis NAME=V1,V2,... [--axis ...] [--seeds N] --out DIR [--jobs N] [--executor process|ray]
        [any perturbation option of experiments.walk, as the base of every trial]

Axes and the grid: :mod:`experiments.trials` (the baseline, every axis nominal, is always in the
grid). Every trial is :func:`experiments.episode.run_episode` in a worker
(:mod:`experiments.executors`). DIR receives:

* ``trials.jsonl``: one line per finished trial, appended and flushed as it finishes: its
  configuration hash, every axis value, the seed, whether it is the baseline, ``survived``, the
  fixed metrics (:data:`experiments.metrics.METRIC_KEYS`), ``failure`` (a record: kind, step,
  time, quantity, value, limit, joints) and its wall time. Re-running the same command skips the
  trials whose hash is already there (a change to the walk's code changes every hash) and runs the
  rest, including those an interruption cut short; one Ctrl-C stops cleanly (exit 130), keeping
  every finished line.
* ``sweep.json``: the command, the axes, the base configuration, versions, written first.
* ``summary.json``, ``sweep.md`` and ``heat_A_B.png`` per pair of axes
  (:mod:`experiments.sweep_summary`), written at the end from every record in ``trials.jsonl``
  that belongs to this grid.

Progress (trials done, rate, time left) goes to stderr. Exit codes: 0 the sweep finished (however
many trials survived), 2 bad arguments, 4 DIR unusable, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

from experiments.errors import ConfigError, ExperimentError, RunDirError
from experiments.executors import EXECUTORS, runner
from experiments.exits import exit_for
from experiments.manifest import build_manifest
from experiments.matrix import cpu_count
from experiments.records import to_jsonable, write_json
from experiments.rundir import Interrupted, interruptible
from experiments.sweep_summary import heat_maps, markdown, summarise
from experiments.trials import Axis, Trial, build_grid, default_base, nominal_value, parse_axis, trial_label
from experiments.walk import add_perturbation_arguments, perturbations_from_args
from models.errors import RobotError
from models.robot import DEFAULT_ROBOT
from planner import exitcodes
from planner.atomic import write_text
from planner.errors import PlannerError
from planner.spec import parse_sets

TRIALS_FILE = "trials.jsonl"


def read_records(path: Path) -> list[dict[str, Any]]:
    """The records of a ``trials.jsonl`` (a line cut short by a kill is skipped)."""
    out: list[dict[str, Any]] = []
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return out
    for line in text.splitlines():
        try:
            record = json.loads(line)
        except ValueError:
            continue
        if isinstance(record, dict) and "hash" in record:
            out.append(record)
    return out


class _Progress:
    def __init__(self, total: int, stream: TextIO) -> None:
        self.total, self.stream, self.done, self.t0 = total, stream, 0, time.perf_counter()

    def update(self, record: Mapping[str, Any], label: str) -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.t0
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = f"~{(self.total - self.done) / rate / 60:.1f} min left" if rate > 0 else "time left unknown"
        verdict = "survived" if record["survived"] else f"failed ({(record['failure'] or {}).get('kind', 'steps')})"
        self.stream.write(f"[{self.done}/{self.total}] {rate * 60:.1f} trials/min, {left} | {label}: {verdict}\n")
        self.stream.flush()


def _append(handle: TextIO, record: Mapping[str, Any]) -> None:
    handle.write(json.dumps(to_jsonable(record), sort_keys=True, allow_nan=False) + "\n")
    handle.flush()
    os.fsync(handle.fileno())


def _ends_cleanly(path: Path) -> bool:
    """Whether the file is empty or ends with a newline (a kill mid-line leaves neither)."""
    try:
        with path.open("rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() == 0:
                return True
            f.seek(-1, os.SEEK_END)
            return f.read(1) == b"\n"
    except FileNotFoundError:
        return True


def run_sweep(
    trials: Sequence[Trial],
    out: Path,
    *,
    executor: str = "process",
    jobs: int | None = None,
    stream: TextIO | None = None,
) -> tuple[list[dict[str, Any]], bool]:
    """Run the trials not yet in ``out/trials.jsonl`` (each distinct episode once); returns one
    record per trial of this grid (labelled with that trial's axes) and whether the sweep was
    interrupted (by SIGINT or SIGTERM, or a KeyboardInterrupt).

    Raises:
        RunDirError: ``out`` cannot be written.
        ConfigError: an unknown executor, or Ray missing.
    """
    stream = stream or sys.stderr
    run = runner(executor)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirError(f"--out {out}: cannot create it ({exc.strerror})") from None
    path = out / TRIALS_FILE
    hashes = {t.hash for t in trials}
    done = {r["hash"]: r for r in read_records(path) if r["hash"] in hashes}
    todo = list({t.hash: t for t in trials if t.hash not in done}.values())  # one run per distinct episode
    stream.write(
        f"{len(trials)} trials ({len(hashes)} distinct episodes): {len(done)} already in {path}, "
        f"{len(todo)} to run ({executor})\n"
    )
    progress = _Progress(len(todo), stream)
    interrupted = False
    try:
        with path.open("a", encoding="utf-8") as handle:
            if not _ends_cleanly(path):
                handle.write("\n")  # after a line a kill cut short

            def sink(trial: Trial, record: dict[str, Any]) -> None:
                _append(handle, record)
                done[trial.hash] = record
                progress.update(record, trial_label(trial))

            if todo:
                with interruptible():  # SIGINT and SIGTERM: stop the workers, keep the records
                    run(todo, jobs or cpu_count(), sink)
    except (Interrupted, KeyboardInterrupt):
        interrupted = True
        stream.write(f"interrupted: {progress.done} of {len(todo)} trials finished and kept; run the command again\n")
    except OSError as exc:
        raise RunDirError(f"--out {out}: cannot write {TRIALS_FILE} ({exc.strerror})") from None
    records = [
        {**done[t.hash], "axes": dict(t.values), "seed": t.seed, "baseline": t.baseline}
        for t in trials
        if t.hash in done
    ]
    return records, interrupted


def write_summary(
    records: Sequence[Mapping[str, Any]], axes: Sequence[Axis], nominal: Mapping[str, Any], out: Path, command: str
) -> dict[str, Any]:
    """``summary.json``, the heat maps and ``sweep.md``; returns the summary."""
    summary = summarise(records, [a.name for a in axes], nominal)
    write_json(out / "summary.json", summary)
    images = heat_maps(summary, out)
    write_text(out / "sweep.md", markdown(summary, command, images))
    return summary


def build_parser() -> argparse.ArgumentParser:
    """The argument parser."""
    p = argparse.ArgumentParser(prog="python -m experiments.sweep", description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--preset", help="a planner preset (python -m planner presets)")
    src.add_argument("--spec", help="a step spec file (TOML or JSON)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="preset parameter or spec field")
    p.add_argument("--robot", type=Path, default=DEFAULT_ROBOT, metavar="PATH", help="robot folder or scene XML")
    p.add_argument("--axis", action="append", default=[], metavar="NAME=V1,V2,...", help="a swept quantity")
    p.add_argument("--seeds", type=int, default=1, help="seeds 0 .. N-1 per grid point")
    p.add_argument("--out", required=True, type=Path, help="sweep directory (re-running resumes it)")
    p.add_argument("--jobs", type=int, default=None, help="trials at once (default: one per core)")
    p.add_argument("--executor", choices=EXECUTORS, default="process")
    add_perturbation_arguments(p)
    return p


def _sweep_record(
    args: argparse.Namespace, command: str, axes: Sequence[Axis], base: Any, trials: int
) -> dict[str, Any]:
    return build_manifest(
        {
            "command": command,
            "axes": {a.name: list(a.values) for a in axes},
            "seeds": args.seeds,
            "base": {
                "preset": args.preset,
                "spec": args.spec,
                "overrides": parse_sets(args.set),
                "robot": str(args.robot),
                "perturbations": base.perturbations.to_json(),
            },
            "executor": args.executor,
            "trials": trials,
        },
        seed=None,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (module docstring)."""
    args = build_parser().parse_args(argv)
    given = sys.argv[1:] if argv is None else list(argv)
    command = "python -m experiments.sweep " + " ".join(shlex.quote(a) for a in given)
    try:
        if args.jobs is not None and args.jobs < 1:
            raise ConfigError(f"--jobs: expected an integer >= 1, got {args.jobs}")
        axes = [parse_axis(a) for a in args.axis]
        spec = Path(args.spec) if args.spec else None
        base = default_base(args.preset, spec, parse_sets(args.set), args.robot, perturbations_from_args(args))
        trials = build_grid(base, axes, args.seeds)
        nominal = {a.name: nominal_value(a, base) for a in axes}
        try:
            args.out.mkdir(parents=True, exist_ok=True)
            write_json(args.out / "sweep.json", _sweep_record(args, command, axes, base, len(trials)))
        except OSError as exc:
            raise RunDirError(f"--out {args.out}: cannot write to it ({exc.strerror})") from None
        records, interrupted = run_sweep(trials, args.out, executor=args.executor, jobs=args.jobs)
        if interrupted:
            return exitcodes.INTERRUPTED
        summary = write_summary(records, axes, nominal, args.out, command)
    except (PlannerError, RobotError, ExperimentError, OSError) as exc:
        code, message = exit_for(exc) or (exitcodes.INTERNAL, str(exc))
        print(message, file=sys.stderr)
        return code
    print(
        f"{summary['trials']} trials, survived {summary['overall']['survived']}; baseline "
        f"{summary['baseline']['survived']}/{summary['baseline']['trials']}; results in {args.out}"
    )
    return exitcodes.OK


if __name__ == "__main__":
    sys.exit(main())
