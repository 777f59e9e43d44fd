"""A sweep's progress on a terminal: runs done, successes so far, estimated time left.

:class:`SweepProgress` draws one transient ``rich`` line; the estimate is the
wall time per run so far times the runs left (runs already complete when a
sweep resumes do not count towards the rate). Whether to show it is
:func:`cbdsl.running.progress.progress_wanted`'s decision, as for ``cbdsl run``.
"""

from __future__ import annotations

import sys
import time
from typing import IO, Any

__all__ = ["SweepProgress", "eta_text"]


def eta_text(seconds: float | None) -> str:
    """``"12 min 5 s left"``, ``"40 s left"``, or ``"…"`` before the first run ends."""
    if seconds is None:
        return "…"
    s = max(0, round(seconds))
    if s >= 3600:
        return f"{s // 3600} h {s % 3600 // 60} min left"
    if s >= 60:
        return f"{s // 60} min {s % 60} s left"
    return f"{s} s left"


class SweepProgress:
    """A bar over ``total`` runs, ``done`` of them (``successes`` successful) already complete."""

    def __init__(
        self, total: int, done: int = 0, successes: int = 0, *, stream: IO[str] | None = None
    ) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn
        from rich.progress import Progress as Bar

        self.total, self.done, self.successes = total, done, successes
        self._first = done
        self._began = time.perf_counter()
        self._bar = Bar(
            TextColumn("sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[ok]}"),
            TextColumn("{task.fields[eta]}"),
            console=Console(file=stream if stream is not None else sys.stdout),
            transient=True,
        )
        ok = f"{successes} of {done} succeeded" if done else ""
        self._task = self._bar.add_task("sweep", total=total, completed=done, ok=ok, eta="…")

    def __enter__(self) -> SweepProgress:
        self._bar.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._bar.stop()

    def remaining_s(self) -> float | None:
        """Wall seconds left at the rate so far (None before a run of this session ended)."""
        ran = self.done - self._first
        if ran <= 0:
            return None
        return (time.perf_counter() - self._began) / ran * (self.total - self.done)

    def add(self, row: dict[str, Any]) -> None:
        """One more run finished with ``row``."""
        self.done += 1
        self.successes += bool(row.get("success"))
        self._bar.update(
            self._task,
            completed=self.done,
            ok=f"{self.successes} of {self.done} succeeded",
            eta=eta_text(self.remaining_s()),
        )
