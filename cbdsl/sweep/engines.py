"""Where a sweep's runs execute: a local process pool, or Dask distributed.

Both engines run :func:`cbdsl.sweep.worker.execute` on each task in worker
*processes* and yield the rows as they finish, in any order; the rows depend
on the tasks alone, so the sweep's table is the same whatever the engine and
the number of workers (apart from wall times).

* :class:`LocalEngine`: a ``multiprocessing`` pool (``spawn``) of ``jobs``
  workers that ignore SIGINT and SIGTERM (the sweep's own process handles
  them and ends the pool).
* :class:`DaskEngine`: a ``distributed.Client``. Without ``scheduler`` it
  starts a ``LocalCluster`` of ``jobs`` single-threaded worker processes
  listening on 127.0.0.1 only, without a dashboard, whose workers ignore
  SIGINT (:mod:`cbdsl.sweep.dask_workers`); with
  ``scheduler="tcp://HOST:PORT"`` it uses that cluster, whose workers need
  cbdsl installed and the sweep's folder mounted at the same path. Dask is
  the optional extra ``cbdsl[dask]``.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator, Sequence
from typing import Any, Protocol

from cbdsl.errors import UsageError
from cbdsl.sweep.plan import RunTask

__all__ = [
    "DaskEngine",
    "ENGINES",
    "Engine",
    "LocalEngine",
    "default_jobs",
    "make_engine",
]

#: The engines ``--engine`` accepts.
ENGINES = ("local", "dask")


def default_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class Engine(Protocol):
    """Runs tasks in worker processes and yields their rows as they finish."""

    workers: int

    def rows(self, tasks: Sequence[RunTask]) -> Iterator[dict[str, Any]]: ...

    def stop(self) -> None:
        """End at once: running tasks are abandoned (their folders are never completed)."""

    def close(self) -> None:
        """Release the workers after the last row."""


def _ignore_signals() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class LocalEngine:
    """A pool of ``jobs`` local worker processes."""

    def __init__(self, jobs: int) -> None:
        import multiprocessing

        self.workers = jobs
        self._pool = multiprocessing.get_context("spawn").Pool(jobs, initializer=_ignore_signals)

    def rows(self, tasks: Sequence[RunTask]) -> Iterator[dict[str, Any]]:
        from cbdsl.sweep.worker import execute

        yield from self._pool.imap_unordered(execute, tasks, chunksize=1)

    def stop(self) -> None:
        self._pool.terminate()
        self._pool.join()

    def close(self) -> None:
        self._pool.close()
        self._pool.join()


class DaskEngine:
    """Dask distributed: a ``LocalCluster`` on the loopback, or the cluster at ``scheduler``."""

    def __init__(self, jobs: int, scheduler: str | None = None, *, timeout: float = 30.0) -> None:
        """``timeout`` [s]: how long to try reaching ``scheduler``."""
        try:
            import distributed
        except ImportError:
            raise UsageError(
                "--engine dask needs Dask distributed, which is not installed",
                hint="install the extra: pip install 'cbdsl[dask]'",
            ) from None
        self._cluster = None
        if scheduler is None:
            import logging

            self._cluster = distributed.LocalCluster(
                n_workers=jobs,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            self._client = distributed.Client(self._cluster)
            from cbdsl.sweep.dask_workers import IgnoreInterrupts

            self._client.register_plugin(IgnoreInterrupts())
        else:
            try:
                self._client = distributed.Client(scheduler, timeout=timeout)
            except (OSError, TimeoutError, ValueError) as exc:
                from cbdsl.errors import CbdslIOError

                raise CbdslIOError(f"--scheduler: cannot reach {scheduler}: {exc}") from None
        self.workers = len(self._client.scheduler_info().get("workers", {})) or jobs
        self._futures: list = []

    def rows(self, tasks: Sequence[RunTask]) -> Iterator[dict[str, Any]]:
        from distributed import as_completed

        from cbdsl.sweep.worker import execute

        self._futures = self._client.map(execute, list(tasks), key=[f"run-{t.id}" for t in tasks])
        # the results come with the futures, gathered off this thread: a Ctrl-C then lands
        # in as_completed's plain wait, never inside Client.sync (whose cancel callback in
        # distributed 2026.11 raises NameError and prints its traceback when interrupted early)
        for _, row in as_completed(self._futures, with_results=True):
            yield row

    def stop(self) -> None:
        """Cancel what is in flight and close, quietly: distributed and tornado log the
        connections that a deliberate teardown closes as errors, with tracebacks."""
        import logging

        for name in ("distributed", "tornado.application", "asyncio"):
            logging.getLogger(name).setLevel(logging.CRITICAL)
        if self._futures:
            self._client.cancel(self._futures)
        self.close()

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_engine(name: str, jobs: int | None = None, scheduler: str | None = None) -> Engine:
    """The engine called ``name`` with ``jobs`` workers (default: the cores here)."""
    if name not in ENGINES:
        raise UsageError(f"unknown engine {name!r}", choices=ENGINES)
    if scheduler is not None and name != "dask":
        raise UsageError("--scheduler needs --engine dask")
    if jobs is not None and jobs < 1:
        raise UsageError(f"--jobs must be a whole number ≥ 1 (got {jobs})")
    jobs = jobs or default_jobs()
    return LocalEngine(jobs) if name == "local" else DaskEngine(jobs, scheduler)
