"""Benchmark suite ``monitor``: what checking ◁ costs a tick.

On the states of a real Experiment 1 run (thesis robot, fields mapped before
timing, as in the ``composition`` suite): the run-time monitor
(:func:`cbdsl.composition.monitor.check_subject_to`) per tick, against the tick
it checks (:func:`cbdsl.composition.tree.evaluate_tree`, the exact acceptance of
every restricted step included), in the same run.
"""

from __future__ import annotations

import time

import numpy as np

from cbdsl.bench.record import BenchRecord

__all__ = ["run"]


def run(quick: bool) -> list[BenchRecord]:
    from cbdsl.bench.composition import _setup
    from cbdsl.composition.monitor import check_subject_to
    from cbdsl.composition.tree import evaluate_tree
    from cbdsl.controllers.controller import Observation

    bound, _backend, sched, log = _setup()
    states = [t.q for t in log.ticks][20 :: 2 if quick else 1]
    for c in bound.steps[0].controllers:  # every field mapped once, no re-relaxation timed
        inner = getattr(c, "inner", c)
        if hasattr(inner, "refresh"):
            inner.refresh(states[0])
            inner.field.relax(warm=True)
            inner.remap = False
    cfg, tree = sched.settings, bound.steps[0].tree
    ticks, checks = [], []
    for q in states * (1 if quick else 3):
        t0 = time.perf_counter()
        result = evaluate_tree(
            tree,
            Observation(q=q),
            bound.mode,
            dt=cfg.period,
            tolerance=cfg.tolerance,
            limits=bound.limits,
            sideslip=bound.actuation.sideslip,
            accept=cfg.subject_to,
        )
        t1 = time.perf_counter()
        check_subject_to(tree, result.members, q, result.command, 1.0, cfg.period, cfg.subject_to)
        checks.append(time.perf_counter() - t1)
        ticks.append(t1 - t0)
    tick, check = float(np.median(ticks)), float(np.median(checks))
    return [
        BenchRecord.compare("monitor.tick.experiment1.median", tick * 1e6, "us"),
        BenchRecord.compare(
            "monitor.check.experiment1.median",
            check * 1e6,
            "us",
            reference="the tick it checks, same run",
            reference_value=tick * 1e6,
        ),
    ]
