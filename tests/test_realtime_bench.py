"""The ``realtime`` bench suite: clocked runs, the eager reference, reproducible trajectories."""

from __future__ import annotations

import numpy as np

from cbdsl.bench.realtime import eager, harmonic_controllers, timed_run
from cbdsl.bench.runner import SUITES


def test_the_suite_is_registered() -> None:
    assert "cbdsl.bench.realtime" in SUITES


def _trajectory(timing) -> np.ndarray:
    return np.array([np.concatenate([t.q, t.command]) for t in timing.log.ticks])


def test_a_clocked_run_has_one_wall_time_per_tick_and_repeats_bit_for_bit() -> None:
    first = timed_run("experiment1.cb", 2.0)
    ticks = len(first.log.ticks)
    assert ticks == 40 and len(first.ticks_s) == ticks == len(first.ticks_cpu_s)
    assert all(t > 0 for t in first.ticks_s) and all(c >= 0 for c in first.ticks_cpu_s)
    assert abs(sum(first.ticks_s) - first.wall_s) < 0.05 * first.wall_s + 0.05
    assert first.factor == first.simulated_s / first.wall_s
    again = timed_run("experiment1.cb", 2.0)
    assert np.array_equal(_trajectory(first), _trajectory(again))


def test_the_eager_reference_re_maps_every_stale_mask() -> None:
    timing = timed_run("experiment1.cb", 2.0, reference=True)
    arms = [h for h in harmonic_controllers(timing.bound) if h.cspace.grid.ndim == 5]
    assert arms and all(not h.lazy and not h.skip_unchanged for h in arms)
    eager(timing.bound)  # idempotent
    assert all(not h.lazy for h in arms)


def test_a_case_with_a_robot_named_records_the_behaviour_it_must_keep() -> None:
    from cbdsl.bench.realtime import _behaviour

    timing = timed_run("experiment1.cb", 3.0, robot="pioneer2_edubot")
    assert timing.bound.robot_model.name == "pioneer2_edubot"
    records = {r.name: r for r in _behaviour("realtime.x", timing)}
    assert records["realtime.x.simulated"].value == timing.simulated_s == 2.95  # the last tick
    assert records["realtime.x.converged"].value == 0.0  # 3 s is too short to converge
    assert records["realtime.x.arm_contacts"].value == 0.0
    assert "realtime.x.line.hand_error_max" in records
    assert 0.0 <= records["realtime.x.line.within_tolerance"].value <= 1.0
