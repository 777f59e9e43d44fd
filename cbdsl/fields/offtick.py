"""Field work off the control tick: one worker thread that runs jobs in submission order.

An H controller's re-maps and refinements are *jobs*: functions of state it
copied at one tick (the masks' inputs, the field as last left by a job). A
:class:`FieldWorker` runs them on its own thread, one after the other in the
order they were submitted, so a field sees exactly the same sequence of
operations whatever the timing. The numba kernels they spend their time in
release the GIL (``nogil=True``), so the control tick goes on in the main
thread meanwhile, on the other core. The worker's kernels run on one thread
(``numba.set_num_threads`` is per thread): the tick holds the other core.

When the result is taken (:meth:`Job.result`) is the caller's decision, and it
must not depend on timing for runs to be reproducible: H adopts a job's result
at a fixed number of its own ticks after it submitted it
(``cbdsl.controllers.harmonic``). If the job has not finished by then, the
caller waits; :class:`WorkStats` counts those waits, apart from the jobs whose
result was needed at once (a step's first map).
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ["FieldWorker", "Job", "SWITCH_INTERVAL", "WorkStats"]

T = TypeVar("T")

#: The interpreter's thread switch interval [s] while a worker runs. The worker's kernels
#: release the GIL, but between them it runs a little Python; at the default 5 ms a tick
#: that wants the GIL back can wait that long for it (and the worker as long after each
#: kernel), so while a worker lives the interpreter switches sooner.
SWITCH_INTERVAL = 0.0005

_switch_lock = threading.Lock()
_switch_users = 0
_switch_saved = 0.005


def _hold_switch_interval(on: bool) -> None:
    """Count a worker in (``on``) or out; the first sets the interval, the last restores it."""
    global _switch_users, _switch_saved
    with _switch_lock:
        if on:
            if _switch_users == 0:
                _switch_saved = sys.getswitchinterval()
                sys.setswitchinterval(min(_switch_saved, SWITCH_INTERVAL))
            _switch_users += 1
        else:
            _switch_users -= 1
            if _switch_users == 0:
                sys.setswitchinterval(_switch_saved)


@dataclass
class WorkStats:
    """What a worker did and how long its callers waited for it [s]."""

    #: jobs run
    jobs: int = 0
    #: wall time the worker spent running jobs [s]
    busy_s: float = 0.0
    #: results taken at their due tick that were not ready yet, and the time waited [s]
    late: int = 0
    late_s: float = 0.0
    late_max_s: float = 0.0
    #: results needed at once (a step's first map), and the time waited for them [s]
    at_once: int = 0
    at_once_s: float = 0.0


class Job(Generic[T]):
    """One submitted function and, once it has run, its result (or its exception)."""

    __slots__ = ("_done", "_error", "_fn", "_result", "_stats")

    def __init__(self, fn: Callable[[], T], stats: WorkStats) -> None:
        self._fn = fn
        self._stats = stats
        self._done = threading.Event()
        self._result: T | None = None
        self._error: BaseException | None = None

    def done(self) -> bool:
        """Whether the job has run (what a caller must never branch on for its results)."""
        return self._done.is_set()

    def result(self, at_once: bool = False) -> T:
        """The job's result, waiting for it if need be; re-raises the job's exception.

        A wait is counted as *late* (the result was due, the worker had not finished)
        or, with ``at_once``, as a result needed at once.
        """
        if not self._done.is_set():
            t0 = time.perf_counter()
            self._done.wait()
            waited = time.perf_counter() - t0
            st = self._stats
            if at_once:
                st.at_once += 1
                st.at_once_s += waited
            else:
                st.late += 1
                st.late_s += waited
                st.late_max_s = max(st.late_max_s, waited)
        elif at_once:
            self._stats.at_once += 1
        if self._error is not None:
            raise self._error
        return self._result  # type: ignore[return-value]

    def _run(self) -> None:
        t0 = time.perf_counter()
        try:
            self._result = self._fn()
        except BaseException as exc:  # handed to the caller of result()
            self._error = exc
        finally:
            self._fn = None  # type: ignore[assignment]
            self._stats.jobs += 1
            self._stats.busy_s += time.perf_counter() - t0
            self._done.set()


class FieldWorker:
    """A thread that runs submitted jobs one at a time, in submission order.

    ``threads``: the numba threads its kernels may use (1: the tick holds the other
    core of a two-core machine; giving the worker both cores while the tick waits for
    it was tried, and on the shared machine made the waits several times longer: a
    parallel kernel waits for its slowest thread). Use as a context manager, or
    :meth:`close` it: the thread ends once every job submitted has run.
    """

    def __init__(
        self, threads: int = 1, name: str = "cbdsl-field-work", delay_s: float = 0.0
    ) -> None:
        """``delay_s`` [s]: sleep this long before each job (a slow worker, for tests)."""
        import numba

        top = int(getattr(numba.config, "NUMBA_NUM_THREADS", 1))  # numba's own thread count
        self.threads = max(1, min(threads, top))
        self.stats = WorkStats()
        self._delay = delay_s
        self._queue: queue.SimpleQueue[Job | None] = queue.SimpleQueue()
        self._last: Job | None = None
        self._closed = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        _hold_switch_interval(True)
        self._thread.start()

    def _loop(self) -> None:
        import numba

        numba.set_num_threads(self.threads)
        while True:
            job = self._queue.get()
            if job is None:
                return
            if self._delay > 0.0:
                time.sleep(self._delay)
            job._run()

    def submit(self, fn: Callable[[], T]) -> Job[T]:
        """Queue ``fn`` to run after every job submitted before it."""
        if self._closed:
            raise RuntimeError("the field worker is closed")
        job: Job[T] = Job(fn, self.stats)
        self._last = job
        self._queue.put(job)
        return job

    def drain(self) -> None:
        """Wait until every job submitted so far has run (their results are not taken)."""
        last = self._last
        if last is not None:
            last._done.wait()

    def close(self) -> None:
        """Let the queued jobs run, then end the thread."""
        if not self._closed:
            self._closed = True
            self._queue.put(None)
            self._thread.join()
            _hold_switch_interval(False)

    def __enter__(self) -> FieldWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
