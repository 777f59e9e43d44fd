"""Benchmark suite ``realtime``: the experiments end to end, field work included.

Each case binds a shipped policy, runs it on the pymunk backend at 20 Hz (seed
0) and clocks every control period: from one ``advance`` returning to the next
(composition, field work, activations, logging and the backend's 50 ms of
physics; at a step transition the scheduler evaluates twice before it advances,
and both fall into that period). Start-up — binding, which loads
the lookup tables and maps the base — is timed apart and left out of the
real-time factor, ``simulated s / wall s``. A warm-up run of the same case
first loads every compiled kernel from numba's cache.

* ``realtime.<case>.factor``: the real-time factor of the whole run, and
  ``…wall_per_simulated``, its inverse (target 1/30 on the thesis robot, ½ on
  Tiago);
* ``…tick_p50`` / ``tick_p99`` / ``tick_max`` [ms]: the ticks' wall times
  (p99 target 10 ms, max target 50 ms, the control period);
* ``…cpu_factor``: simulated s per CPU s of the process (all threads) over the
  ticks, and ``…tick_cpu_p99`` / ``…tick_cpu_max`` [ms], the ticks' CPU times:
  a busy machine inflates them less than the wall clock (waiting for a core is
  not CPU time; numba's threads spinning at a barrier is);
* ``…startup`` [s]; ``…simulated`` [s] and the behaviour figures the run
  must keep (``docs/experiments.md``): hand error after reaching [mm], share of
  ticks within tolerance, retries and arm contacts;
* ``…factor_vs_eager``: the real-time factor over the first simulated
  seconds against the *same slice* run in the same process with eager
  re-mapping (every stale mask re-mapped at once, nothing skipped, every field
  refined to its own tolerance: :func:`eager`), the behaviour before deferred and
  skipped re-maps and H's own refining tolerance; the ratio
  is the speed-up; the tick p99 and maximum carry the same slice's as their
  reference.

Cases: Experiment 1 and Experiment 2 on the thesis robot; in the full run also
Experiment 1 on Tiago (7 joints, a 10⁷-cell arm grid) and the Panda's kitchen
pick-and-place (``policies/kitchen.cb``, target: real time).
"""

from __future__ import annotations

import itertools
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

from cbdsl.bench.record import BenchRecord, percentile

__all__ = ["Timing", "eager", "harmonic_controllers", "run", "timed_run"]

#: Real-time factor the experiments must reach (simulated s per wall s).
FACTOR_TARGET = 30.0
#: Tick wall-time targets [ms]: the 99th percentile, and every tick within the period.
P99_TARGET_MS = 10.0
MAX_TARGET_MS = 50.0
#: Tiago's real-time factor target (its arm grid has ten times the thesis arm's cells).
TIAGO_FACTOR_TARGET = 2.0
#: The Panda's kitchen pick-and-place must run at least at real time.
KITCHEN_FACTOR_TARGET = 1.0


