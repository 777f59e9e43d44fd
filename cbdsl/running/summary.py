"""A run's summary: the ``summary.json`` a program reads (field by field in ``docs/run-files.md``).

:func:`summarize` builds a :class:`RunSummary` from a run's log, its bound
policy and settings; :func:`summary_lines` is what ``cbdsl run`` prints of it.
Every figure carries its unit in its name (``_s``, ``_m``).
"""

from __future__ import annotations

import signal as signals
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict

if TYPE_CHECKING:
    from collections.abc import Iterable

    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.errors import Diagnostic
    from cbdsl.report.log import RunLog
    from cbdsl.running.settings import RunSettings
    from cbdsl.world.world import World

__all__ = [
    "BaseSummary",
    "ContactSummary",
    "Contacts",
    "ObjectSummary",
    "Release",
    "RunSummary",
    "StepSummary",
    "TickStats",
    "summarize",
    "summary_lines",
]

#: The version of the summary's layout; it changes when a field changes meaning.
SUMMARY_VERSION = 1

Outcome = Literal["converged", "failed", "timeout", "interrupted"]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class TickStats(_Model):
    """The control ticks: how many, and their wall times [s]."""

    count: int
    wall_median_s: float | None
    wall_p99_s: float | None
    wall_max_s: float | None
    deadline_misses: int
    """Ticks whose wall time exceeded the control period."""
    max_lag_s: float | None = None
    """How far a ``--realtime`` run fell behind the wall clock at worst [s] (else null)."""


class StepSummary(_Model):
    """One activation of a top-level step of ``main``."""

    index: int
    label: str
    start_s: float
    end_s: float | None
    outcome: Literal["running", "converged", "failed", "timeout", "interrupted"]
    reason: str | None
    retry: int
    """Retries the ⇌ link into this step had used when it was activated (0: first try)."""


class ContactSummary(_Model):
    """Contacts begun during the run, and what they were with."""

    count: int
    obstacles: list[str]
    links: list[str] = []


class Contacts(_Model):
    base: ContactSummary
    arm: ContactSummary


class Release(_Model):
    """Where the gripper let an object go: its centre [m] in the last tick it was held."""

    time_s: float
    step: int | None
    position: list[float]


class ObjectSummary(_Model):
    """An object at the end of the run."""

    position: list[float]
    """Its centre [m], world frame."""
    held: bool
    grasps: int
    release: Release | None
    """The last release, if there was one."""
    final_from_release_m: float | None
    final_from_release_xy_m: float | None
    nearest_target: str | None = None
    """The world's hand target (point, line, box, sphere) nearest its final centre."""
    from_nearest_target_m: float | None = None
    """How far [m] its final centre is from that target."""


class BaseSummary(_Model):
    path_length_m: float
    final: list[float]
    """x [m], y [m], θ [rad]."""


class Violation(_Model):
    """The worst excess the run-time monitor of ◁ found (cbdsl.composition.monitor)."""

    time_s: float
    node: str
    dominant: str
    subordinate: str
    measure: Literal["residual", "potential"]
    excess: float
    """How much worse the subordinate made the dominant: [m] or [rad] for a residual,
    relative to max(1, |Φ|) for a potential."""
    tolerance: float


class SubjectTo(_Model):
    """The run-time monitor of ◁: how many violations above tolerance, and the worst."""

    violations: int
    worst: Violation | None


class RunSummary(_Model):
    """Everything ``summary.json`` holds about one run."""

    version: int = SUMMARY_VERSION
    label: str
    policy: str | None
    robot: str | None
    world: str | None
    backend: str
    seed: int
    max_time_s: float
    period_s: float
    realtime: bool
    outcome: Outcome
    reason: str | None
    signal: str | None
    sim_time_s: float
    wall_time_s: float
    startup_s: float
    ticks: TickStats
    steps: list[StepSummary]
    contacts: Contacts
    objects: dict[str, ObjectSummary]
    base: BaseSummary | None
    metrics: dict[str, dict[str, float]]
    events: dict[str, int]
    subject_to: SubjectTo
    notes: list[str]
    """What binding said that is not an error (e.g. a goal the composition cannot keep),
    as ``file:line:col: note: …``."""

    def to_json(self) -> dict[str, Any]:
        """The summary as ``summary.json``'s object."""
        return self.model_dump(mode="json")


def _rounded(values: Iterable[float], digits: int = 6) -> list[float]:
    return [round(float(v), digits) for v in values]


