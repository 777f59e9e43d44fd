"""Field work off the control tick: the worker, deterministic adoption, prepared maps."""

from __future__ import annotations

import functools
import threading
import time

import numpy as np
import pytest

from cbdsl.controllers.controller import Observation
from cbdsl.controllers.harmonic import REMAP_LAG, HarmonicController, MaskPlan
from cbdsl.errors import ParameterError
from cbdsl.fields import HarmonicField
from cbdsl.fields.offtick import FieldWorker
from cbdsl.fields.scenarios import arm_boxes

LAG = 3


# -- the worker --------------------------------------------------------------------------


def test_the_worker_runs_jobs_in_submission_order_off_the_calling_thread() -> None:
    seen: list[tuple[int, str]] = []
    with FieldWorker() as worker:
        jobs = [
            worker.submit(lambda i=i: seen.append((i, threading.current_thread().name)) or i)
            for i in range(20)
        ]
        assert [j.result() for j in jobs] == list(range(20))
    assert [i for i, _ in seen] == list(range(20))
    assert {name for _, name in seen} == {"cbdsl-field-work"}
    assert worker.stats.jobs == 20


def test_a_job_s_exception_is_raised_where_its_result_is_taken() -> None:
    with FieldWorker() as worker:
        job = worker.submit(lambda: 1 / 0)
        after = worker.submit(lambda: "still running")
        with pytest.raises(ZeroDivisionError):
            job.result()
        assert after.result() == "still running"


def test_waits_are_counted_as_late_or_as_needed_at_once() -> None:
    gate = threading.Event()
    with FieldWorker() as worker:
        job = worker.submit(gate.wait)
        threading.Timer(0.05, gate.set).start()
        job.result()  # not done yet when it was due: late
        assert worker.stats.late == 1 and worker.stats.late_s >= 0.04
        assert worker.stats.late_max_s == worker.stats.late_s
        done = worker.submit(lambda: None)
        worker.drain()
        done.result()  # done before it was due: no wait
        assert worker.stats.late == 1
        worker.submit(lambda: time.sleep(0.02)).result(at_once=True)
        assert worker.stats.at_once == 1 and worker.stats.at_once_s > 0.0
    with pytest.raises(RuntimeError):
        worker.submit(lambda: None)  # closed


# -- a controller off the tick ------------------------------------------------------------