@dataclass
class Timing:
    """One clocked run: its log, wall times and start-up."""

    bound: object
    log: object
    startup_s: float
    wall_s: float
    ticks_s: list[float] = field(repr=False)
    #: each tick's CPU time, all threads of the process [s]
    ticks_cpu_s: list[float] = field(repr=False, default_factory=list)

    @property
    def simulated_s(self) -> float:
        return self.log.ticks[-1].time if self.log.ticks else 0.0

    @property
    def factor(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s > 0 else float("inf")


class _Clocked:
    """A backend that notes the wall clock whenever it is reset or advanced."""

    def __init__(self, backend) -> None:
        self._backend = backend
        self.stamps: list[float] = []
        #: the process's CPU time (all threads) at the same moments [s]
        self.cpu_stamps: list[float] = []

    def __getattr__(self, name: str):
        return getattr(self._backend, name)

    def reset(self, seed: int | None = None):
        state = self._backend.reset(seed)
        self.stamps.append(time.perf_counter())
        self.cpu_stamps.append(time.process_time())
        return state

    def advance(self, duration: float):
        state = self._backend.advance(duration)
        self.stamps.append(time.perf_counter())
        self.cpu_stamps.append(time.process_time())
        return state


def harmonic_controllers(bound) -> list:
    """Every H controller of a bound policy (unwrapped from ``hold=…``)."""
    from cbdsl.controllers.harmonic import HarmonicController

    out = []
    for step in bound.steps:
        for c in step.controllers:
            inner = getattr(c, "inner", c)
            if isinstance(inner, HarmonicController) and inner not in out:
                out.append(inner)
    return out


def eager(bound) -> None:
    """The reference setting: re-map whenever the masks go stale, recompute everything,
    map at once (not in pieces), refine every field to its own tolerance."""
    for h in harmonic_controllers(bound):
        h.lazy = False
        h.skip_unchanged = False
        h.refine_tol = 0.0
        h.piecewise = False


def _bind(policy: str, robot: str | None):
    from cbdsl.binding.binder import bind
    from cbdsl.paths import data_dir
    from cbdsl.running.loading import replace_header
    from cbdsl.syntax import parse_policy

    path = data_dir("policies") / policy
    text = Path(path).read_text(encoding="utf-8")
    parsed = parse_policy(text, file=str(path))
    if robot is not None:
        parsed = parse_policy(replace_header(text, parsed, robot=robot), file=str(path))
    return bind(parsed)


def timed_run(
    policy: str,
    max_time: float,
    *,
    robot: str | None = None,
    reference: bool = False,
    seed: int = 0,
) -> Timing:
    """Bind ``policy`` (a file in ``policies/``), run it up to ``max_time`` [s], clock it."""
    from cbdsl.scheduler import Scheduler, SchedulerSettings
    from cbdsl.sim import PymunkBackend
    from cbdsl.sim.adapter import spec_from

    t0 = time.perf_counter()
    bound = _bind(policy, robot)
    if reference:
        eager(bound)
    backend = _Clocked(PymunkBackend(spec_from(bound.robot_model, bound.world_model, seed=seed)))
    sched = Scheduler(bound, backend, SchedulerSettings(max_time=max_time))
    t1 = time.perf_counter()
    log = sched.run(seed=seed)
    t2 = time.perf_counter()
    stamps = backend.stamps
    ticks = [b - a for a, b in itertools.pairwise(stamps)]
    cpu = [b - a for a, b in itertools.pairwise(backend.cpu_stamps)]
    return Timing(
        bound=bound, log=log, startup_s=t1 - t0, wall_s=t2 - t1, ticks_s=ticks, ticks_cpu_s=cpu
    )


def _goal_of(label: str) -> str:
    """``"H^<Manip>φ(line)"`` → ``"line"``: the controller's goal, as a record name's part."""
    inner = label[label.find("(") + 1 : label.rfind(")")] if "(" in label else label
    return "".join(c if c.isalnum() or c == "_" else "_" for c in inner) or "arm"


def _behaviour(name: str, timing: Timing) -> list[BenchRecord]:
    """The figures the run must keep: hand errors, share within tolerance, retries, contacts."""
    from cbdsl.running.settings import RunSettings
    from cbdsl.running.summary import summarize

    s = summarize(timing.log, timing.bound, RunSettings())
    out = [BenchRecord.compare(f"{name}.simulated", timing.simulated_s, "s")]
    for label, figures in s.metrics.items():
        goal = _goal_of(label)
        if "hand_error_max_after_reaching_m" in figures:
            value = figures["hand_error_max_after_reaching_m"] * 1e3
            out.append(BenchRecord.compare(f"{name}.{goal}.hand_error_max", value, "mm"))
        if "share_within_tolerance_after_reaching" in figures:
            value = figures["share_within_tolerance_after_reaching"]
            out.append(BenchRecord.compare(f"{name}.{goal}.within_tolerance", value, "of ticks"))
    retries = float(s.events.get("retry", 0))
    out.append(BenchRecord.compare(f"{name}.retries", retries, "retries"))
    arm = float(s.contacts.arm.count)
    out.append(BenchRecord.compare(f"{name}.arm_contacts", arm, "events"))
    out.append(BenchRecord.compare(f"{name}.converged", float(s.outcome == "converged"), "bool"))
    return out


def _slice_factor(timing: Timing, seconds: float) -> float:
    """The real-time factor over the run's first ``seconds`` simulated [s]."""
    n = max(1, min(len(timing.ticks_s), round(seconds / 0.05)))
    return n * 0.05 / sum(timing.ticks_s[:n])


def _case(name: str, policy: str, max_time: float, ref_time: float, robot=None):
    timed_run(policy, max_time, robot=robot)  # warm-up: every compiled kernel loads from cache
    reference = timed_run(policy, ref_time, robot=robot, reference=True)
    timing = timed_run(policy, max_time, robot=robot)
    cpu = sum(timing.ticks_cpu_s)
    ms = [t * 1e3 for t in timing.ticks_s]
    cpu_ms = [t * 1e3 for t in timing.ticks_cpu_s]
    ref_ms = [t * 1e3 for t in reference.ticks_s]
    label = f"eager re-maps, first {reference.simulated_s:g} simulated s"
    return [
        BenchRecord.compare(f"{name}.factor", timing.factor, "sim s per s"),
        BenchRecord.compare(f"{name}.wall_per_simulated", 1.0 / timing.factor, "s per sim s"),
        BenchRecord.compare(
            f"{name}.factor_vs_eager",
            _slice_factor(timing, reference.simulated_s),
            "sim s per s",
            reference=label,
            reference_value=reference.factor,
        ),
        BenchRecord.compare(
            f"{name}.cpu_factor", timing.simulated_s / max(cpu, 1e-9), "sim s per s"
        ),
        BenchRecord.compare(f"{name}.wall", timing.wall_s, "s"),
        BenchRecord.compare(f"{name}.startup", timing.startup_s, "s"),
        BenchRecord.compare(f"{name}.tick_p50", statistics.median(ms), "ms"),
        BenchRecord.compare(
            f"{name}.tick_p99",
            percentile(ms, 99),
            "ms",
            reference=label,
            reference_value=percentile(ref_ms, 99),
        ),
        BenchRecord.compare(
            f"{name}.tick_max", max(ms), "ms", reference=label, reference_value=max(ref_ms)
        ),
        BenchRecord.compare(f"{name}.tick_cpu_p99", percentile(cpu_ms, 99), "ms"),
        BenchRecord.compare(f"{name}.tick_cpu_max", max(cpu_ms), "ms"),
        *_behaviour(name, timing),
    ]


def _targets(
    records: list[BenchRecord], thesis: bool, factor: float = TIAGO_FACTOR_TARGET
) -> list[BenchRecord]:
    """The records with their targets (the thesis robot's tick targets, every case's factor).

    ``factor`` is the real-time factor a case on another robot must reach.
    """
    out = []
    for r in records:
        target = None
        if r.name.endswith(".wall_per_simulated"):
            target = 1.0 / (FACTOR_TARGET if thesis else factor)
        elif thesis and r.name.endswith(".tick_p99"):
            target = P99_TARGET_MS
        elif thesis and r.name.endswith(".tick_max"):
            target = MAX_TARGET_MS
        out.append(r if target is None else r.model_copy(update={"target": target}))
    return out


def run(quick: bool) -> list[BenchRecord]:
    """Experiments 1 and 2 (and, in the full run, Experiment 1 on Tiago and the Panda's
    kitchen), clocked."""
    ref = 10.0 if quick else 30.0
    records = _targets(_case("realtime.experiment1", "experiment1.cb", 40.0, ref), True)
    records += _targets(_case("realtime.experiment2", "experiment2.cb", 400.0, ref), True)
    if not quick:
        records += _targets(
            _case("realtime.experiment1_tiago", "experiment1.cb", 40.0, 5.0, robot="tiago"),
            False,
        )
        records += _targets(
            _case("realtime.kitchen_panda", "kitchen.cb", 120.0, 10.0), False, KITCHEN_FACTOR_TARGET
        )
    return records
