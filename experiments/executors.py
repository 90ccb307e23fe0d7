"""Where a sweep's trials run: a local process pool, or Ray (a local Ray, or a cluster).

Both run the very same function (:func:`experiments.trials.run_trial`) on the very same trial
records, so their records differ only in wall time (MuJoCo is bitwise deterministic on one
machine). Each worker uses one BLAS/OpenMP thread (:data:`THREAD_ENV`): the parallelism is across
trials.

* ``process``: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` start method (no
  forked MuJoCo state), ``jobs`` workers (default: one per core); workers ignore SIGINT, so one
  Ctrl-C reaches the sweep alone, which stops them.
* ``ray``: ``ray.init()`` starts a local Ray with ``jobs`` CPUs and nothing to configure; with
  ``RAY_ADDRESS`` set, the same call joins that cluster (whose nodes need footplace installed, as
  ``pip install -e '.[ray]'`` does here). Each trial is a task with one CPU.

Both keep at most ``WINDOW x jobs`` trials in flight and hand every finished record to the
caller's sink as it arrives, also when an interrupt (SIGINT or SIGTERM raised by the sweep's
:func:`experiments.rundir.interruptible`, or a KeyboardInterrupt) stops them (the records already
finished are handed over first; trials under way are abandoned and re-run on resume). A trial
whose worker died is a record with an internal failure, never an exception out of the sweep.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from typing import Any

from experiments.errors import ConfigError
from experiments.trials import Trial, failed_record, run_trial

THREAD_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
}
EXECUTORS = ("process", "ray")
WINDOW = 2  # trials in flight per job


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)


Sink = Callable[[Trial, dict[str, Any]], None]


def _outcome(trial: Trial, future: Future[dict[str, Any]]) -> dict[str, Any]:
    try:
        return future.result()
    except Exception as exc:  # the worker died (killed, out of memory, a crash in MuJoCo)
        return failed_record(trial, exc)


@contextmanager
def _thread_env() -> Iterator[None]:
    """:data:`THREAD_ENV` in the environment the workers inherit (restored after)."""
    old = {k: os.environ.get(k) for k in THREAD_ENV}
    os.environ.update(THREAD_ENV)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _new_pool(jobs: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(
        max_workers=jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
    )


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop the pool's workers now (trials under way are abandoned) and shut it down."""
    for p in list((getattr(pool, "_processes", None) or {}).values()):  # private, but the only handle
        if p.is_alive():
            p.terminate()
    pool.shutdown(wait=True, cancel_futures=True)


def run_process(
    trials: Sequence[Trial], jobs: int, sink: Sink, fn: Callable[[Trial], dict[str, Any]] = run_trial
) -> None:
    """Run ``trials`` on ``jobs`` worker processes, handing each record to ``sink`` as it
    finishes. A trial whose worker died is retried once in a new pool (a dead worker breaks every
    trial of its pool), then recorded as an internal failure. On an interrupt every record
    already finished is still handed over before the workers are stopped.
    """
    queue = list(trials)
    attempts: dict[int, int] = {}
    running: dict[Future[dict[str, Any]], Trial] = {}
    finished: list[tuple[Trial, Future[dict[str, Any]]]] = []
    with _thread_env():
        pool = _new_pool(jobs)
    try:
        while queue or running or finished:
            while queue and len(running) < jobs * WINDOW:
                trial = queue.pop(0)
                running[pool.submit(fn, trial)] = trial
            if running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                finished += [(running.pop(f), f) for f in done]
            broken = False
            while finished:
                trial, future = finished[0]
                if isinstance(future.exception(), BrokenProcessPool) and attempts.get(id(trial), 0) < 1:
                    attempts[id(trial)] = attempts.get(id(trial), 0) + 1
                    queue.insert(0, trial)
                    broken = True
                else:
                    sink(trial, _outcome(trial, future))
                finished.pop(0)
            if broken:
                queue[:0] = list(running.values())
                running.clear()
                _stop(pool)
                with _thread_env():
                    pool = _new_pool(jobs)
    finally:
        finished += [(t, f) for f, t in running.items() if f.done() and not f.cancelled()]
        for trial, future in finished:
            if future.exception() is None:
                sink(trial, future.result())
        _stop(pool)


def run_ray(trials: Sequence[Trial], jobs: int, sink: Sink, fn: Callable[[Trial], dict[str, Any]] = run_trial) -> None:
    """Run ``trials`` as Ray tasks (module docstring), handing each record to ``sink`` as it finishes.

    Raises:
        ConfigError: Ray is not installed.
    """
    try:
        import ray  # noqa: PLC0415 (optional extra)
    except ImportError:
        raise ConfigError("--executor ray needs Ray: pip install -e '.[ray]'") from None
    started = not ray.is_initialized()
    if started:
        local: dict[str, Any] = {} if os.environ.get("RAY_ADDRESS") else {"num_cpus": jobs}
        ray.init(
            runtime_env={"env_vars": THREAD_ENV},
            include_dashboard=False,
            log_to_driver=False,
            configure_logging=False,
            **local,
        )
    task = ray.remote(num_cpus=1, max_retries=0)(fn)
    queue = list(trials)
    running: dict[Any, Trial] = {}
    try:
        while queue or running:
            while queue and len(running) < jobs * WINDOW:
                trial = queue.pop(0)
                running[task.remote(trial)] = trial
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                trial = running.pop(ref)
                try:
                    record = ray.get(ref)
                except Exception as exc:  # the task's worker died
                    record = failed_record(trial, exc)
                sink(trial, record)
    finally:
        ready, _ = ray.wait(list(running), num_returns=len(running), timeout=0) if running else ([], [])
        for ref in ready:
            try:
                sink(running.pop(ref), ray.get(ref))
            except Exception:  # a failed task is re-run on resume
                continue
        for ref in running:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()


def runner(name: str) -> Callable[[Sequence[Trial], int, Sink], None]:
    """The executor called ``name``.

    Raises:
        ConfigError: an unknown name.
    """
    if name == "process":
        return run_process
    if name == "ray":
        return run_ray
    raise ConfigError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {name!r}")
