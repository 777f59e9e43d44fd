"""The run log: what the scheduler recorded, tick by tick, and the events between.

The scheduler appends one :class:`TickRecord` per control tick and an
:class:`Event` for each thing that happened (a step converged or failed, a
retry, a timeout, a contact, a grasp). Nothing here prints; writers in
:mod:`cbdsl.report.writers` turn a log into files.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Event", "MemberRecord", "RunLog", "TickRecord"]


@dataclass(frozen=True, slots=True)
class MemberRecord:
    """One controller's state in one tick."""

    label: str
    potential: float
    status: str
    improvement: float


@dataclass(frozen=True, slots=True)
class TickRecord:
    """One control tick: time [s], active step, measured q, the command sent, the members."""

    time: float
    step: int
    q: np.ndarray
    command: np.ndarray
    scale: float
    members: tuple[MemberRecord, ...]
    ee: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class Event:
    """Something that happened at ``time`` [s]: its ``kind`` (converged, retry, …) and detail."""

    time: float
    kind: str
    step: int | None = None
    detail: str | None = None
    data: dict[str, Any] = field(default_factory=dict)


@dataclass
class RunLog:
    """Everything one run recorded, with the names of the control coordinates."""

    coordinates: tuple[str, ...]
    ticks: list[TickRecord] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    outcome: str = "running"
    reason: str | None = None

    def q_history(self) -> np.ndarray:
        """Measured configurations, one row per tick (ticks × coordinates)."""
        return np.array([t.q for t in self.ticks]).reshape(len(self.ticks), len(self.coordinates))

    def ee_history(self) -> np.ndarray:
        """End-effector world positions [m], one row per tick (NaN where not recorded)."""
        rows = [t.ee if t.ee is not None else np.full(3, np.nan) for t in self.ticks]
        return np.array(rows).reshape(len(rows), 3)

    def times(self) -> np.ndarray:
        return np.array([t.time for t in self.ticks])

    def events_of(self, kind: str) -> list[Event]:
        return [e for e in self.events if e.kind == kind]