class _Shifting:
    """The arm scenario's masks shifted along joint 1 by ``int(q[5])`` cells (a base move).

    ``q[:5]`` are the grid's coordinates; ``q[5]`` stands for the base. Its masks are
    planned as :class:`~cbdsl.controllers.harmonic_maps.ArmCSpace`'s are: computed from
    what the plan copied, adopted on the controller's thread. No exact residual: every
    tick reads the field.
    """

    steers_smoothly = False

    def __init__(self) -> None:
        self.scenario = arm_boxes()
        self.grid = self.scenario.grid
        self.coords = np.arange(5)
        self.shift: int | None = None
        self.computed_on: list[str] = []

    def plan_masks(self, q: np.ndarray) -> MaskPlan:
        shift = int(q[5])

        def compute() -> tuple[np.ndarray, np.ndarray]:
            self.computed_on.append(threading.current_thread().name)
            moved = self.scenario.shifted(axis=0, by=shift)
            return moved.obstacles, moved.goals

        def adopt() -> None:
            self.shift = shift

        return MaskPlan(compute, adopt, lambda q: int(q[5]) == shift)

    def masks(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        plan = self.plan_masks(q)
        out = plan.compute()
        plan.adopt()
        return out

    def sense(self, objects) -> None:
        pass

    def stale(self, q: np.ndarray) -> bool:
        return int(q[5]) != self.shift

    def terminal(self, q: np.ndarray) -> None:
        return None

    def coupling(self, q: np.ndarray, grad: np.ndarray) -> np.ndarray:
        out = np.zeros(6)
        out[:5] = grad
        return out

    def steer(self, q: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        out = np.zeros(6)
        out[:5] = velocity
        return out

    def equivalent(self, q: np.ndarray) -> np.ndarray:
        return q[:5]

    def residual_norm(self, q: np.ndarray) -> None:
        return None


def _controller() -> tuple[HarmonicController, _Shifting]:
    cspace = _Shifting()
    field = HarmonicField(cspace.grid)
    return HarmonicController("H", cspace, field, np.arange(5), np.ones(5), 6), cspace


def _start(cspace: _Shifting) -> np.ndarray:
    q = np.zeros(6)
    q[:5] = cspace.grid.centre(cspace.scenario.start)
    return q


def _script(cspace: _Shifting, ticks: int = 30) -> list[np.ndarray]:
    """Configurations of a run: still, then the base moves one cell at ticks 4 and 14."""
    q0 = _start(cspace)
    out = []
    for t in range(ticks):
        q = q0.copy()
        q[5] = 0 if t < 4 else 1 if t < 14 else 2
        out.append(q)
    return out


def _drive(delay_s: float) -> tuple[list[tuple], FieldWorker, list[int]]:
    """Evaluate the script off the tick with a worker sleeping ``delay_s`` before each job."""
    ctrl, cspace = _controller()
    rows, adopted, versions = [], [], []
    with FieldWorker(delay_s=delay_s) as worker:
        assert ctrl.work_off_tick(worker, LAG)
        script = _script(cspace)
        ctrl.activate(Observation(q=script[0]))
        for t, q in enumerate(script):
            ev = ctrl.evaluate(Observation(q=q, time=0.05 * t))
            rows.append((ev.potential, tuple(ev.step), ev.status.value))
            if ctrl.shown.version not in versions:
                versions.append(ctrl.shown.version)
                adopted.append(t)
        ctrl.work_off_tick(None)
    assert set(cspace.computed_on) == {"cbdsl-field-work"}
    return rows, worker, adopted


def test_adoption_at_a_fixed_tick_gives_the_same_run_with_a_slow_worker_and_a_fast_one() -> None:
    fast, fast_worker, fast_adopted = _drive(0.0)
    slow, slow_worker, slow_adopted = _drive(0.15)
    assert fast == slow
    assert fast_adopted == slow_adopted
    assert slow_worker.stats.late > 0  # the slow one made the ticks wait...
    assert slow_worker.stats.jobs == fast_worker.stats.jobs  # ...for the same jobs
    # the first map at activation (refined at once); the base's move at tick 4 re-maps,
    # adopted at tick 5 (REMAP_LAG); refinements every LAG ticks from there; the move at
    # tick 14 falls on the tick a refinement is adopted, and its re-map is adopted at 15
    assert REMAP_LAG == 1
    assert fast_adopted == [0, 5, 5 + LAG, 5 + 2 * LAG, 14, 15, 15 + LAG, 15 + 2 * LAG, 24, 27]


def test_a_finished_job_is_not_read_before_its_tick() -> None:
    ctrl, cspace = _controller()
    ctrl.remap_lag = LAG
    q = _start(cspace)
    with FieldWorker() as worker:
        ctrl.work_off_tick(worker, LAG)
        ctrl.activate(Observation(q=q))
        first = ctrl.shown
        q[5] = 1  # the base moved: tick 1 starts a re-map, due at tick 1 + LAG
        ctrl.evaluate(Observation(q=q))
        worker.drain()  # it is done...
        for _ in range(LAG - 1):
            ctrl.evaluate(Observation(q=q))
            assert ctrl.shown is first and cspace.shift == 0  # ...and not read before its tick
        ctrl.evaluate(Observation(q=q))
        assert ctrl.shown is not first and ctrl.shown.version > first.version
        assert cspace.shift == 1 and ctrl.last_report.complete
        ctrl.work_off_tick(None)
    assert ctrl.shown is ctrl.field  # back on the tick


def test_a_first_map_off_the_tick_is_refined_at_once_as_far_as_the_on_tick_one_gets() -> None:
    """On the tick the first map is refined over the next ticks (16 sweeps each); off it,
    at once: from its first tick the off-tick controller reads the field the on-tick one
    reads once refining is done, bit for bit (the same sweeps)."""
    on, cspace = _controller()
    q = _start(cspace)
    on.activate(Observation(q=q))
    on_rows = [on.evaluate(Observation(q=q)).potential for _ in range(8)]
    assert on.last_report.residual <= on.refine_tol
    off, cspace = _controller()
    with FieldWorker() as worker:
        off.work_off_tick(worker, LAG)
        off.activate(Observation(q=q))
        off_rows = [off.evaluate(Observation(q=q)).potential for _ in range(8)]
        assert worker.stats.jobs == 1  # nothing left to refine
        off.work_off_tick(None)
    assert len(set(on_rows[:4])) == 4  # each refinement moved the potential here
    assert off_rows == [on_rows[-1]] * 8
    assert np.array_equal(off.field.values, on.field.values)


def test_a_prepared_map_is_adopted_at_activation_if_its_masks_still_hold() -> None:
    ctrl, cspace = _controller()
    q = _start(cspace)
    with FieldWorker() as worker:
        ctrl.work_off_tick(worker, LAG)
        ctrl.prepare(Observation(q=q))  # the step before is settling
        ctrl.activate(Observation(q=q))
        assert worker.stats.at_once == 0 and cspace.shift == 0
        assert ctrl.shown.has_goals
        ctrl.work_off_tick(None)
    again, cspace = _controller()
    with FieldWorker() as worker:
        again.work_off_tick(worker, LAG)
        again.prepare(Observation(q=q))
        moved = q.copy()
        moved[5] = 1  # the base moved on after it was prepared: the activation maps at once
        again.activate(Observation(q=moved))
        assert worker.stats.at_once == 1 and cspace.shift == 1
        again.work_off_tick(None)


def test_an_active_controller_is_not_prepared() -> None:
    ctrl, cspace = _controller()
    q = _start(cspace)
    with FieldWorker() as worker:
        ctrl.work_off_tick(worker, LAG)
        ctrl.activate(Observation(q=q))
        jobs = worker.stats.jobs
        ctrl.prepare(Observation(q=q))
        worker.drain()
        assert worker.stats.jobs == jobs
        ctrl.work_off_tick(None)


def test_a_small_field_stays_on_the_tick() -> None:
    from cbdsl.fields.grid import GridSpec

    class _Small(_Shifting):
        def __init__(self) -> None:
            super().__init__()
            self.grid = GridSpec(cells=(8, 8, 4, 4, 4), lower=(0.0,) * 5, upper=(1.0,) * 5)

    cspace = _Small()
    ctrl = HarmonicController("H", cspace, HarmonicField(cspace.grid), np.arange(5), np.ones(5), 6)
    with FieldWorker() as worker:
        assert not ctrl.work_off_tick(worker)
    assert ctrl.shown is ctrl.field


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_the_lag_is_a_whole_number_of_ticks(bad: object) -> None:
    ctrl, _ = _controller()
    with FieldWorker() as worker, pytest.raises(ParameterError):
        ctrl.work_off_tick(worker, bad)  # type: ignore[arg-type]


# -- snapshots -----------------------------------------------------------------------------


def test_a_snapshot_keeps_the_values_it_was_taken_with() -> None:
    scenario = arm_boxes()
    field = HarmonicField(scenario.grid)
    field.set_masks(scenario.obstacles, scenario.goals)
    field.relax(until="complete")
    snap = field.snapshot()
    points = np.array(
        [scenario.grid.centre(scenario.start), scenario.grid.centre((16, 8, 8, 8, 4))]
    )
    before = field.potential(points)
    assert np.array_equal(snap.potential(points), before)
    assert np.array_equal(snap.values, field.values)
    version = field.version
    field.refine(16)
    assert field.version > version == snap.version
    assert not np.array_equal(field.potential(points), before)
    assert np.array_equal(snap.potential(points), before)  # untouched by the refinement
    cell = scenario.start
    assert snap.candidate_moves(cell)[0].direction is not None
    assert snap.reachability(points[0]).reachable


# -- whole runs ------------------------------------------------------------------------------


def _run(field_worker, lag: int = 8, seconds: float = 2.5):
    from cbdsl.bench.realtime import _bind
    from cbdsl.scheduler import Scheduler, SchedulerSettings
    from cbdsl.sim import KinematicBackend
    from cbdsl.sim.adapter import spec_from

    bound = _bind("experiment1.cb", None)
    backend = KinematicBackend(spec_from(bound.robot_model, bound.world_model, seed=0))
    settings = SchedulerSettings(max_time=seconds, field_lag=lag)
    log = Scheduler(bound, backend, settings, field_worker=field_worker).run(seed=0)
    rows = np.array(
        [np.concatenate([t.q, t.command, [m.potential for m in t.members]]) for t in log.ticks]
    )
    return rows, log


def test_experiment_1_runs_the_same_with_a_slow_field_worker() -> None:
    fast, fast_log = _run(FieldWorker)
    slow, slow_log = _run(functools.partial(FieldWorker, delay_s=0.1))
    assert fast.shape == slow.shape and np.array_equal(fast, slow)
    assert fast_log.field_work.jobs == slow_log.field_work.jobs > 1
    assert slow_log.field_work.late >= fast_log.field_work.late
    assert slow_log.field_work.late_max_s > 0.05
    assert fast_log.field_lag == 8


def test_a_lag_of_zero_keeps_the_field_work_on_the_tick() -> None:
    _, log = _run(FieldWorker, lag=0, seconds=0.5)
    assert log.field_work is None


def test_a_run_s_summary_reports_the_field_work_and_the_ticks() -> None:
    import cbdsl
    from cbdsl.paths import data_dir

    run = cbdsl.run(data_dir("policies") / "experiment1.cb", backend="kinematic", max_time=2.0)
    ticks = run.summary.ticks
    assert ticks.count == 40 and ticks.wall_p99_s is not None and ticks.wall_max_s is not None
    assert ticks.deadline_misses >= 0 and ticks.overruns is None  # not paced
    work = ticks.field_work
    assert work is not None and work.lag_ticks == 8 and work.jobs >= 1
    assert work.at_once == 1  # the first step's first map (start-up)


def test_a_paced_run_counts_the_ticks_that_ended_late() -> None:
    from cbdsl.bench.realtime import _bind
    from cbdsl.scheduler import Scheduler, SchedulerSettings
    from cbdsl.sim import KinematicBackend
    from cbdsl.sim.adapter import spec_from

    class _Slow(KinematicBackend):
        """The kinematic backend, 30 ms longer per period than the 20 ms period allows."""

        def advance(self, duration: float):
            time.sleep(0.03)
            return super().advance(duration)

    bound = _bind("experiment1.cb", None)
    backend = _Slow(spec_from(bound.robot_model, bound.world_model, seed=0))
    settings = SchedulerSettings(max_time=0.2, period=0.02, realtime=True)
    log = Scheduler(bound, backend, settings).run(seed=0)
    assert len(log.ticks) == 10
    assert log.overruns == 10 and log.max_lag_s >= 0.1
