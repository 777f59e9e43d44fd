"""The scheduler: fixed-rate ticks of a bound policy against a backend.

Each tick reads the backend's state, evaluates the active step's ◁/; tree once
(one consistent composite command), scales the command into the actuator
limits, commands the backend and lets it run one control period. It logs the
active step, each controller's potential and status and the accepted command,
and feeds the step's outcome to the →/⇌ state machine; events (converged,
failed, retry, timeout, and the backend's contacts and grasps) go into the
event log.

The default control rate is 20 Hz (``period = 0.05`` s): the Pioneer2's own
controller cycles at 10 Hz and the Edubot's servos take commands at about 50 Hz;
20 Hz leaves the physics four 5 ms steps a tick and keeps a tick's work well
below its period.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from cbdsl.binding.bound import BoundPolicy
from cbdsl.composition.monitor import check_subject_to
from cbdsl.composition.sequence import SequenceMachine, SequenceState, StepOutcome, Transition
from cbdsl.composition.tree import CompositeResult, SubjectToTolerance, evaluate_tree
from cbdsl.controllers.controller import Observation, Status
from cbdsl.report.log import Activation, Event, MemberRecord, RunLog, TickRecord
from cbdsl.sim.protocol import Backend, Command, State

__all__ = ["Scheduler", "SchedulerSettings", "StepMonitor", "explain_equilibrium"]


class SchedulerSettings(BaseModel):
    """Timing and convergence settings of a run."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    period: float = Field(0.05, gt=0.0, le=1.0, description="control period [s]")
    max_time: float = Field(600.0, gt=0.0, description="simulated time limit of the run [s]")
    tolerance: float = Field(
        1e-4, ge=0.0, description="potential decrease per second below which a member is settled"
    )
    stall_time: float = Field(
        3.0, gt=0.0, description="a goal seeker settled away from its goal this long fails [s]"
    )
    patience: float = Field(
        60.0,
        gt=0.0,
        description="a goal seeker whose best potential has not improved this long fails [s]",
    )
    settle_time: float = Field(
        0.5, ge=0.0, description="a step converges once it has been at equilibrium this long [s]"
    )
    realtime: bool = Field(False, description="pace the ticks to the wall clock")
    monitor: bool = Field(
        True, description="check every ◁ node each tick (cbdsl.composition.monitor)"
    )
    subject_to: SubjectToTolerance = Field(
        default_factory=SubjectToTolerance,
        description="what every ◁ restriction keeps and the monitor checks",
    )


#: a lone goal seeker on its exact residual must lower its potential by this share over a
#: window (its residual by about 11 %): a reachable goal in the residual's zone is met in a
#: second or two, while a goal out of reach is crept towards ever more slowly
CLOSING_PROGRESS = 0.2
#: a subordinate whose allowed step buys less than this share of its preferred step's
#: decrease (averaged over the window) is held back by its restriction
RESTRICTED = 0.5


def _kept_share(m) -> float:
    """The share of its preferred step's first-order decrease that a member's allowed step
    keeps, in [0, 1]; 1 when its preferred step decreases nothing (nothing to take away)."""
    ev = m.evaluation
    preferred = -float(ev.gradient @ ev.step)
    if not preferred > 0.0:
        return 1.0
    return min(1.0, max(0.0, float(m.improvement) / preferred))


def explain_equilibrium(result: CompositeResult) -> str | None:
    """Which goal seekers a converging composite leaves short of their goals, and what
    holds each back: its dominants (a constrained equilibrium of ◁), or its concurrent
    peers; ``None`` when every goal seeker converged on its own."""
    members = result.members
    parts = []
    for m in members:
        if not m.controller.seeks_goal or m.evaluation.status is not Status.RUNNING:
            continue
        doms = [members[d].controller.label for d in m.dominants]
        by = "held back by " + ", ".join(doms) if doms else "held by its concurrent peers"
        share = _kept_share(m)
        parts.append(
            f"{m.controller.label} {by} (potential {float(m.evaluation.potential):.4g}; "
            f"its allowed step keeps {share:.0%} of its own decrease)"
        )
    if not parts:
        return None
    return "constrained equilibrium: " + "; ".join(parts)


