"""A run directory holds exactly one run and loses nothing.

* A directory that already holds a run (any of :data:`RUN_MARKERS`) is refused
  (:class:`~experiments.errors.RunDirExists`) unless ``force``, which empties it first: no file of
  an earlier run survives next to the new one. A non-empty directory that holds no run is never
  emptied.
* Records are written atomically (:mod:`experiments.records`); the event log ``events.jsonl`` is
  append-only, one JSON object a line flushed as it happens, every line carrying the run's id.
* ``status.json`` is written last (running -> done | failed | interrupted), with the run id and
  the configuration hash: a directory whose status is not ``done``/``failed`` is incomplete.
"""

from __future__ import annotations

import enum
import json
import os
import shutil
import signal
import time
import uuid
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

from experiments.errors import RunDirError, RunDirExists
from experiments.records import read_json, to_jsonable, write_json

RUN_MARKERS = ("manifest.json", "status.json", "events.jsonl", "metrics.json", "log.npz", "log.partial", "plan.json")


class RunStatus(enum.StrEnum):
    """The life of a run (``status.json``)."""

    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    INTERRUPTED = "interrupted"


FINISHED = (RunStatus.DONE, RunStatus.FAILED)  # deterministic outcomes: a run with the same hash is reusable


def new_run_id() -> str:
    """A fresh run id (a random UUID, hex): tells apart two runs written into the same directory."""
    return uuid.uuid4().hex[:16]


def is_run_dir(path: Path) -> bool:
    """Whether ``path`` holds (part of) a run."""
    return any((path / name).exists() for name in RUN_MARKERS)


def read_status(path: Path) -> dict[str, Any] | None:
    """The status record of a run directory, if any."""
    data = read_json(path / "status.json")
    return data if isinstance(data, dict) else None


def _empty(path: Path) -> None:
    for entry in path.iterdir():
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


class RunDir:
    """One run's output directory (module docstring).

    Args:
        path: the directory (created if missing).
        run_id: the run's id, written on every event and in the status.
        force: replace a run already there (its files are removed first).

    Raises:
        RunDirExists: ``path`` holds a run and ``force`` is false.
        RunDirError: ``path`` cannot be created or written, or is a non-empty directory without a
            run.
    """

    def __init__(self, path: str | Path, run_id: str, *, force: bool = False) -> None:
        self.path = Path(path)
        self.run_id = run_id
        if self.path.exists() and not self.path.is_dir():
            raise RunDirError(f"the output path {self.path} is a file; choose a directory for --out")
        if self.path.is_dir() and any(self.path.iterdir()):
            if not is_run_dir(self.path):
                raise RunDirError(
                    f"the output directory {self.path} is not empty and holds no run; choose a new or empty --out"
                )
            if not force:
                status = read_status(self.path) or {}
                raise RunDirExists(
                    f"the output directory {self.path} already holds a run (status {status.get('status', 'unknown')}, "
                    f"run {status.get('run', 'unknown')}); choose another --out, or pass --force to replace it"
                )
            try:
                _empty(self.path)
            except OSError as exc:
                raise RunDirError(f"cannot empty the output directory {self.path} for --force: {exc}") from None
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirError(f"cannot create the output directory {self.path}: {exc}; choose another --out") from None
        if not os.access(self.path, os.W_OK):
            raise RunDirError(f"the output directory {self.path} is not writable; choose another --out")
        self._events = (self.path / "events.jsonl").open("x", encoding="utf-8")

    def file(self, name: str) -> Path:
        """Path of a file in the run directory."""
        return self.path / name

    def set_status(self, status: RunStatus, **info: Any) -> None:
        """Write ``status.json`` (atomically)."""
        write_json(self.path / "status.json", {"status": status.value, "run": self.run_id, "time": time.time(), **info})

    def event(self, kind: str, **data: Any) -> None:
        """Append one event (with the run id) to ``events.jsonl`` and flush it to disk."""
        record = {"run": self.run_id, "event": kind, **data}
        self._events.write(json.dumps(to_jsonable(record), allow_nan=False) + "\n")
        self._events.flush()

    def close(self) -> None:
        """Close the event log."""
        self._events.close()


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived; the run records what it has and stops."""


@contextmanager
def _handling(handler: Any) -> Iterator[None]:
    """SIGINT and SIGTERM handled by ``handler`` inside the block (restored after; outside the
    main thread signals are left alone).
    """
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for s in old:
            signal.signal(s, handler)
    except ValueError:  # not the main thread: leave signals alone
        old = {}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def interruptible() -> AbstractContextManager[None]:
    """Turn SIGINT/SIGTERM into :class:`Interrupted` inside the block (restored after), also when
    the process started with SIGINT ignored (a background job).
    """

    def handler(signum: int, frame: FrameType | None) -> None:
        del frame
        raise Interrupted(signal.Signals(signum).name)

    return _handling(handler)


def uninterrupted() -> AbstractContextManager[None]:
    """Ignore SIGINT and SIGTERM inside the block (restored after): for a run's last records,
    which take seconds and must not leave ``status.json`` at ``running``.
    """
    return _handling(signal.SIG_IGN)
