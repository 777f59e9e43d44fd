"""Sequential composition: ``→`` and ``⇌`` as a small explicit state machine.

A policy's top level is a sequence ``s0 op1 s1 op2 s2 …`` where each ``op`` is
``→`` (advance on convergence) or ``⇌`` (advance on convergence; when the step
after it fails, re-run the step before it, then try again). Thesis 4.1.3.2:
"the harmonic motion controller for the manipulator moves the manipulator
towards a goal. If it fails, the first sub-task is re-executed."

The machine is fed, once per tick, the status of the *active* step and the time
[s]; it answers with what to do. Its rules:

- The active step converges: the next step becomes active (the sequence
  converges after the last one).
- The active step ``i`` fails, or runs longer than its timeout: if the link
  into it (``op_i``) is ``⇌`` and that link has retries left, step ``i − 1``
  is re-run, and when it converges step ``i`` is tried again. Otherwise the
  sequence fails, with the chain of reasons that led there.
- A re-run step that fails is governed by its own incoming link in turn.
- Retries are counted per link over the whole run and never reset, so every
  run terminates: at most ``1 + Σ retries`` activations per step. Each ``⇌``
  link has the bound of the step it leads to (``step_retries[i]``, written
  ``step @ {retries = 2}``), else the sequence's ``retries``.

A step that is left is *halted* before the next one is activated, in the same
tick: :class:`Transition` lists ``halt`` before ``activate``, and the scheduler
applies them in that order, so a halted step never contributes to the command
of the tick in which its successor starts (the race that reactive sequences in
behaviour-tree libraries are known for).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum

__all__ = ["Link", "SequenceMachine", "SequenceState", "StepOutcome", "Transition"]


class Link(StrEnum):
    """The operator joining a step to the one before it."""

    THEN = "→"
    RETRY = "⇌"


class StepOutcome(StrEnum):
    """What the active step reported this tick."""

    RUNNING = "running"
    CONVERGED = "converged"
    FAILED = "failed"


class SequenceState(StrEnum):
    RUNNING = "running"
    CONVERGED = "converged"
    FAILED = "failed"


@dataclass(frozen=True)
class Transition:
    """What the scheduler must do after a tick: halt a step, then activate one.

    ``event`` names what happened (``advance``, ``retry``, ``timeout``,
    ``converged``, ``failed``) for the event log; ``reason`` says why.
    """

    event: str
    halt: int | None = None
    activate: int | None = None
    reason: str | None = None


@dataclass
class SequenceMachine:
    """The state of one sequence ``s0 op1 s1 … op_{n−1} s_{n−1}``.

    ``links[i]`` joins step ``i`` to step ``i − 1`` (``links[0]`` is unused and
    must be ``THEN``). ``timeouts[i]`` [s] bounds each activation of step ``i``
    (``None``: no bound); ``retries`` bounds each ``⇌`` link, unless
    ``step_retries[i]`` (one per step, or empty) gives the link into step ``i``
    its own bound.
    """

    links: Sequence[Link]
    timeouts: Sequence[float | None]
    retries: int = 3
    step_retries: Sequence[int | None] = ()
    active: int = 0
    state: SequenceState = SequenceState.RUNNING
    started_at: float = 0.0
    retries_used: list[int] = field(default_factory=list)
    reasons: list[str] = field(default_factory=list)
    _pending: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not self.links:
            raise ValueError("a sequence needs at least one step")
        if len(self.timeouts) != len(self.links):
            raise ValueError("one timeout per step")
        if self.links[0] is not Link.THEN:
            raise ValueError("the first step has no incoming link")
        if self.retries < 0:
            raise ValueError("retries must be >= 0")
        if self.step_retries and len(self.step_retries) != len(self.links):
            raise ValueError("one retry bound per step, or none")
        if any(r is not None and r < 0 for r in self.step_retries):
            raise ValueError("retries must be >= 0")
        self.retries_used = [0] * len(self.links)

    @property
    def steps(self) -> int:
        return len(self.links)

    def retry_bound(self, step: int) -> int:
        """How often the ⇌ into ``step`` may go back: the step's own bound, else ``retries``."""
        own = self.step_retries[step] if self.step_retries else None
        return self.retries if own is None else own

    def start(self, now: float = 0.0) -> Transition:
        """Activate the first step."""
        self.started_at = now
        return Transition("start", activate=0)

    def tick(
        self, outcome: StepOutcome, now: float, reason: str | None = None
    ) -> Transition | None:
        """Feed the active step's status at time ``now`` [s]; ``None`` when nothing changes."""
        if self.state is not SequenceState.RUNNING:
            return None
        timeout = self.timeouts[self.active]
        if (
            outcome is StepOutcome.RUNNING
            and timeout is not None
            and now - self.started_at > timeout
        ):
            return self._fail(f"step {self.active} timed out after {timeout:g} s", now, "timeout")
        if outcome is StepOutcome.CONVERGED:
            return self._advance(now)
        if outcome is StepOutcome.FAILED:
            return self._fail(reason or f"step {self.active} failed", now, "failed")
        return None

    def _advance(self, now: float) -> Transition:
        done = self.active
        if self._pending:
            nxt = self._pending.pop()
        elif done + 1 < self.steps:
            nxt = done + 1
        else:
            self.state = SequenceState.CONVERGED
            return Transition("converged", halt=done)
        self.active, self.started_at = nxt, now
        return Transition("advance", halt=done, activate=nxt)

    def _fail(self, reason: str, now: float, event: str) -> Transition:
        failed = self.active
        self.reasons.append(reason)
        link = self.links[failed]
        bound = self.retry_bound(failed)
        if link is Link.RETRY and self.retries_used[failed] < bound:
            self.retries_used[failed] += 1
            self._pending.append(failed)
            self.active, self.started_at = failed - 1, now
            why = f"{reason}; re-running step {failed - 1} (retry {self.retries_used[failed]})"
            return Transition("retry", halt=failed, activate=failed - 1, reason=why)
        self.state = SequenceState.FAILED
        if link is Link.RETRY:
            self.reasons.append(f"gave up on step {failed} after {bound} retries")
        return Transition(event, halt=failed, reason="; ".join(self.reasons))
