"""The → / ⇌ state machine agrees with a small recursive reference model."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.composition.sequence import (
    Link,
    SequenceMachine,
    SequenceState,
    StepOutcome,
)

C, F, R = StepOutcome.CONVERGED, StepOutcome.FAILED, StepOutcome.RUNNING


class _TraceEndError(Exception):
    pass


def reference(links: list[Link], retries: int, outcomes: list[StepOutcome]):
    """Sequence semantics written as recursion: run step i; on failure retry via i − 1."""
    trace = iter(outcomes)
    used = [0] * len(links)
    activations: list[int] = []

    def run_step(i: int) -> bool:
        while True:
            activations.append(i)
            try:
                out = next(trace)
            except StopIteration:
                raise _TraceEndError from None
            if out is C:
                return True
            if links[i] is Link.RETRY and used[i] < retries:
                used[i] += 1
                if not run_step(i - 1):
                    return False
                continue
            return False

    try:
        for i in range(len(links)):
            if not run_step(i):
                return SequenceState.FAILED, activations
        return SequenceState.CONVERGED, activations
    except _TraceEndError:
        return SequenceState.RUNNING, activations


def drive(machine: SequenceMachine, outcomes: list[StepOutcome], running_ticks: list[int]):
    """Feed the machine one decisive outcome per activation, with RUNNING ticks in between."""
    activations = [machine.start(0.0).activate]
    now = 0.0
    for k, out in enumerate(outcomes):
        for _ in range(running_ticks[k % len(running_ticks)]):
            now += 0.05
            assert machine.tick(R, now) is None
        now += 0.05
        t = machine.tick(out, now)
        assert t is not None
        if t.activate is not None:
            assert (t.halt is not None and t.halt != t.activate) or t.event == "retry"
            activations.append(t.activate)
        if machine.state is not SequenceState.RUNNING:
            break
    return machine.state, activations


links_st = st.lists(st.sampled_from([Link.THEN, Link.RETRY]), min_size=0, max_size=5).map(
    lambda rest: [Link.THEN, *rest]
)


@given(
    links=links_st,
    retries=st.integers(0, 3),
    outcomes=st.lists(st.sampled_from([C, F]), min_size=1, max_size=40),
    running=st.lists(st.integers(0, 3), min_size=1, max_size=4),
)
def test_machine_agrees_with_reference(links, retries, outcomes, running) -> None:
    machine = SequenceMachine(links=links, timeouts=[None] * len(links), retries=retries)
    state, acts = drive(machine, outcomes, running)
    ref_state, ref_acts = reference(links, retries, outcomes)
    assert acts == ref_acts[: len(acts)]
    if ref_state is not SequenceState.RUNNING:
        assert state is ref_state and acts == ref_acts
    else:
        assert state is SequenceState.RUNNING


@given(links=links_st, retries=st.integers(0, 4))
def test_always_failing_run_terminates_within_the_retry_bound(links, retries) -> None:
    machine = SequenceMachine(links=links, timeouts=[None] * len(links), retries=retries)
    machine.start(0.0)
    # step 0 converges, everything after it fails forever
    outcomes_by_step = {0: C}
    ticks = 0
    while machine.state is SequenceState.RUNNING:
        ticks += 1
        assert ticks <= 1 + len(links) * (retries + 1) * 2
        machine.tick(outcomes_by_step.get(machine.active, F), float(ticks))
    expected = SequenceState.CONVERGED if len(links) == 1 else SequenceState.FAILED
    assert machine.state is expected
    assert all(used <= retries for used in machine.retries_used)


def test_retry_reruns_previous_step_then_tries_again() -> None:
    m = SequenceMachine(links=[Link.THEN, Link.RETRY, Link.THEN], timeouts=[None] * 3, retries=1)
    assert m.start().activate == 0
    assert m.tick(C, 1.0).activate == 1
    t = m.tick(F, 2.0, "grasp closed on nothing")
    assert (t.event, t.halt, t.activate) == ("retry", 1, 0)
    assert "grasp closed on nothing" in t.reason and "retry 1" in t.reason
    assert m.tick(C, 3.0).activate == 1
    assert m.tick(C, 4.0).activate == 2
    t = m.tick(C, 5.0)
    assert (t.event, t.halt, t.activate) == ("converged", 2, None)
    assert m.state is SequenceState.CONVERGED


def test_giving_up_reports_the_reason_chain() -> None:
    m = SequenceMachine(links=[Link.THEN, Link.RETRY], timeouts=[None, None], retries=1)
    m.start()
    m.tick(C, 1.0)
    m.tick(F, 2.0, "first miss")
    m.tick(C, 3.0)
    t = m.tick(F, 4.0, "second miss")
    assert m.state is SequenceState.FAILED
    assert t.reason == "first miss; second miss; gave up on step 1 after 1 retries"


def test_timeout_fails_a_step_and_counts_from_activation() -> None:
    m = SequenceMachine(links=[Link.THEN, Link.THEN], timeouts=[None, 2.0])
    m.start(0.0)
    assert m.tick(R, 100.0) is None  # step 0 has no bound
    m.tick(C, 100.0)
    assert m.tick(R, 101.5) is None
    t = m.tick(R, 102.5)
    assert t.event == "timeout" and "timed out after 2 s" in t.reason
    assert m.state is SequenceState.FAILED


def test_a_failed_first_step_fails_the_sequence() -> None:
    m = SequenceMachine(links=[Link.THEN, Link.RETRY], timeouts=[None, None])
    m.start()
    t = m.tick(F, 1.0, "unreachable goal")
    assert m.state is SequenceState.FAILED and t.reason == "unreachable goal"
    assert m.tick(C, 2.0) is None


@pytest.mark.parametrize(
    ("links", "timeouts", "retries"),
    [
        ([], [], 1),
        ([Link.THEN], [None, None], 1),
        ([Link.RETRY], [None], 1),
        ([Link.THEN], [None], -1),
    ],
)
def test_malformed_sequences_are_rejected(links, timeouts, retries) -> None:
    with pytest.raises(ValueError):
        SequenceMachine(links=links, timeouts=timeouts, retries=retries)


def test_each_retry_link_may_have_its_own_bound() -> None:
    from cbdsl.composition.sequence import Link, SequenceMachine, StepOutcome

    m = SequenceMachine(
        links=[Link.THEN, Link.RETRY, Link.RETRY],
        timeouts=[None, None, None],
        retries=3,
        step_retries=[None, 0, None],
    )
    m.start(0.0)
    assert m.retry_bound(1) == 0 and m.retry_bound(2) == 3
    m.tick(StepOutcome.CONVERGED, 1.0)
    t = m.tick(StepOutcome.FAILED, 2.0, "no")
    assert t is not None and t.event == "failed"
    assert t.reason == "no; gave up on step 1 after 0 retries"
