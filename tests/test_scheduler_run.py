"""The scheduler runs bound policies on a backend: sequences, retries, logs."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.binding.binder import bind, limit_margins
from cbdsl.errors import CheckError
from cbdsl.report.log import RunLog
from cbdsl.robot import load_robot
from cbdsl.scheduler import Scheduler, SchedulerSettings
from cbdsl.sim import KinematicBackend
from cbdsl.sim.adapter import spec_from
from cbdsl.syntax import parse_policy
from cbdsl.world import load_world


def run(main: str, world: str = "experiment2", extra: str = "", **settings):
    text = f"robot pioneer2_edubot\nworld {world}\n{extra}main = {main}\n"
    policy = bind(parse_policy(text, file="t.cb"))
    backend = KinematicBackend(spec_from(load_robot("pioneer2_edubot"), load_world(world)))
    sched = Scheduler(policy, backend, SchedulerSettings(max_time=30.0, **settings))
    return sched.run(seed=1), policy


def test_a_sequence_of_gripper_and_conditioning_steps_converges() -> None:
    log, policy = run("G^<Gripper>φ(open) → M^<Manip>φ → G^<Gripper>φ(close, expect=none)")
    assert log.outcome == "converged", log.reason
    kinds = [e.kind for e in log.events if e.kind in ("start", "advance", "converged")]
    assert kinds == ["start", "advance", "advance", "converged"]
    steps = [t.step for t in log.ticks]
    assert steps == sorted(steps) and set(steps) == {0, 1, 2}
    w = [-t.members[0].potential for t in log.ticks if t.step == 1]
    assert w[-1] > w[0]
    # closed to the composition's margin inside the limit (1 mm for a 5 cm opening)
    g = policy.actuation.gripper
    margin = limit_margins(policy.robot_model.lower, policy.robot_model.upper)[g]
    assert margin == pytest.approx(1e-3)
    assert log.ticks[-1].q[g] == pytest.approx(policy.robot_model.lower[g] + margin, abs=1e-3)
    # one consistent command per tick, within every limit
    for t in log.ticks:
        assert np.all(np.abs(t.command) <= policy.actuation.velocity_limits + 1e-12)


def test_retry_reruns_the_previous_step_and_gives_up_with_reasons() -> None:
    log, _ = run("M^<Manip>φ ⇌ G^<Gripper>φ(close)", extra="option retries = 2\n")
    assert log.outcome == "failed"
    assert [e.kind for e in log.events].count("retry") == 2
    assert log.reason.count("closed on nothing") == 3
    assert "gave up on step 1 after 2 retries" in log.reason


def test_a_halted_step_never_commands_in_the_tick_its_successor_starts() -> None:
    log, policy = run("G^<Gripper>φ(open) → M^<Manip>φ")
    g = policy.actuation.gripper
    for t in log.ticks:
        if t.step == 1:
            assert t.command[g] == 0.0  # only M acts in step 1


def test_step_timeout_fails_the_policy() -> None:
    log, _ = run("M^<Manip>φ → G^<Gripper>φ(close, expect=none)", extra="option timeout = 0.2\n")
    assert log.outcome == "failed" and "timed out after 0.2 s" in log.reason


def test_bind_refuses_what_check_rejects() -> None:
    with pytest.raises(CheckError) as info:
        bind(
            parse_policy(
                "robot pioneer2_edubot\nworld experiment2\nmain = M^<Base>φ\n", file="t.cb"
            )
        )
    assert "no articulated Jacobian" in info.value.render()


def test_a_step_timeout_of_its_own_overrides_the_option() -> None:
    # the file-wide timeout is generous; step 0's own 0.2 s is what times it out
    log, policy = run(
        "M^<Manip>φ @ {timeout = 200 ms} → G^<Gripper>φ(close, expect=none)",
        extra="option timeout = 20\n",
    )
    assert [s.timeout for s in policy.steps] == [0.2, 20.0]
    assert log.outcome == "failed" and "step 0 timed out after 0.2 s" in log.reason
    assert log.ticks[-1].time < 1.0


def test_a_step_retry_bound_of_its_own_overrides_the_option() -> None:
    log, policy = run(
        "M^<Manip>φ ⇌ G^<Gripper>φ(close) @ {retries = 1}", extra="option retries = 4\n"
    )
    assert [s.retries for s in policy.steps] == [None, 1]
    assert log.outcome == "failed"
    assert [e.kind for e in log.events].count("retry") == 1
    # the reason chain: each failure, the retry, then giving up with the step's own bound
    assert log.reason.count("closed on nothing") == 2
    assert "gave up on step 1 after 1 retries" in log.reason


def test_a_timed_out_step_is_retried_within_its_own_bound() -> None:
    log, _ = run(
        "G^<Gripper>φ(open) ⇌ M^<Manip>φ @ {timeout = 0.3 s, retries = 2}",
        extra="option retries = 5\n",
    )
    assert log.outcome == "failed"
    assert [e.kind for e in log.events].count("retry") == 2
    assert log.reason.count("step 1 timed out after 0.3 s") == 3
    assert log.reason.endswith("gave up on step 1 after 2 retries")


def test_each_tick_records_its_wall_time_and_the_objects() -> None:
    log, _ = run("G^<Gripper>φ(open) → M^<Manip>φ")
    assert all(t.wall_s > 0 for t in log.ticks)
    assert {o.name for t in log.ticks for o in t.objects} == {"cup"}
    assert log.ticks[0].objects[0].position[:2] == (3.0, 7.5)
    assert [(a.index, a.outcome) for a in log.activations] == [(0, "converged"), (1, "converged")]
    assert log.activations[0].end_s == log.activations[1].start_s
    assert log.sim_time == log.ticks[-1].time


def test_realtime_pacing_keeps_simulated_time_behind_the_wall_clock() -> None:
    import time

    text = "robot pioneer2_edubot\nworld experiment2\nmain = M^<Manip>φ\n"
    policy = bind(parse_policy(text, file="t.cb"))
    backend = KinematicBackend(spec_from(load_robot("pioneer2_edubot"), load_world("experiment2")))
    began = time.perf_counter()
    log = Scheduler(policy, backend, SchedulerSettings(max_time=1.0, realtime=True)).run(seed=1)
    assert time.perf_counter() - began >= log.sim_time - 0.05  # never ahead of the wall clock
    assert log.max_lag_s is not None


def test_an_interrupt_ends_the_run_between_ticks_and_marks_it() -> None:
    class Interrupting:
        def on_tick(self, tick) -> None:
            if tick.time >= 0.5:
                raise KeyboardInterrupt

        def on_event(self, event) -> None:
            return None

    text = "robot pioneer2_edubot\nworld experiment2\nmain = M^<Manip>φ\n"
    policy = bind(parse_policy(text, file="t.cb"))
    backend = KinematicBackend(spec_from(load_robot("pioneer2_edubot"), load_world("experiment2")))
    log = RunLog(coordinates=policy.actuation.coordinates, listeners=[Interrupting()])
    Scheduler(policy, backend, SchedulerSettings(max_time=30.0)).run(seed=1, log=log)
    assert log.outcome == "interrupted" and log.reason == "interrupted by a keyboard interrupt"
    assert log.ticks[-1].time == pytest.approx(0.5)
    assert log.activations[-1].outcome == "interrupted"


def _member(
    potential: float,
    holding: bool,
    dominants: tuple[int, ...] = (),
    status=None,
    kept: float = 1.0,
):
    """A running goal seeker whose preferred step decreases its potential by 3 a second,
    of which its allowed step keeps the share ``kept``."""
    from cbdsl.composition.tree import MemberResult
    from cbdsl.controllers.controller import Evaluation, Status

    class Seeker:
        label = "H^<Manip>φ(grasp)"
        seeks_goal = True

    ev = Evaluation(potential, -np.ones(3), np.ones(3), status or Status.RUNNING, holding=holding)
    return MemberResult(Seeker(), ev, kept * np.ones(3), dominants, 3.0 * kept, False)


def _outcomes(potentials, holding=True, dominants=(), reached_at=None, kept=1.0):
    from cbdsl.composition.tree import CompositeResult
    from cbdsl.controllers.controller import Status
    from cbdsl.scheduler import StepMonitor

    monitor = StepMonitor(stall_time=3.0, patience=60.0)
    out = []
    for k, p in enumerate(potentials):
        status = Status.CONVERGED if k == reached_at else None
        members = (_member(p, holding, dominants, status, kept),)
        result = CompositeResult(np.zeros(3), members, Status.RUNNING)
        out.append(monitor.outcome(result, 0.5 * k))
    return out


def test_a_creeping_approach_on_the_exact_residual_fails_within_the_window() -> None:
    """A residual that falls 0.1 % a tick in the potential's terms (2 % over 5 s) is not
    closing in: the step fails one window after it began, not at the step's timeout."""
    from cbdsl.composition.sequence import StepOutcome

    creeping = [0.4 * 0.999**k for k in range(30)]
    out = _outcomes(creeping)
    failed = [k for k, (o, _) in enumerate(out) if o is StepOutcome.FAILED]
    assert failed and failed[0] == 10  # 5 s at 0.5 s a tick
    assert "no longer closing in on its goal" in out[failed[0]][1]
    # an approach that closes in (5 % a tick), a far-regime creep, a goal reached once and
    # then held off it (the patience clock's): still running
    closing = [0.4 * 0.95**k for k in range(30)]
    for potentials, kw in (
        (closing, {}),
        (creeping, {"holding": False}),
        (creeping, {"reached_at": 2}),
    ):
        assert all(o is StepOutcome.RUNNING for o, _ in _outcomes(potentials, **kw))
    # a creeping subordinate that its restriction holds back is at its constrained
    # equilibrium: the step converges
    outcomes = {o for o, _ in _outcomes(creeping, dominants=(0,), kept=0.1)}
    assert StepOutcome.FAILED not in outcomes and StepOutcome.CONVERGED in outcomes