def _tick_stats(log: RunLog, period: float) -> TickStats:
    wall = log.wall_times()
    if not len(wall):
        return TickStats(
            count=0, wall_median_s=None, wall_p99_s=None, wall_max_s=None, deadline_misses=0
        )
    return TickStats(
        count=len(wall),
        wall_median_s=float(np.median(wall)),
        wall_p99_s=float(np.percentile(wall, 99)),
        wall_max_s=float(wall.max()),
        deadline_misses=int(np.sum(wall > period)),
        max_lag_s=log.max_lag_s,
    )


def _contacts(log: RunLog) -> Contacts:
    base = log.events_of("contact_begin")
    arm = log.events_of("arm_collision_begin")
    return Contacts(
        base=ContactSummary(
            count=len(base), obstacles=sorted({str(e.data.get("subject")) for e in base})
        ),
        arm=ContactSummary(
            count=len(arm),
            obstacles=sorted({str(e.data.get("subject")) for e in arm}),
            links=sorted({e.detail for e in arm if e.detail}),
        ),
    )


def _nearest_target(world: World | None, position: np.ndarray) -> tuple[str | None, float | None]:
    """The world's hand target nearest ``position`` [m] and the distance [m] to it."""
    from cbdsl.cspace.distance import goal_distance
    from cbdsl.world.targets import BoxTarget, LineTarget, PointTarget, SphereTarget

    if world is None:
        return None, None
    best: tuple[str | None, float | None] = (None, None)
    for name, target in world.targets.items():
        if isinstance(target, (PointTarget, LineTarget, BoxTarget, SphereTarget)):
            d = float(goal_distance(target, position)[0])
            if best[1] is None or d < best[1]:
                best = (name, d)
    return best


def _objects(log: RunLog, world: World | None = None) -> dict[str, ObjectSummary]:
    if not log.ticks:
        return {}
    out = {}
    for final in log.ticks[-1].objects:
        name = final.name
        releases = [e for e in log.events_of("release") if e.data.get("subject") == name]
        grasps = [e for e in log.events_of("grasp") if e.data.get("subject") == name]
        release = None
        if releases:
            e = releases[-1]
            held = [
                o.position
                for t in log.ticks
                if t.time < e.time
                for o in t.objects
                if o.name == name and o.held
            ]
            if held:
                release = Release(time_s=round(e.time, 6), step=e.step, position=_rounded(held[-1]))
        pos = np.asarray(final.position, dtype=float)
        off = None if release is None else pos - np.asarray(release.position)
        near, dist = _nearest_target(world, pos)
        out[name] = ObjectSummary(
            position=_rounded(pos),
            held=final.held,
            grasps=len(grasps),
            release=release,
            final_from_release_m=None if off is None else float(np.linalg.norm(off)),
            final_from_release_xy_m=None if off is None else float(np.linalg.norm(off[:2])),
            nearest_target=near,
            from_nearest_target_m=dist,
        )
    return out


def _base(bound: BoundPolicy | None, log: RunLog) -> BaseSummary | None:
    if bound is None or bound.actuation.base is None or not log.ticks:
        return None
    q = log.q_history()
    return BaseSummary(
        path_length_m=float(np.linalg.norm(np.diff(q[:, :2], axis=0), axis=1).sum()),
        final=_rounded(q[-1, :3], 4),
    )


def _event_counts(log: RunLog) -> dict[str, int]:
    kinds: dict[str, int] = {}
    for e in log.events:
        kinds[e.kind] = kinds.get(e.kind, 0) + 1
    return kinds


def summarize(
    log: RunLog,
    bound: BoundPolicy | None,
    settings: RunSettings,
    *,
    label: str = "main",
    policy: str | None = None,
    startup_s: float = 0.0,
    wall_time_s: float = 0.0,
) -> RunSummary:
    """The summary of one run (``bound`` is ``None`` for a run interrupted before it bound)."""
    from cbdsl.running.metrics import hand_errors

    outcome = log.outcome if log.outcome != "running" else "interrupted"
    return RunSummary(
        label=label,
        policy=policy,
        robot=bound.robot if bound is not None else None,
        world=bound.world if bound is not None else None,
        backend=settings.backend,
        seed=settings.seed,
        max_time_s=settings.max_time,
        period_s=settings.period,
        realtime=settings.realtime,
        outcome=outcome,
        reason=log.reason,
        signal=signals.Signals(log.signal).name if log.signal is not None else None,
        sim_time_s=round(log.sim_time, 6),
        wall_time_s=wall_time_s,
        startup_s=startup_s,
        ticks=_tick_stats(log, settings.period),
        steps=[
            StepSummary(
                index=a.index,
                label=a.label,
                start_s=round(a.start_s, 6),
                end_s=None if a.end_s is None else round(a.end_s, 6),
                outcome=a.outcome,
                reason=a.reason,
                retry=a.retry,
            )
            for a in log.activations
        ],
        contacts=_contacts(log),
        objects=_objects(log, bound.world_model if bound is not None else None),
        base=_base(bound, log),
        metrics=hand_errors(bound, log) if bound is not None else {},
        events=_event_counts(log),
        subject_to=_subject_to(log),
        notes=[_note(d) for d in bound.notes] if bound is not None else [],
    )