@dataclass
class StepMonitor:
    """Detects the failures a single tick cannot see: a stalled or a non-improving goal seeker."""

    stall_time: float
    patience: float
    settle_time: float = 0.0
    #: a subordinate whose potential fell by less than ``progress`` (relative, or 1e-3)
    #: over ``window`` [s] is at its constrained equilibrium even if it still creeps
    window: float = 5.0
    progress: float = 0.03
    _settled_since: dict[str, float] = field(default_factory=dict)
    _best: dict[str, tuple[float, float]] = field(default_factory=dict)
    _converged_since: float | None = None
    _window: dict[int, tuple[float, float]] = field(default_factory=dict)
    _slow: dict[int, bool] = field(default_factory=dict)
    _share: dict[int, tuple[float, int]] = field(default_factory=dict)
    _closing: dict[str, tuple[float, float]] = field(default_factory=dict)
    _reached: set[str] = field(default_factory=set)

    def reset(self) -> None:
        self._settled_since.clear()
        self._best.clear()
        self._converged_since = None
        self._window.clear()
        self._slow.clear()
        self._share.clear()
        self._closing.clear()
        self._reached.clear()

    def _not_closing_in(self, label: str, evaluation, now: float) -> bool:
        """A member approaching on its exact residual (``holding``) whose potential fell by
        less than :data:`CLOSING_PROGRESS` (relative) over ``window`` [s]: it creeps towards
        a point it cannot reach, e.g. an arm goal that moved out of reach of the base, and would
        otherwise creep until the step's timeout. Away from the residual's zone the window
        restarts; once the member has reached its goal in this activation the rule no
        longer applies (a held goal that a disturbance or noise moves it off is the
        patience clock's).
        """
        if label in self._reached:
            return False
        if not evaluation.holding:
            self._closing.pop(label, None)
            return False
        p = float(evaluation.potential)
        t0, p0 = self._closing.setdefault(label, (now, p))
        if now - t0 < self.window:
            return False
        if p0 - p <= CLOSING_PROGRESS * abs(p0):
            return True
        self._closing[label] = (now, p)
        return False

    def _creeping(self, result: CompositeResult, now: float) -> bool:
        """Every member settled, or a subordinate making no real progress over the window.

        A subordinate is slow over a window when its potential fell by less than
        ``progress`` (relative, or 10⁻³) *and* its restriction took most of its own
        progress away: its allowed step bought on average less than
        :data:`RESTRICTED` of the decrease its preferred step would have. A harmonic
        potential far from its goal is nearly flat, so a base driving freely down
        it lowers it by little; the share of its own decrease is scale-free. A slow
        window counts only while the member is still held back (this tick's share).
        """
        for i, m in enumerate(result.members):
            p = float(m.evaluation.potential)
            t0, p0 = self._window.setdefault(i, (now, p))
            total, ticks = self._share.get(i, (0.0, 0))
            self._share[i] = (total + _kept_share(m), ticks + 1)
            if now - t0 >= self.window:
                total, ticks = self._share.pop(i)
                blocked = total / max(ticks, 1) < RESTRICTED
                self._slow[i] = blocked and (p0 - p) <= max(1e-3, self.progress * abs(p0))
                self._window[i] = (now, p)
        return all(
            m.at_equilibrium
            or (bool(m.dominants) and self._slow.get(i, False) and _kept_share(m) < RESTRICTED)
            for i, m in enumerate(result.members)
        )

    def outcome(self, result: CompositeResult, now: float) -> tuple[StepOutcome, str | None]:
        for m in result.members:
            if m.evaluation.status is Status.CONVERGED:
                self._reached.add(m.controller.label)
        if result.status is Status.FAILED:
            return StepOutcome.FAILED, result.reason
        if result.status is Status.CONVERGED or self._creeping(result, now):
            # a composite must stay at equilibrium for settle_time: a subordinate that a
            # still-moving dominant blocks for one tick has not converged
            if self._converged_since is None:
                self._converged_since = now
            if now - self._converged_since >= self.settle_time:
                # the reason of a convergence short of a goal: the constrained equilibrium
                return StepOutcome.CONVERGED, explain_equilibrium(result)
            return StepOutcome.RUNNING, None
        self._converged_since = None
        for m in result.members:
            if not m.controller.seeks_goal or m.evaluation.status is not Status.RUNNING:
                continue
            label = m.controller.label
            if m.stalled:
                since = self._settled_since.setdefault(label, now)
                if now - since >= self.stall_time:
                    return StepOutcome.FAILED, f"{label}: no legal move while away from the goal"
                continue
            self._settled_since.pop(label, None)
            if m.at_equilibrium:
                continue
            if not m.dominants and self._not_closing_in(label, m.evaluation, now):
                return StepOutcome.FAILED, (
                    f"{label}: no longer closing in on its goal (its potential fell by less "
                    f"than {CLOSING_PROGRESS:.0%} in {self.window:g} s)"
                )
            best, at = self._best.get(label, (np.inf, now))
            if m.evaluation.potential < best - 1e-9 * max(1.0, abs(best)):
                self._best[label] = (m.evaluation.potential, now)
            elif now - at >= self.patience:
                return StepOutcome.FAILED, (
                    f"{label}: potential has not decreased for {self.patience:g} s"
                )
        return StepOutcome.RUNNING, None


