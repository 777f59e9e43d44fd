"""The run log: what the scheduler recorded, tick by tick, and the events between.

The scheduler adds one :class:`TickRecord` per control tick, an :class:`Event`
for each thing that happened (a step converged or failed, a retry, a timeout, a
contact, a grasp) and an :class:`Activation` for each time a step of the
sequence was active. Listeners (:class:`RunListener`: the streaming file
writers, a progress display) see each tick and event as it is added. Nothing
here prints; writers in :mod:`cbdsl.report.writers` turn a log into files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from cbdsl.sim.protocol import ObjectPose

__all__ = ["Activation", "Event", "MemberRecord", "RunListener", "RunLog", "TickRecord"]


@dataclass(frozen=True, slots=True)
class MemberRecord:
    """One controller's state in one tick."""

    label: str
    potential: float
    status: str
    improvement: float


@dataclass(frozen=True, slots=True)
class TickRecord:
    """One control tick: time [s], active step, measured q, the command sent, the members.

    ``ee`` is the end effector's true world position [m]; ``wall_s`` the wall
    time [s] the tick took (evaluation, command and the backend's advance, not
    any real-time pacing); ``objects`` the objects' true poses at ``time``.
    """

    time: float
    step: int
    q: np.ndarray
    command: np.ndarray
    scale: float
    members: tuple[MemberRecord, ...]
    ee: np.ndarray | None = None
    wall_s: float = 0.0
    objects: tuple[ObjectPose, ...] = ()


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened at ``time`` [s]: its ``kind`` (converged, retry, …) and detail."""

    time: float
    kind: str
    step: int | None = None
    detail: str | None = None
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(slots=True)
class Activation:
    """One activation of a top-level step, from ``start_s`` to ``end_s`` [s] (simulated).

    ``outcome`` is ``running`` while the step is active, then ``converged``,
    ``failed``, ``timeout`` (its own timeout, or the run's time limit) or
    ``interrupted``; ``retry`` is how many retries the ⇌ link into this step had
    used when it was activated (0 on a first try).
    """

    index: int
    label: str
    start_s: float
    retry: int = 0
    end_s: float | None = None
    outcome: str = "running"
    reason: str | None = None


class RunListener(Protocol):
    """Something that watches a run as it is recorded."""

    def on_tick(self, tick: TickRecord) -> None: ...

    def on_event(self, event: Event) -> None: ...


@dataclass
class RunLog:
    """Everything one run recorded, with the names of the control coordinates.

    ``signal`` is the number of the signal that interrupted the run (``None``
    when it was not interrupted by one); ``sim_time`` the simulated time [s]
    reached; ``max_lag_s`` how far a real-time run fell behind the wall clock
    [s]. ``wall_start`` and ``wall_end`` are ``time.perf_counter()`` readings at
    the first tick and after the last.
    """

    coordinates: tuple[str, ...]
    ticks: list[TickRecord] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    activations: list[Activation] = field(default_factory=list)
    outcome: str = "running"
    reason: str | None = None
    signal: int | None = None
    sim_time: float = 0.0
    wall_start: float | None = None
    wall_end: float | None = None
    max_lag_s: float | None = None
    listeners: list[RunListener] = field(default_factory=list, repr=False)

    def add_tick(self, tick: TickRecord) -> None:
        self.ticks.append(tick)
        for listener in self.listeners:
            listener.on_tick(tick)

    def add_event(self, event: Event) -> None:
        self.events.append(event)
        for listener in self.listeners:
            listener.on_event(event)

    def interrupt(self, signum: int | None, now: float) -> None:
        """Mark the run interrupted at simulated time ``now`` [s] (by signal ``signum``)."""
        import signal

        self.outcome, self.signal = "interrupted", signum
        name = signal.Signals(signum).name if signum is not None else "a keyboard interrupt"
        self.reason = f"interrupted by {name}"
        self.close_activation(now, "interrupted", None)

    def close_activation(self, now: float, outcome: str, reason: str | None) -> None:
        """End the open activation, if any, at ``now`` [s] with ``outcome``."""
        if self.activations and self.activations[-1].end_s is None:
            a = self.activations[-1]
            a.end_s, a.outcome, a.reason = now, outcome, reason

    def q_history(self) -> np.ndarray:
        """Measured configurations, one row per tick (ticks × coordinates)."""
        return np.array([t.q for t in self.ticks]).reshape(len(self.ticks), len(self.coordinates))

    def ee_history(self) -> np.ndarray:
        """End-effector world positions [m], one row per tick (NaN where not recorded)."""
        rows = [t.ee if t.ee is not None else np.full(3, np.nan) for t in self.ticks]
        return np.array(rows).reshape(len(rows), 3)

    def times(self) -> np.ndarray:
        return np.array([t.time for t in self.ticks])

    def wall_times(self) -> np.ndarray:
        """Each tick's wall time [s]."""
        return np.array([t.wall_s for t in self.ticks], dtype=float)

    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]