def _subject_to(log: RunLog) -> SubjectTo:
    from cbdsl.report.writers import subject_to_summary

    found = subject_to_summary(log)
    w = found["worst"]
    fields = ("node", "dominant", "subordinate", "measure", "excess", "tolerance")
    worst = (
        None if w is None else Violation(time_s=round(w["time_s"], 6), **{k: w[k] for k in fields})
    )
    return SubjectTo(violations=found["violations"], worst=worst)


def _note(d: Diagnostic) -> str:
    where = f"{d.span.file}:{d.span.line}:{d.span.column}: " if d.span is not None else ""
    return f"{where}{d.severity.value}: {d.message}"


def _fmt(value: Any) -> str:
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _xyz(values: list[float]) -> str:
    return ", ".join(f"{v:.3f}" for v in values)


def summary_lines(s: RunSummary) -> list[str]:
    """A run's summary as the lines ``cbdsl run`` prints."""
    t = s.ticks
    lines = [
        f"{s.label}: {s.outcome} after {s.sim_time_s:.2f} s ({t.count} ticks, "
        f"{s.wall_time_s:.1f} s wall, startup {s.startup_s:.1f} s)"
    ]
    if s.reason:
        lines.append(f"  reason: {s.reason}")
    for step in s.steps:
        end = f"{step.end_s:7.2f}" if step.end_s is not None else "      …"
        retry = f", retry {step.retry}" if step.retry else ""
        lines.append(
            f"  step {step.index + 1} {step.start_s:7.2f}–{end} s  {step.outcome}{retry}: "
            f"{step.label}"
        )
    for note in s.notes:
        lines.append(f"  {note}")
    w = s.subject_to.worst
    if s.subject_to.violations and w is not None:
        lines.append(
            f"  ◁ violations: {s.subject_to.violations}, worst {w.excess:.3g} ({w.measure}) "
            f"at {w.time_s:.2f} s: {w.subordinate} against {w.dominant}"
        )
    median, p99, most = t.wall_median_s, t.wall_p99_s, t.wall_max_s  # None only without ticks
    if t.count and median is not None and p99 is not None and most is not None:
        lines.append(
            f"  tick wall time: median {median * 1e3:.1f} ms, p99 "
            f"{p99 * 1e3:.1f} ms, max {most * 1e3:.1f} ms; "
            f"{t.deadline_misses} over the {s.period_s:g} s period"
        )
    for where, c in (("base", s.contacts.base), ("arm", s.contacts.arm)):
        if c.count:
            lines.append(f"  {where} contacts: {c.count} ({', '.join(c.obstacles)})")
    for name, o in s.objects.items():
        line = (
            f"  object {name}: ended at ({_xyz(o.position)}) m, {'held' if o.held else 'not held'}"
        )
        r = o.release
        if r is not None and o.final_from_release_xy_m is not None:
            drop = r.position[2] - o.position[2]
            line += (
                f"; released at {r.time_s:.2f} s at ({_xyz(r.position)}) m: "
                f"{o.final_from_release_xy_m:.3f} m from there horizontally, {drop:.3f} m lower"
            )
        if o.nearest_target is not None and o.from_nearest_target_m is not None:
            line += f"; {o.from_nearest_target_m:.3f} m from target {o.nearest_target!r}"
        lines.append(line)
    if s.base is not None:
        lines.append(f"  base_path_length_m: {s.base.path_length_m:.4g}")
        lines.append(f"  base_final: {s.base.final}")
    for label, metrics in s.metrics.items():
        for key, value in metrics.items():
            lines.append(f"  {label}: {key}: {_fmt(value)}")
    return lines