def test_a_subordinate_descending_a_flat_field_freely_is_not_at_equilibrium() -> None:
    """A base far from its goal lowers a harmonic potential by little (0.1 % a tick here),
    but its restriction takes nothing away: it is driving, not blocked, and the step runs
    on. Held back (10 % of its decrease kept), the same creep is an equilibrium."""
    from cbdsl.composition.sequence import StepOutcome

    flat = [1.5 * 0.999**k for k in range(40)]
    free = {o for o, _ in _outcomes(flat, holding=False, dominants=(0,), kept=1.0)}
    assert free == {StepOutcome.RUNNING}
    held = [o for o, _ in _outcomes(flat, holding=False, dominants=(0,), kept=0.1)]
    assert StepOutcome.CONVERGED in held


def test_a_constrained_equilibrium_names_who_holds_whom_back() -> None:
    """A step that converges with a goal seeker short of its goal says which dominant
    holds it back; one whose goal seekers all reached their goals says nothing."""
    from cbdsl.composition.tree import CompositeResult
    from cbdsl.controllers.controller import Status
    from cbdsl.scheduler.scheduler import explain_equilibrium

    top = _member(0.01, True, status=Status.CONVERGED)
    held = _member(1.3, False, dominants=(0,), kept=0.1)
    why = explain_equilibrium(CompositeResult(np.zeros(3), (top, held), Status.RUNNING))
    assert why is not None and why.startswith("constrained equilibrium: ")
    assert "H^<Manip>φ(grasp) held back by H^<Manip>φ(grasp)" in why
    assert "potential 1.3;" in why and "keeps 10% of its own decrease" in why
    peers = _member(1.3, False, kept=0.0)
    why = explain_equilibrium(CompositeResult(np.zeros(3), (peers,), Status.RUNNING))
    assert why is not None and "held by its concurrent peers" in why
    done = CompositeResult(np.zeros(3), (top,), Status.CONVERGED)
    assert explain_equilibrium(done) is None


def test_a_run_that_stops_short_of_an_unreachable_goal_explains_it(tmp_path) -> None:
    """A generated line that ends before B can be held (``line_short``): the base stops
    where holding blocks it, and the event log and the step's reason say so."""
    from cbdsl.scenarios.generate import generate
    from cbdsl.scenarios.suite import run_scenario

    sc = generate("line_short", "pioneer2_edubot", 100)
    assert not sc.reachable
    row = run_scenario(sc, "projection", tmp_path)
    assert row["outcome"] == "converged" and not row["at_goal"]
    assert row["equilibrium_ok"] and row["explained"]
    events = (tmp_path / "runs" / f"{sc.name}-projection-kinematic" / "events.jsonl").read_text()
    assert '"kind": "equilibrium"' in events
    assert "H^<Base>φ(B, hold=ee) held back by H^<Manip>φ(line)" in events
