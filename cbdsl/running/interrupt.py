"""SIGINT and SIGTERM as a clean end of a run.

Inside :func:`signals_interrupt` both signals raise :class:`RunInterrupted`
(a ``KeyboardInterrupt`` carrying the signal's number). The scheduler catches
it between ticks and ends the run ``interrupted``; before a run has begun it
ends the command. While :func:`deferred` is in force (a run's final files are
being written) a signal is only noted, so those files are never cut short;
:func:`pending` tells the caller afterwards. A process exits with
``128 + signum`` (130 for SIGINT, 143 for SIGTERM) after an interruption.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator
from types import FrameType
from typing import TYPE_CHECKING, TypedDict

if TYPE_CHECKING:
    from cbdsl.report.log import Event, TickRecord

__all__ = [
    "RunInterrupted",
    "SignalWatch",
    "deferred",
    "pending",
    "raise_seen",
    "signals_interrupt",
]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State(TypedDict):
    installed: bool  # the handlers are in place
    deferring: int  # how many deferred() blocks are open
    pending: int | None  # the first signal that arrived while deferring
    seen: int | None  # the first signal that arrived at all


_state: _State = {"installed": False, "deferring": 0, "pending": None, "seen": None}


class RunInterrupted(KeyboardInterrupt):
    """A run ended by signal ``signum``; :attr:`exit_code` is ``128 + signum``."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


#: the packages whose compiler calls back into Python: an exception raised there is
#: swallowed and printed ("Exception ignored in …", with a traceback)
_COMPILERS = (f"{os.sep}numba{os.sep}", f"{os.sep}llvmlite{os.sep}")


def _compiling(frame: FrameType | None) -> bool:
    """Whether the interrupted code runs inside numba's or llvmlite's compiler."""
    while frame is not None:
        name = frame.f_code.co_filename
        if any(part in name for part in _COMPILERS):
            return True
        frame = frame.f_back
    return False


def _handler(signum: int, frame: FrameType | None) -> None:
    _state["seen"] = _state["seen"] or signum
    if _state["deferring"]:
        _state["pending"] = _state["pending"] or signum
        return
    if _compiling(frame):
        return  # noted: raised before the run's first tick, or by SignalWatch at the next
    raise RunInterrupted(signum)


def raise_seen() -> None:
    """Raise :class:`RunInterrupted` for a signal noted but not raised (it came while a
    kernel was compiling), if one was and nothing defers it."""
    signum = _state["seen"]
    if _state["installed"] and signum is not None and not _state["deferring"]:
        raise RunInterrupted(signum)


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`RunInterrupted` (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread() or _state["installed"]:
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in _SIGNALS}
    _state.update({"installed": True, "pending": None, "seen": None})
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _state["installed"] = False


class SignalWatch:
    """A run listener that ends the run at the next tick after a signal was seen.

    A signal whose exception was swallowed where it landed (Python ignores an
    exception raised inside a C callback, e.g. numba compiling a kernel mid-run)
    would otherwise be lost: the handler notes every signal, and this raises it
    between ticks.
    """

    def on_tick(self, tick: TickRecord) -> None:
        raise_seen()

    def on_event(self, event: Event) -> None:
        pass


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Note, rather than raise, a signal that arrives inside this block."""
    _state["deferring"] += 1
    try:
        yield
    finally:
        _state["deferring"] -= 1


def pending() -> int | None:
    """The signal that arrived while deferred (the first one), if any; clears it."""
    signum, _state["pending"] = _state["pending"], None
    return signum
