"""Benchmark suite ``composition``: one scheduler tick of Experiment 1, and the backend's share.

The tick is Experiment 1's composition ``M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁
H^<Manip>φ(line)`` on the thesis robot, evaluated (every controller, every
restriction, the uniform saturation and the base command) at the states of a
real run, with field re-relaxation excluded (the fields are mapped before
timing starts). The backend's share is one control period of the pymunk
backend against that tick.

``composition.tick.experiment1_with_fields``: the same ticks in the run's
order on a freshly bound policy, field work included — the re-maps as the base
moves (relaxed until complete) and the refinement of the ticks after them (16
sweeps a tick on the arm), on the ticks that read the arm's field: H defers
both while the hand is within its goal's zone (``docs/fields.md``) — as median,
p95 and maximum (informational: they say what a controller's tick costs on the
ticks the median leaves out). ``cbdsl bench --only realtime`` clocks whole runs.
"""

from __future__ import annotations

import time

import numpy as np

from cbdsl.bench.record import BenchRecord, percentile

__all__ = ["run"]


def _bind():  # -> (bound policy, pymunk backend, scheduler) of Experiment 1
    from cbdsl.binding.binder import bind_file
    from cbdsl.paths import data_dir
    from cbdsl.scheduler import Scheduler, SchedulerSettings
    from cbdsl.sim import PymunkBackend
    from cbdsl.sim.adapter import spec_from

    bound = bind_file(data_dir("policies") / "experiment1.cb")
    backend = PymunkBackend(spec_from(bound.robot_model, bound.world_model))
    return bound, backend, Scheduler(bound, backend, SchedulerSettings(max_time=6.0))


def _setup():
    bound, backend, sched = _bind()
    return bound, backend, sched, sched.run(seed=0)


def _tick(bound, sched, state, q):  # -> seconds of one tick at q
    from cbdsl.composition.tree import evaluate_tree
    from cbdsl.controllers.controller import Observation

    settings = sched.settings
    t0 = time.perf_counter()
    result = evaluate_tree(
        bound.steps[0].tree,
        Observation(q=q, time=0.0),
        bound.mode,
        dt=settings.period,
        tolerance=settings.tolerance,
        limits=bound.limits,
        sideslip=bound.actuation.sideslip,
    )
    sched.command_for(result, state)
    return time.perf_counter() - t0, result


def _with_fields(states: list[np.ndarray], state) -> list[float]:
    """Tick times over ``states`` in order on a fresh binding: re-maps and refines included."""
    bound, _backend, sched = _bind()
    for c in bound.steps[0].controllers:  # activation maps the fields (not timed)
        inner = getattr(c, "inner", c)
        if hasattr(inner, "refresh"):
            inner.refresh(states[0])
    return [_tick(bound, sched, state, q)[0] for q in states]


def run(quick: bool) -> list[BenchRecord]:
    bound, backend, sched, log = _setup()
    states = [t.q for t in log.ticks][20 :: 2 if quick else 1]
    for c in bound.steps[0].controllers:  # map every field at the first state: no re-relaxation
        inner = getattr(c, "inner", c)
        if hasattr(inner, "refresh"):
            inner.lazy = False  # map now, even where the exact residual governs
            inner.refresh(states[0])
            inner.field.relax(warm=True)  # converged, so that no tick refines it
            inner.remap = False
    settings = sched.settings
    state = backend.reset(0)
    ticks = []
    for q in states * (1 if quick else 3):
        dt, result = _tick(bound, sched, state, q)
        ticks.append(dt)
    in_order = _with_fields([t.q for t in log.ticks], state)
    periods = []
    cmd = sched.command_for(result, state)[0]
    for _ in range(50 if quick else 200):
        backend.apply(cmd)
        t0 = time.perf_counter()
        backend.advance(settings.period)
        periods.append(time.perf_counter() - t0)
    tick_med = float(np.median(ticks))
    return [
        BenchRecord.compare(
            "composition.tick.experiment1.median", tick_med * 1e6, "us", target=250
        ),
        BenchRecord.compare(
            "composition.tick.experiment1.p95", percentile(ticks, 95) * 1e6, "us", target=500
        ),
        BenchRecord.compare(
            "composition.backend_share_of_tick",
            float(np.median(periods)) / (float(np.median(periods)) + tick_med),
            "fraction",
            target=0.2,
        ),
        BenchRecord.compare(
            "composition.pymunk_period_50ms", float(np.median(periods)) * 1e6, "us"
        ),
        *(
            BenchRecord.compare(
                f"composition.tick.experiment1_with_fields.{name}", value * 1e6, "us"
            )
            for name, value in (
                ("median", float(np.median(in_order))),
                ("p95", percentile(in_order, 95)),
                ("max", max(in_order)),
            )
        ),
    ]
