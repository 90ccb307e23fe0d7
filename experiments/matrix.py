"""Run many walks, each in its own process, a few at a time, and stop cleanly on one Ctrl-C.

Each job is an ``experiments.walk`` command line with the run directory it writes and the
configuration hash it must resolve to (:mod:`experiments.config`). :func:`reusable` says whether a
directory already holds that run finished (``done`` or ``failed``: deterministic outcomes) with
that hash; only then is it reused, whatever its name. Anything else is run again with ``--force``.

One SIGINT or SIGTERM stops the matrix promptly: no queued job starts after it, the running ones
receive one SIGINT (they record themselves as ``interrupted``) and are waited for (then killed
after ``STOP_GRACE``), and :func:`run_jobs` returns with ``stopped_by`` set; it never raises
``KeyboardInterrupt``. Jobs run in sessions of their own, so a terminal's Ctrl-C reaches the matrix
alone and each job gets exactly the one SIGINT the matrix forwards.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType

from experiments.records import read_json
from experiments.rundir import FINISHED, RunStatus, read_status

POLL = 0.05  # s between checks of the running jobs
STOP_GRACE = 60.0  # s a job may take to record itself as interrupted before it is killed


@dataclass(frozen=True)
class Job:
    """One walk of a matrix.

    Attributes:
        name: its name (the run directory's).
        out: the run directory.
        command: the command line.
        config_hash: the configuration hash the run must have.
        log: where its stdout and stderr go.
    """

    name: str
    out: Path
    command: tuple[str, ...]
    config_hash: str
    log: Path


@dataclass(frozen=True)
class JobResult:
    """A job that ran.

    Attributes:
        job: the job.
        exit_code: the process exit code.
        wall: its wall time, in [s].
        status: the status its run directory records (``None`` if it wrote none).
    """

    job: Job
    exit_code: int
    wall: float
    status: str | None


@dataclass
class MatrixOutcome:
    """What :func:`run_jobs` did.

    Attributes:
        results: the jobs that ran to an end (in completion order).
        interrupted: the jobs that were running when the matrix stopped.
        not_started: the jobs that never started.
        stopped_by: the signal that stopped the matrix, or ``None``.
    """

    results: list[JobResult] = field(default_factory=list)
    interrupted: list[Job] = field(default_factory=list)
    not_started: list[Job] = field(default_factory=list)
    stopped_by: str | None = None


def run_hash(out: Path) -> str | None:
    """The configuration hash recorded in a run directory's manifest, if any."""
    manifest = read_json(out / "manifest.json")
    return manifest.get("config_hash") if isinstance(manifest, dict) else None


def reusable(out: Path, config_hash: str) -> bool:
    """Whether ``out`` holds a finished run of exactly this configuration."""
    status = read_status(out) or {}
    return status.get("status") in FINISHED and status.get("config_hash") == config_hash == run_hash(out)


class _Stop:
    """Turns SIGINT/SIGTERM into a flag for the duration of a matrix (handlers restored after)."""

    def __init__(self) -> None:
        self.signal: str | None = None
        self._old: dict[int, object] = {}

    def __enter__(self) -> _Stop:
        def handler(signum: int, frame: FrameType | None) -> None:
            del frame
            self.signal = self.signal or signal.Signals(signum).name

        for s in (signal.SIGINT, signal.SIGTERM):
            try:
                self._old[s] = signal.signal(s, handler)
            except ValueError:  # not the main thread
                pass
        return self

    def __exit__(self, *exc: object) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)  # type: ignore[arg-type]


def _start(job: Job) -> subprocess.Popen[bytes]:
    job.log.parent.mkdir(parents=True, exist_ok=True)
    with job.log.open("wb") as log:
        return subprocess.Popen(job.command, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def run_jobs(
    jobs: Sequence[Job], parallel: int, on_done: Callable[[JobResult, int, int], None] | None = None
) -> MatrixOutcome:
    """Run ``jobs``, ``parallel`` at a time (module docstring); ``on_done(result, done, total)``
    is called as each ends.
    """
    outcome = MatrixOutcome()
    queue = list(jobs)
    running: dict[Job, tuple[subprocess.Popen[bytes], float]] = {}
    with _Stop() as stop:
        while queue or running:
            while queue and len(running) < parallel and stop.signal is None:
                job = queue.pop(0)
                running[job] = (_start(job), time.perf_counter())
            if stop.signal is not None:
                break
            for job, (proc, started) in list(running.items()):
                code = proc.poll()
                if code is None:
                    continue
                del running[job]
                status = (read_status(job.out) or {}).get("status")
                result = JobResult(job, code, time.perf_counter() - started, status)
                if status == RunStatus.INTERRUPTED:  # a job interrupted on its own stops the matrix too
                    outcome.interrupted.append(job)
                    stop.signal = stop.signal or "SIGINT (a walk was interrupted)"
                    continue
                outcome.results.append(result)
                if on_done is not None:
                    on_done(result, len(outcome.results), len(jobs))
            time.sleep(POLL)
        if stop.signal is not None:
            outcome.stopped_by = stop.signal
            outcome.not_started = queue
            for proc, _ in running.values():
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
            deadline = time.perf_counter() + STOP_GRACE
            for job, (proc, _) in running.items():
                try:
                    proc.wait(timeout=max(deadline - time.perf_counter(), 0.1))
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
                outcome.interrupted.append(job)
    return outcome


def walk_command(args: Sequence[str]) -> tuple[str, ...]:
    """``python -m experiments.walk ARGS`` with this interpreter."""
    return (sys.executable, "-m", "experiments.walk", *args)


def cpu_count() -> int:
    """The processes to run at once by default: one per core."""
    return os.cpu_count() or 1