class Scheduler:
    """Runs a :class:`BoundPolicy` on a :class:`Backend` and records a :class:`RunLog`."""

    def __init__(
        self, policy: BoundPolicy, backend: Backend, settings: SchedulerSettings | None = None
    ) -> None:
        self.policy = policy
        self.backend = backend
        self.settings = settings or SchedulerSettings()
        self.monitor = StepMonitor(
            self.settings.stall_time, self.settings.patience, self.settings.settle_time
        )
        self._gripper_drivers: dict[int, tuple[object, bool]] = {}

    # --------------------------------------------------------------- one tick

    def command_for(self, result: CompositeResult, state: State) -> tuple[Command, float]:
        """The backend command for a composite result, and the saturation scale applied."""
        act = self.policy.actuation
        scale = act.saturation(result.command)
        u = result.command * scale
        gripper = None
        if act.gripper is not None and any(
            self._drives_gripper(m.controller) for m in result.members
        ):
            gripper = float(state.q[act.gripper] + u[act.gripper] * self.settings.period)
        return (
            Command(
                base_velocity=act.base_command(state.q, u),
                arm_velocity=None if act.arm is None else u[act.arm],
                gripper=gripper,
            ),
            scale,
        )

    def _drives_gripper(self, controller) -> bool:
        """Whether the gripper is among ``controller``'s outputs (fixed when it is built)."""
        hit = self._gripper_drivers.get(id(controller))
        if hit is None or hit[0] is not controller:
            hit = (controller, bool(self.policy.actuation.gripper in controller.outputs))
            self._gripper_drivers[id(controller)] = hit
        return hit[1]

    def _observe(self, state: State) -> Observation:
        return Observation(
            q=np.asarray(state.q, dtype=float),
            time=state.time,
            holding=state.holding,
            closed_on_nothing=state.closed_on_nothing,
            objects={o.name: o.position for o in state.objects},
            qd=np.asarray(state.qd, dtype=float),
        )

    def _switch(
        self,
        t: Transition | None,
        obs: Observation,
        log: RunLog,
        machine: SequenceMachine,
        outcome: StepOutcome = StepOutcome.RUNNING,
        reason: str | None = None,
    ) -> None:
        if t is None:
            return
        if t.halt is not None:
            for c in self.policy.steps[t.halt].controllers:
                c.halt()
            ended = "timeout" if outcome is StepOutcome.RUNNING else outcome.value
            log.close_activation(obs.time, ended, reason)
        if t.activate is not None:
            self.monitor.reset()
            for c in self.policy.steps[t.activate].controllers:
                c.activate(obs)
            log.activations.append(
                Activation(
                    index=t.activate,
                    label=self.policy.steps[t.activate].label,
                    start_s=obs.time,
                    retry=machine.retries_used[t.activate],
                )
            )
        step = t.activate if t.activate is not None else t.halt
        label = self.policy.steps[step].label if step is not None else None
        log.add_event(Event(obs.time, t.event, step=step, detail=t.reason or label))

    def _record(self, state: State, obs: Observation, step: int, result, scale: float, wall):
        pol = self.policy
        return TickRecord(
            time=state.time,
            step=step,
            q=obs.q,
            command=result.command * scale,
            scale=scale,
            members=tuple(
                MemberRecord(
                    m.controller.label,
                    m.evaluation.potential,
                    m.evaluation.status.value,
                    m.improvement,
                )
                for m in result.members
            ),
            ee=None if pol.ee_position is None else pol.ee_position(state.q_true),
            wall_s=wall,
            objects=state.objects,
        )

    def _monitor(
        self, step: int, result: CompositeResult, obs: Observation, scale: float, log: RunLog
    ) -> None:
        """Log a ``subject_to_violation`` event for every ◁ violation of this tick."""
        cfg = self.settings
        for v in check_subject_to(
            self.policy.steps[step].tree,
            result.members,
            obs.q,
            result.command * scale,
            scale,
            cfg.period,
            cfg.subject_to,
        ):
            log.add_event(
                Event(
                    obs.time,
                    "subject_to_violation",
                    step=step,
                    detail=f"{v.subordinate} made {v.dominant} worse by {v.excess:.3g}",
                    data={
                        "node": v.node,
                        "dominant": v.dominant,
                        "subordinate": v.subordinate,
                        "measure": v.measure,
                        "excess": v.excess,
                        "tolerance": v.tolerance,
                        "value": v.value,
                        "without": v.without,
                        "length": v.length,
                    },
                )
            )

    # --------------------------------------------------------------- the run

    def run(self, seed: int | None = None, log: RunLog | None = None) -> RunLog:
        """Run until the policy converges or fails, or ``max_time`` passes.

        Records into ``log`` (a fresh one by default). A ``KeyboardInterrupt``
        (or a subclass carrying a ``signum``, raised by a signal handler) ends
        the run between ticks: the log is marked ``interrupted`` and returned.
        With ``settings.realtime`` each tick waits for the wall clock to catch
        up with simulated time.
        """
        pol = self.policy
        log = log if log is not None else RunLog(coordinates=pol.actuation.coordinates)
        machine = SequenceMachine(
            links=pol.links,
            timeouts=[s.timeout for s in pol.steps],
            retries=pol.retries,
            step_retries=[s.retries for s in pol.steps],
        )
        state = self.backend.reset(seed)
        obs = self._observe(state)
        log.wall_start = time.perf_counter()
        try:
            self._switch(machine.start(state.time), obs, log, machine)
            state = self._loop(machine, state, obs, log)
        except KeyboardInterrupt as exc:
            log.interrupt(getattr(exc, "signum", None), log.ticks[-1].time if log.ticks else 0.0)
            log.wall_end = time.perf_counter()
            return log
        log.wall_end = time.perf_counter()
        if machine.state is SequenceState.RUNNING:
            log.outcome, log.reason = "timeout", f"the run exceeded {self.settings.max_time:g} s"
            log.close_activation(state.time, "timeout", log.reason)
        else:
            log.outcome = machine.state.value
            log.reason = "; ".join(machine.reasons) if machine.reasons else None
        self.backend.apply(Command())
        return log

    def _loop(self, machine: SequenceMachine, state: State, obs: Observation, log: RunLog):
        pol, cfg = self.policy, self.settings
        clock0, sim0 = time.perf_counter(), state.time
        while machine.state is SequenceState.RUNNING and state.time < cfg.max_time - 1e-9:
            began = time.perf_counter()
            step = machine.active
            result = evaluate_tree(
                pol.steps[step].tree,
                obs,
                pol.mode,
                dt=cfg.period,
                tolerance=cfg.tolerance,
                limits=pol.limits,
                sideslip=pol.actuation.sideslip,
                accept=cfg.subject_to,
                acceleration=pol.actuation.acceleration,
            )
            command, scale = self.command_for(result, state)
            if cfg.monitor:
                self._monitor(step, result, obs, scale, log)
            outcome, reason = self.monitor.outcome(result, state.time)
            if outcome is StepOutcome.CONVERGED and reason is not None:
                log.add_event(Event(state.time, "equilibrium", step=step, detail=reason))
            before = state
            events = []
            if outcome is StepOutcome.RUNNING:
                self.backend.apply(command)
                state = self.backend.advance(cfg.period)
                events = self.backend.events()
            wall = time.perf_counter() - began
            log.add_tick(self._record(before, obs, step, result, scale, wall))
            for e in events:
                log.add_event(
                    Event(
                        e.time,
                        e.kind.value,
                        step=step,
                        detail=e.detail,
                        data={"subject": e.subject},
                    )
                )
            log.sim_time = state.time
            obs = self._observe(state)
            known = len(machine.reasons)
            t = machine.tick(outcome, state.time, reason)
            # the step's own reason: the first the machine noted this tick ("gave up …" follows)
            why = machine.reasons[known] if len(machine.reasons) > known else reason
            self._switch(t, obs, log, machine, outcome, why)
            if cfg.realtime:
                self._pace(clock0 + (state.time - sim0), log)
        return state

    @staticmethod
    def _pace(due: float, log: RunLog) -> None:
        """Sleep until the wall clock reads ``due``; note how late the run is [s]."""
        late = time.perf_counter() - due
        if late < 0.0:
            time.sleep(-late)
        log.max_lag_s = max(log.max_lag_s or 0.0, late)
