"""Running a policy: :func:`run` → :class:`Run` (summary, trajectory, events, log, plot).

::

    import cbdsl

    result = cbdsl.run("policies/experiment1.cb", backend="kinematic", max_time=5)
    result.summary.outcome              # 'converged', 'failed', 'timeout' or 'interrupted'
    result.trajectory["x"]              # NumPy arrays by column, as in trajectory.csv
    result.plot("out/e1.png")

With ``out=FOLDER`` the run streams ``trajectory.csv`` and ``events.jsonl``
into the folder as it goes and writes ``summary.json`` at its end (all in
``docs/run-files.md``). A ``KeyboardInterrupt`` during the run ends it between
ticks: the result (and its files) is marked ``interrupted``.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cbdsl.errors import UsageError
from cbdsl.running.settings import RunSettings

if TYPE_CHECKING:
    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.report.log import Event, RunListener, RunLog
    from cbdsl.running.loading import LoadedPolicy
    from cbdsl.running.summary import RunSummary

__all__ = ["Run", "run", "run_bound", "trajectory_columns"]


def trajectory_columns(log: RunLog) -> dict[str, np.ndarray]:
    """The log's ticks as NumPy arrays by column, named as ``trajectory.csv``'s columns.

    Coordinates and commands are ``float``; ``step`` is ``int``; ``obj_NAME_held``
    is ``bool``; a controller's ``potential[LABEL]`` is NaN where it was not active.
    """
    n, coords = len(log.ticks), log.coordinates
    cols: dict[str, np.ndarray] = {
        "time": log.times().astype(float).reshape(n),
        "step": np.array([t.step for t in log.ticks], dtype=int).reshape(n),
    }
    q = log.q_history()
    u = np.array([t.command for t in log.ticks], dtype=float).reshape(n, len(coords))
    for j, name in enumerate(coords):
        cols[name] = q[:, j]
    for j, name in enumerate(coords):
        cols[f"cmd_{name}"] = u[:, j]
    cols["scale"] = np.array([t.scale for t in log.ticks], dtype=float).reshape(n)
    ee = log.ee_history()
    for j, axis in enumerate("xyz"):
        cols[f"ee_{axis}"] = ee[:, j]
    cols["wall_s"] = log.wall_times().reshape(n)
    for k, first in enumerate(log.ticks[0].objects if n else ()):
        poses = [t.objects[k] for t in log.ticks]
        xyz = np.array([p.position for p in poses], dtype=float).reshape(n, 3)
        for j, axis in enumerate("xyz"):
            cols[f"obj_{first.name}_{axis}"] = xyz[:, j]
        cols[f"obj_{first.name}_held"] = np.array([p.held for p in poses], dtype=bool)
    labels: list[str] = []
    for t in log.ticks:
        labels += [m.label for m in t.members if m.label not in labels]
    for label in labels:
        cols[f"potential[{label}]"] = np.array(
            [next((m.potential for m in t.members if m.label == label), np.nan) for t in log.ticks],
            dtype=float,
        )
    return cols


@dataclass(frozen=True)
class Run:
    """One finished run: its summary, its log, and what it was run with.

    ``files`` are the paths written when the run had an output folder.
    """

    summary: RunSummary
    log: RunLog
    bound: BoundPolicy | None
    settings: RunSettings
    files: tuple[Path, ...] = ()

    @property
    def label(self) -> str:
        return self.summary.label

    @property
    def outcome(self) -> str:
        """``converged``, ``failed``, ``timeout`` or ``interrupted``."""
        return self.summary.outcome

    @property
    def events(self) -> list[Event]:
        return self.log.events

    @cached_property
    def trajectory(self) -> dict[str, np.ndarray]:
        """The trajectory by column (:func:`trajectory_columns`)."""
        return trajectory_columns(self.log)

    def plot(
        self, path: str | Path, *, others: Iterable[Run] = (), title: str | None = None
    ) -> Path:
        """A figure of this run (and ``others``, in the same world) written to ``path``.

        ``path`` may be an existing folder (the figure is then ``plot.png`` in
        it); the file is written atomically. Returns its path.
        """
        from cbdsl.report.plots import plot_runs
        from cbdsl.report.writers import atomic_path
        from cbdsl.running.destinations import plot_destination

        if self.bound is None:
            raise UsageError("this run was interrupted before its policy was bound: no figure")
        path = plot_destination(path, flag="plot")
        robot = self.bound.robot_model
        logs = {r.label: r.log for r in (self, *others)}
        with atomic_path(path) as tmp:
            plot_runs(
                self.bound.world_model,
                logs,
                tmp,
                base_height=robot.base.height if robot.base else 0.0,
                footprint_radius=robot.base.swing_radius if robot.base else None,
                title=f"{title or self.label} in {self.bound.world}",
            )
        return path


def _labels(bound: BoundPolicy) -> list[str]:
    labels: list[str] = []
    for step in bound.steps:
        labels += [c.label for c in step.controllers if c.label not in labels]
    return labels


def run_bound(
    bound: BoundPolicy,
    settings: RunSettings,
    *,
    label: str = "main",
    policy: str | None = None,
    out: Path | None = None,
    listeners: Iterable[RunListener] = (),
    load_s: float = 0.0,
) -> Run:
    """Run a bound policy with ``settings``; stream into the (claimed) folder ``out``."""
    from cbdsl.report.log import RunLog
    from cbdsl.report.writers import SUMMARY, RunFiles, write_json
    from cbdsl.running.interrupt import SignalWatch, deferred, raise_seen
    from cbdsl.running.summary import summarize
    from cbdsl.scheduler import Scheduler, SchedulerSettings
    from cbdsl.sim import KinematicBackend, PymunkBackend
    from cbdsl.sim.adapter import spec_from

    began = time.perf_counter()
    log = RunLog(coordinates=bound.actuation.coordinates, listeners=[*listeners, SignalWatch()])
    files: RunFiles | None = None
    try:
        if out is not None:
            objects = list(bound.world_model.objects)
            files = RunFiles(out, log.coordinates, _labels(bound), objects)
            log.listeners.insert(0, files)
        spec = spec_from(
            bound.robot_model, bound.world_model, seed=settings.seed, perturbations=settings.faults
        )
        backend = (PymunkBackend if settings.backend == "pymunk" else KinematicBackend)(spec)
        scheduler_settings = SchedulerSettings(
            max_time=settings.max_time, period=settings.period, realtime=settings.realtime
        )
        raise_seen()  # a signal noted while a kernel compiled during binding ends it here
        Scheduler(bound, backend, scheduler_settings).run(seed=settings.seed, log=log)
    except KeyboardInterrupt as exc:
        if log.outcome != "interrupted":
            log.interrupt(getattr(exc, "signum", None), log.sim_time)
    with deferred():
        end = time.perf_counter()
        if log.wall_end is None:
            log.wall_end = end
        summary = summarize(
            log,
            bound,
            settings,
            label=label,
            policy=policy,
            startup_s=load_s + ((log.wall_start or end) - began),
            wall_time_s=load_s + (end - began),
        )
        paths: tuple[Path, ...] = ()
        if files is not None:
            files.close()
            paths = (*files.paths, write_json(summary.to_json(), files.folder / SUMMARY))
    return Run(summary, log, bound, settings, paths)


def run(
    policy: str | Path | LoadedPolicy | BoundPolicy,
    robot: str | None = None,
    world: str | None = None,
    backend: str = "pymunk",
    seed: int = 0,
    max_time: float = 60.0,
    period: float = 0.05,
    faults: Any = None,
    *,
    mode: str | None = None,
    realtime: bool = False,
    label: str = "main",
    out: str | Path | None = None,
    force: bool = False,
    listeners: Iterable[RunListener] = (),
) -> Run:
    """Run a policy on a simulator; every problem is a :class:`~cbdsl.errors.CbdslError`.

    ``policy`` is a policy file or its text (loaded by :func:`cbdsl.load_policy`
    with ``robot``, ``world`` and ``mode``), or an already loaded or bound
    policy. ``backend`` is ``pymunk`` or ``kinematic``; ``seed`` (≥ 0) seeds the
    sensor noise; ``max_time`` (0–86400 s) and ``period`` (0.001–1 s) are
    simulated seconds; ``faults`` is a ``PerturbationSpec``; ``realtime`` paces
    the ticks to the wall clock. ``out`` is a folder the run owns (it must be
    new or empty unless ``force``, see ``docs/run-files.md``); ``listeners``
    see every tick and event as it is recorded.
    """
    from cbdsl.binding.bound import BoundPolicy
    from cbdsl.running.destinations import claim_out_dir
    from cbdsl.running.loading import LoadedPolicy, load_policy

    settings = RunSettings(
        backend=backend,
        seed=seed,
        max_time=max_time,
        period=period,
        faults=faults,
        realtime=realtime,
    )
    folder = claim_out_dir(out, force=force, flag="out") if out is not None else None
    loaded: LoadedPolicy | None = None
    if isinstance(policy, LoadedPolicy | BoundPolicy):
        if robot is not None or world is not None or mode is not None:
            raise UsageError("robot, world and mode apply when a policy is loaded, not after")
        loaded = policy if isinstance(policy, LoadedPolicy) else None
        bound = policy.bound if isinstance(policy, LoadedPolicy) else policy
    else:
        loaded = load_policy(policy, robot=robot, world=world, mode=mode)
        bound = loaded.bound
    return run_bound(
        bound,
        settings,
        label=label,
        policy=loaded.file if loaded is not None else None,
        out=folder,
        listeners=listeners,
        load_s=loaded.load_s if loaded is not None else 0.0,
    )
