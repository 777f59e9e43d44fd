"""A run's progress on a terminal: simulated time against the limit, the step, real-time factor.

:class:`Progress` is a :class:`~cbdsl.report.log.RunListener` drawing one
transient line with ``rich`` (it disappears when the run ends), refreshed a
few times a second. :func:`progress_wanted` decides whether to show it: only
when the stream is a terminal and the output is not JSON.
"""

from __future__ import annotations

import sys
import time
from typing import IO, TYPE_CHECKING

if TYPE_CHECKING:
    from cbdsl.report.log import Event, TickRecord

__all__ = ["Progress", "progress_wanted"]


def progress_wanted(stream: IO[str] | None = None, *, json: bool = False) -> bool:
    """Whether to show progress on ``stream`` (stdout by default): a TTY, and not ``--json``."""
    stream = stream if stream is not None else sys.stdout
    isatty = getattr(stream, "isatty", None)
    return not json and bool(isatty and isatty())


class Progress:
    """A progress bar over simulated time for the run called ``label``, up to ``max_time`` [s].

    ``steps`` are the labels of the policy's top-level steps (shown as the
    active one changes). Use it as a context manager around the run.
    """

    def __init__(
        self,
        label: str,
        max_time: float,
        steps: list[str],
        *,
        stream: IO[str] | None = None,
        refresh_s: float = 0.25,
    ) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, TextColumn
        from rich.progress import Progress as Bar

        self.max_time, self.steps, self.refresh_s = max_time, steps, refresh_s
        self._bar = Bar(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[sim]}"),
            TextColumn("{task.fields[rtf]}"),
            TextColumn("{task.fields[step]}"),
            console=Console(file=stream if stream is not None else sys.stdout),
            transient=True,
            auto_refresh=False,
        )
        self._task = self._bar.add_task(label, total=max_time, sim="", rtf="", step="")
        self._wall0: float | None = None
        self._shown = -float("inf")

    def __enter__(self) -> Progress:
        self._bar.start()
        return self

    def __exit__(self, *exc) -> None:
        self._bar.stop()

    def on_tick(self, tick: TickRecord) -> None:
        now = time.perf_counter()
        if self._wall0 is None:
            self._wall0 = now
        if now - self._shown < self.refresh_s:
            return
        self._shown = now
        wall = max(now - self._wall0, 1e-9)
        step = self.steps[tick.step] if tick.step < len(self.steps) else ""
        self._bar.update(
            self._task,
            completed=min(tick.time, self.max_time),
            sim=f"{tick.time:7.1f}/{self.max_time:g} s",
            rtf=f"×{tick.time / wall:4.1f} real time",
            step=f"step {tick.step + 1}: {step}",
        )
        self._bar.refresh()

    def on_event(self, event: Event) -> None:
        return None
