"""Concurrent composition: one tick of a ``◁`` / ``;`` tree gives one composite command.

A step of a policy (one element of a ``→``/``⇌`` sequence) is a tree of
:class:`Leaf` controllers joined by :class:`SubjectTo` (``a ◁ b``) and
:class:`Concurrent` (``a ; b ; …``). One call of :func:`evaluate_tree`
evaluates every controller once, restricts each subordinate's step against all
of its dominants, and sums the allowed steps into one command:

- ``a ◁ b``: ``b`` is restricted only by the dominants above the node, exactly
  as if ``a`` were absent; ``a`` is restricted by those *and* by every
  controller in ``b``, recursively. So in ``a ◁ b ◁ c = a ◁ (b ◁ c)``, ``c``
  acts unchanged, ``b`` is subject to ``c``, and ``a`` to both.
- ``a ; b``: both act, each restricted by the same dominants; their steps add.
  Nested concurrency is flattened, and the sum is taken with ``math.fsum`` per
  coordinate, so the command does not depend on the order or grouping of the
  members: ``a ; b`` is exactly ``b ; a`` and ``(a ; b) ; c`` exactly
  ``a ; (b ; c)``. Overlapping outputs add; the scheduler then scales the whole
  command uniformly into the actuator limits, which keeps every first-order
  guarantee (a positive scale does not change the sign of ``∇Φ·u``).

How a subordinate's step is restricted depends on the :class:`Mode`; see
docs/semantics.md (the tests check the compiled restriction against NumPy references in
``tests/constraint_oracles.py``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from enum import StrEnum
from functools import cached_property

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from cbdsl.composition.constraints import first_admissible
from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

__all__ = [
    "BaseAcceleration",
    "CompositeResult",
    "Concurrent",
    "Leaf",
    "MemberResult",
    "Mode",
    "NoSideslip",
    "Node",
    "PositionLimits",
    "SubjectTo",
    "SubjectToTolerance",
    "dominant_figure",
    "evaluate_tree",
    "excess",
    "flat",
    "leaves",
]


def _kernels():
    """The compiled kernels, imported on first use.

    ``cbdsl check`` imports this module (through :mod:`cbdsl.binding`) and must not
    import numba.
    """
    from cbdsl.composition import kernels

    return kernels


class Mode(StrEnum):
    """How ``◁`` restricts a subordinate (docs/semantics.md)."""

    PROJECTION = "projection"
    SEARCH = "search"
    NULLSPACE = "nullspace"


class SubjectToTolerance(BaseModel):
    """How much worse a subordinate may make a dominant's exact figure in one tick.

    A dominant's figure is its task residual while it holds its goal
    (``residual_at``, [m] or [rad]) and its potential otherwise (relative to
    ``max(1, |Φ|)``). Every mode accepts a subordinate's restricted step only if it
    keeps every dominant's figure within these bounds, shortening the step (by
    halves, :data:`BACKTRACKS` times) until it does, else no step; the run-time
    monitor (:mod:`cbdsl.composition.monitor`) reports what exceeds them.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    residual: float = Field(
        2e-4, gt=0.0, description="a holding dominant's residual, per tick [m or rad]"
    )
    potential: float = Field(
        1e-3, gt=0.0, description="a dominant's potential, per tick, relative to max(1, |Φ|)"
    )


#: how many times a subordinate's step is halved before it is refused
BACKTRACKS = 4
#: the share of the tolerance a step may use when it is accepted: the test sees the
#: dominants' steps and this subordinate's, not the saturation scale applied to the
#: whole command nor the other concurrent members', so the monitor's full tolerance
#: keeps the rest as headroom for what the test cannot see
ACCEPT_SHARE = 0.5


def dominant_figure(
    controller: Controller, evaluation: Evaluation, q: np.ndarray
) -> tuple[str, float]:
    """At ``q``: ``("residual", ‖r‖)`` where the evaluation says so, else ``("potential", Φ)``.

    The residual is the figure while the controller holds its goal or is near it
    (:attr:`Evaluation.residual_figure`), and only if it has one.
    """
    if evaluation.holding or evaluation.residual_figure:
        r = controller.residual_at(q)
        if r is not None:
            return "residual", r
    return "potential", float(controller.potential_at(q))


def excess(
    controller: Controller,
    evaluation: Evaluation,
    q_with: np.ndarray,
    q_without: np.ndarray,
    tolerance: SubjectToTolerance,
) -> tuple[str, float, float, float, float]:
    """How much worse the dominant is at ``q_with`` than at ``q_without``, in its figure.

    Returns ``(measure, excess, bound, value_with, value_without)``; a potential's excess
    is relative to ``max(1, |Φ(q_without)|)``.
    """
    measure, with_ = dominant_figure(controller, evaluation, q_with)
    _, without = dominant_figure(controller, evaluation, q_without)
    worse = with_ - without
    if measure == "potential":
        return measure, worse / max(1.0, abs(without)), tolerance.potential, with_, without
    return measure, worse, tolerance.residual, with_, without


@dataclass(frozen=True)
class Leaf:
    controller: Controller


@dataclass(frozen=True)
class SubjectTo:
    """``subordinate ◁ dominant``."""

    subordinate: Node
    dominant: Node


@dataclass(frozen=True)
class Concurrent:
    """``m0 ; m1 ; …``."""

    members: tuple[Node, ...]


Node = Leaf | SubjectTo | Concurrent


@dataclass(frozen=True)
class MemberResult:
    """One controller's part of a tick: its evaluation and its allowed step.

    ``dominants`` are the indices (into :attr:`CompositeResult.members`) of the
    controllers it was subject to. ``improvement`` is ``−∇Φ · step``, the
    first-order decrease of its own potential per second that its allowed step
    buys. ``at_equilibrium``: it has converged on its own, or no allowed step
    improves it by more than the tolerance (its constrained equilibrium).
    ``stalled``: it seeks a goal, is subject to nothing, has not reached its goal
    and yet has no step that improves it: "no legal move while away from the
    goal". A stalled member is not at equilibrium.
    """

    controller: Controller
    evaluation: Evaluation
    step: np.ndarray
    dominants: tuple[int, ...]
    improvement: float
    at_equilibrium: bool
    stalled: bool = False
    #: its "no move" when the base cannot stop within the tick (:class:`BaseAcceleration`):
    #: the step nearest standing still that its share of the base's velocity box allows
    coast: np.ndarray | None = None

    @property
    def moving(self) -> bool:
        """Its base cannot stop within the tick (its coast is not standing still): it is
        in transit, so neither at an equilibrium nor stalled."""
        return self.coast is not None and bool(np.any(self.coast))


@dataclass(frozen=True)
class CompositeResult:
    command: np.ndarray
    members: tuple[MemberResult, ...]
    status: Status
    reason: str | None = None


def leaves(node: Node) -> list[Controller]:
    """The controllers of a tree, dominants before subordinates."""
    if isinstance(node, Leaf):
        return [node.controller]
    if isinstance(node, SubjectTo):
        return leaves(node.dominant) + leaves(node.subordinate)
    return [c for m in node.members for c in leaves(m)]


#: flattened trees and their controllers by ``id`` of the tree given (with the tree, so
#: the id stays its own)
_FLAT: dict[int, tuple[Node, Node, list[Controller]]] = {}


def _flat(node: Node) -> tuple[Node, list[Controller]]:
    """:func:`_flatten` and :func:`leaves`, once per tree (trees are evaluated every tick)."""
    hit = _FLAT.get(id(node))
    if hit is not None and hit[0] is node:
        return hit[1], hit[2]
    flat = _flatten(node)
    if len(_FLAT) > 256:
        _FLAT.clear()
    _FLAT[id(node)] = (node, flat, leaves(flat))
    return flat, _FLAT[id(node)][2]


def flat(node: Node) -> Node:
    """``node`` with nested ``;`` flattened, as :func:`evaluate_tree` evaluates it (cached)."""
    return _flat(node)[0]


def _flatten(node: Node) -> Node:
    if isinstance(node, Concurrent):
        flat: list[Node] = []
        for m in node.members:
            m = _flatten(m)
            flat.extend(m.members if isinstance(m, Concurrent) else (m,))
        return Concurrent(tuple(flat))
    if isinstance(node, SubjectTo):
        return SubjectTo(_flatten(node.subordinate), _flatten(node.dominant))
    return node


@dataclass
class _Tick:
    q: np.ndarray
    mode: Mode
    dt: float
    tolerance: float
    evaluations: dict[int, Evaluation]
    members: list[MemberResult]
    limit_rows: np.ndarray
    limit_bounds: np.ndarray
    equality_rows: np.ndarray
    accept: SubjectToTolerance
    #: the base's body velocity rows over q's rates (:meth:`BaseAcceleration.rows`), or None
    motion: np.ndarray | None = None
    #: the base coordinates, for which members write the base
    base: tuple[int, ...] = ()


@dataclass(frozen=True)
class PositionLimits:
    """Position limits of the control coordinates, the most dominant constraint of all.

    Within ``margin`` of a limit, no step may push a coordinate further out. With
    ``braking`` [s], a coordinate approaching a limit may move toward it at most
    at ``(distance to the margin) / braking``, so the whole composition slows
    before a joint saturates instead of stopping within one tick (a base cannot).
    Rows are ``A u ≤ b`` with ``b ≥ 0``; unbounded coordinates use ±inf.
    """

    lower: np.ndarray
    upper: np.ndarray
    margin: float | np.ndarray = 1e-3
    braking: float | None = None
    #: only coordinates this close to a limit get a braking row [units] (per coordinate)
    band: float | np.ndarray = 0.5

    def rows(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = np.ascontiguousarray(q, dtype=np.float64)
        lower, upper, margin, band = self._arrays(len(q))
        return _kernels().limit_rows(q, lower, upper, margin, band, float(self.braking or 0.0))

    def _arrays(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The limits, margins and bands as float64 vectors of ``n``, built once."""
        hit = self.__dict__.get("_vectors")
        if hit is None or len(hit[0]) != n:
            hit = tuple(
                np.ascontiguousarray(np.broadcast_to(np.asarray(v, dtype=np.float64), (n,)))
                for v in (self.lower, self.upper, self.margin, self.band)
            )
            object.__setattr__(self, "_vectors", hit)  # a cache, not a field
        return hit


@dataclass(frozen=True)
class NoSideslip:
    """A differential base cannot move sideways: ``−sin θ ẋ + cos θ ẏ = 0``.

    An equality every step must satisfy, like the position limits, so that the
    command the composition guarantees things about is one the wheels can do.
    """

    x: int
    y: int
    theta: int

    def rows(self, q: np.ndarray) -> np.ndarray:
        row = np.zeros((1, len(q)))
        row[0, self.x] = -np.sin(q[self.theta])
        row[0, self.y] = np.cos(q[self.theta])
        return row


@dataclass(frozen=True)
class BaseAcceleration:
    """What a base's drive can change its velocity by in one tick: a box round the velocity.

    The drive moves its setpoint towards a command by at most ``linear·dt`` [m/s] in the
    forward speed (and, for a holonomic base, in the sideways one) and ``angular·dt``
    [rad/s] in the turn rate (:mod:`cbdsl.sim.drive`), so within one tick a base that
    moves cannot stand still, nor reverse, nor turn at once. A command outside the box
    is not what the base does, and every guarantee about ``q + dt·u`` would be about a
    motion that does not happen. So the base's part of a step is kept inside the box
    round the base's measured velocity (:attr:`Observation.qd`), like the position
    limits and :class:`NoSideslip` (docs/semantics.md, *Constraints above every
    controller*). A holonomic base's planar change is bounded by a disc; the box keeps
    to its inscribed square.
    """

    x: int
    y: int
    theta: int
    #: [m/s²] and [rad/s²]
    linear: float
    angular: float
    holonomic: bool = False

    def rows(self, q: np.ndarray) -> np.ndarray:
        """The base's body velocity as rows over ``q``'s rates: forward, (left,) turn (k × n)."""
        n = len(q)
        c, s = float(np.cos(q[self.theta])), float(np.sin(q[self.theta]))
        rows = np.zeros((3 if self.holonomic else 2, n))
        rows[0, self.x], rows[0, self.y] = c, s
        if self.holonomic:
            rows[1, self.x], rows[1, self.y] = -s, c
        rows[-1, self.theta] = 1.0
        return rows

    def half_widths(self, dt: float) -> np.ndarray:
        """How far [m/s, rad/s] each body velocity may change in ``dt`` [s]."""
        lin = self.linear * dt / (np.sqrt(2.0) if self.holonomic else 1.0)
        turn = self.angular * dt
        return np.array([lin, lin, turn] if self.holonomic else [lin, turn])


@dataclass(frozen=True)
class _Box:
    """A member's share of the base's velocity box: ``centre ± half`` of ``rows @ step``."""

    centre: np.ndarray
    half: np.ndarray

    def split(self, k: int) -> _Box:
        return _Box(self.centre / k, self.half / k)

    def less(self, realized: np.ndarray) -> _Box:
        return _Box(self.centre - realized, self.half)

    def with_rest(self) -> _Box:
        """The smallest box that holds this one and standing still."""
        lo = np.minimum(self.centre - self.half, 0.0)
        hi = np.maximum(self.centre + self.half, 0.0)
        return _Box(0.5 * (lo + hi), 0.5 * (hi - lo))


def _f64(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _project(
    u: np.ndarray, equalities: np.ndarray, inequalities: np.ndarray, bounds: np.ndarray
) -> np.ndarray:
    """The step nearest ``u`` with ``E u = 0`` and ``G u ≤ h`` (``h ≥ 0``).

    One compiled call (:func:`cbdsl.composition.kernels.restrict_step`); the tests check it
    against a NumPy reference (``tests/constraint_oracles.py``).
    """
    n = len(u)
    return _kernels().restrict_step(
        _f64(u),
        _f64(equalities).reshape(-1, n),
        _f64(inequalities).reshape(-1, n),
        _f64(bounds).reshape(-1),
    )


def _box_rows(box: _Box | None, tick: _Tick) -> tuple[np.ndarray, np.ndarray]:
    """The tick's limit rows and bounds, with ``box``'s: ``R u ≤ c + h`` and ``−R u ≤ h − c``."""
    if box is None or tick.motion is None:
        return tick.limit_rows, tick.limit_bounds
    n = len(tick.q)
    rows = np.vstack([tick.limit_rows.reshape(-1, n), tick.motion, -tick.motion])
    bounds = np.concatenate([tick.limit_bounds, box.centre + box.half, box.half - box.centre])
    return rows, bounds


def _inside(step: np.ndarray, box: _Box | None, tick: _Tick) -> bool:
    """Whether the base part of ``step`` lies in ``box`` (to rounding)."""
    if box is None or tick.motion is None:
        return True
    slack = 1e-9 * (1.0 + np.abs(box.centre))
    return bool(np.all(np.abs(tick.motion @ step - box.centre) <= box.half + slack))


def _pinned(doms: Sequence[MemberResult], tick: _Tick) -> np.ndarray:
    """The equalities a member's step keeps in its mode: no sideslip, and the task of every
    dominant that pins it (every dominant's in null-space mode, a holding one's otherwise)."""
    n = len(tick.q)
    tasks = [
        np.atleast_2d(d.evaluation.task_jacobian)
        for d in doms
        if d.evaluation.task_jacobian is not None
        and (tick.mode is Mode.NULLSPACE or d.evaluation.holding)
    ]
    return np.vstack([*tasks, tick.equality_rows.reshape(-1, n)]) if tasks else tick.equality_rows


def _coast(doms: Sequence[MemberResult], tick: _Tick, box: _Box | None) -> np.ndarray:
    """A member's "no move": the base braking as hard as its share of the velocity box
    allows, the rest of the step as small as that lets it — zero unless the base moves
    and cannot stop within a tick.

    It keeps the member's equalities (so a held frame stays held while the base brakes)
    and the position limits; where it cannot, it brakes less hard, then with fewer.
    """
    n = len(tick.q)
    zero = np.zeros(n)
    if box is None or tick.motion is None or _inside(zero, box, tick):
        return zero
    lo, hi = box.centre - box.half, box.centre + box.half
    braking = _Box(np.clip(0.0, lo, hi), np.zeros_like(box.half))
    bare = replace(tick, limit_rows=np.zeros((0, n)), limit_bounds=np.zeros(0))
    pinned = _pinned(doms, tick)
    for equalities, share, within in (
        (pinned, braking, tick),
        (pinned, box, tick),
        (tick.equality_rows, braking, tick),
        (tick.equality_rows, box, bare),
    ):
        step = _project(zero, equalities, *_box_rows(share, within))
        if _inside(step, share, tick):
            return step
    return zero


class _AfterDominants:
    """Where the dominants' own steps take the robot this tick, ``q + dt·Σ u_d``, and
    their exact figures there (:func:`dominant_figure`), each computed once when first
    asked: a member's coast correction and its step's acceptance test share them."""

    def __init__(self, doms: Sequence[MemberResult], tick: _Tick) -> None:
        self.doms = doms
        self._tick = tick

    @cached_property
    def q(self) -> np.ndarray:
        t = self._tick
        return t.q + t.dt * sum((d.step for d in self.doms), np.zeros(len(t.q)))

    @cached_property
    def figures(self) -> list[tuple[str, float]]:
        return [dominant_figure(d.controller, d.evaluation, self.q) for d in self.doms]


#: Newton corrections of a coast's joint part (:func:`_kept_exactly`)
COAST_CORRECTIONS = 2
#: the largest joint displacement one correction makes [rad]: it fixes a remainder of
#: second order, not the coast itself
COAST_SHIFT = 0.02
#: the probe of a coast correction along one task direction [m or rad]
PROBE = 1e-4


def _kept_exactly(
    coast: np.ndarray, after: _AfterDominants, tick: _Tick, outputs: np.ndarray
) -> np.ndarray:
    """``coast`` with its joint part corrected so that no dominant's exact figure is worse.

    A coast is forced (the base cannot stop within the tick) and keeps the dominants'
    tasks to first order only: the joints that compensate a braking, turning base can
    move fast near a singular pose, and the second-order remainder then worsens a held
    hand by more than the tolerance. The correction is a Gauss-Newton step in the
    dominant's task space: with ``T`` its task Jacobian over the member's non-base
    outputs, the exact residual ``f`` at ``q + dt·(Σ u_d + coast)`` is probed along
    ``T⁺ h eᵢ`` for each task direction, which gives the task error ``r`` (``f² ≈ ‖r + c‖²``),
    and the joints move by ``−T⁺ r`` (at most :data:`COAST_SHIFT`); the base's braking is
    not touched. A correction that would push a coordinate past a position limit row,
    or that does not lower the exact figure, is not made. Only a dominant judged by its
    exact residual, with a task Jacobian, is corrected for.
    """
    if not after.doms or tick.motion is None or not np.any(coast):
        return coast
    free = np.setdiff1d(np.asarray(outputs, dtype=int), np.asarray(tick.base, dtype=int))
    if free.size == 0:
        return coast
    q_dom = after.q
    out = np.array(coast, dtype=float)
    for d, (measure, without) in zip(after.doms, after.figures, strict=True):
        T = d.evaluation.task_jacobian
        if T is None or measure != "residual":
            continue
        inverse = None
        for _ in range(COAST_CORRECTIONS):
            q_with = q_dom + tick.dt * out
            f_with = dominant_figure(d.controller, d.evaluation, q_with)[1]
            if f_with <= without:
                break
            if inverse is None:  # n_free × k, only once a correction is needed
                inverse = np.linalg.pinv(np.asarray(T, dtype=float)[:, free])
            error = np.empty(inverse.shape[1])
            for k in range(len(error)):
                probe = np.zeros_like(out)
                probe[free] = inverse[:, k] * PROBE
                f_k = dominant_figure(d.controller, d.evaluation, q_with + probe)[1]
                error[k] = (f_k**2 - f_with**2 - PROBE**2) / (2.0 * PROBE)
            shift = np.zeros_like(out)
            shift[free] = -inverse @ error
            size = float(np.linalg.norm(shift))
            if not size > 0.0:
                break
            trial = out + shift * min(1.0, COAST_SHIFT / size) / tick.dt
            if tick.limit_rows.size and np.any(tick.limit_rows @ trial > tick.limit_bounds):
                break
            if not dominant_figure(d.controller, d.evaluation, q_dom + tick.dt * trial)[1] < f_with:
                break
            out = trial
    return out


def _restrict(
    ctrl: Controller,
    ev: Evaluation,
    doms: Sequence[MemberResult],
    tick: _Tick,
    box: _Box | None = None,
    coast: np.ndarray | None = None,
):
    u = ev.step
    limits, limit_b = _box_rows(box, tick)
    hard = tick.equality_rows
    n = len(u)
    if doms and tick.mode is Mode.SEARCH:
        here = [d.controller.potential_at(tick.q) for d in doms]
        changes: list[Callable[..., float]] = [  # step → change; defaults bind the loop
            (lambda s, d=d, base=base: d.controller.potential_at(tick.q + s * tick.dt) - base)
            for d, base in zip(doms, here, strict=True)
        ]
        changes += [
            lambda s, r=r, c=c: float(r @ s) - c for r, c in zip(limits, limit_b, strict=True)
        ]
        changes += [lambda s, r=r: abs(float(r @ s)) for r in hard]
        ranked = ctrl.candidates(tick.q, ev)
        if box is not None:
            # each candidate as the base can make it this tick, its pinned tasks kept
            pinned = _pinned(doms, tick)
            ranked = np.array(
                [
                    c if _inside(c, box, tick) else _project(c, pinned, limits, limit_b)
                    for c in ranked
                ]
            )
        pick = first_admissible(ranked, changes, tolerance=tick.tolerance * tick.dt)
        if pick is None:
            return np.zeros_like(u) if coast is None else coast
        return np.array(ranked[pick], dtype=float)
    if doms and tick.mode is Mode.NULLSPACE:
        # strict null space of every dominant's task, jointly with the equalities and limits
        # that bind every member: a second projection after the null-space one would undo it
        return _project(u, _pinned(doms, tick), limits, limit_b)
    if tick.mode is not Mode.PROJECTION or not doms:
        return _project(u, hard, limits, limit_b)
    # projection: holding dominants pin their task (null space); the others are half-spaces
    gradients = [d.evaluation.gradient for d in doms if not d.evaluation.holding]
    inequalities, bounds = limits, limit_b
    if gradients:
        inequalities = np.vstack([*gradients, limits.reshape(-1, n)])
        bounds = np.concatenate([np.zeros(len(gradients)), limit_b])
    return _project(u, _pinned(doms, tick), inequalities, bounds)


def _accepted(
    step: np.ndarray, after: _AfterDominants, tick: _Tick, coast: np.ndarray | None = None
) -> np.ndarray:
    """``step``, shortened by halves towards ``coast`` (the member's "no move", zero unless
    the base cannot stop within the tick) until no dominant's exact figure is worse; else
    ``coast``.

    The dominants' own steps are known (they are restricted first), so the test is
    from where they take the robot: ``q + dt·Σ u_d`` with and without ``step``.
    """
    rest = np.zeros_like(step) if coast is None else coast
    if not after.doms or not np.any(step - rest):
        return step
    for k in range(BACKTRACKS + 1):
        trial = rest + (step - rest) * 0.5**k
        q_with = after.q + tick.dt * trial
        if all(
            _worse(d, q_with, without, tick.accept) <= 0.0
            for d, (_, without) in zip(after.doms, after.figures, strict=True)
        ):
            return trial
    return rest


def _worse(d: MemberResult, q_with: np.ndarray, without: float, tol: SubjectToTolerance) -> float:
    """How far ``d``'s figure at ``q_with`` exceeds ``without`` beyond :data:`ACCEPT_SHARE`
    of its tolerance."""
    measure, with_ = dominant_figure(d.controller, d.evaluation, q_with)
    if measure == "potential":
        return (with_ - without) / max(1.0, abs(without)) - ACCEPT_SHARE * tol.potential
    return with_ - without - ACCEPT_SHARE * tol.residual


def _writes_base(node: Node, tick: _Tick) -> bool:
    """Whether a controller under ``node`` has a base coordinate among its outputs."""
    if not tick.base:
        return False
    base = set(tick.base)  # a set test: np.isin costs ~0.1 ms a call, five calls a tick
    return any(not base.isdisjoint(np.asarray(c.outputs).tolist()) for c in leaves(node))


def _realized(members: tuple[int, ...], tick: _Tick) -> np.ndarray:
    """The base's body velocity that those of ``members`` that write the base command."""
    assert tick.motion is not None
    steps = (tick.members[i] for i in members)
    total = sum((m.step for m in steps if m.coast is not None), np.zeros(len(tick.q)))
    return tick.motion @ total


def _visit(
    node: Node,
    doms: tuple[int, ...],
    tick: _Tick,
    box: _Box | None = None,
    last: bool = True,
) -> tuple[int, ...]:
    """Restrict every controller under ``node``; return the indices of its members.

    ``box`` is the share of the base's velocity box that ``node``'s members command
    together (``None`` without one): a ``◁`` node's dominants take it, its
    subordinates what the dominants leave; a ``;`` node splits it evenly among the
    members that write the base, so that the order of the members does not matter.
    ``last``: no member after these writes the base. A member that asks nothing of the
    base and is not last may also stand still, leaving the base's motion to those after
    it (else its coast would carry the motion and theirs add to it).
    """
    if isinstance(node, Leaf):
        ctrl = node.controller
        ev = tick.evaluations[id(ctrl)]
        dominants = [tick.members[i] for i in doms]
        mine = box if box is not None and _writes_base(node, tick) else None
        idle = tick.motion is not None and not np.any(tick.motion @ ev.step)
        if mine is not None and not last and idle:
            mine = mine.with_rest()
        reached = _AfterDominants(dominants, tick)
        coast = _kept_exactly(_coast(dominants, tick, mine), reached, tick, ctrl.outputs)
        step = _restrict(ctrl, ev, dominants, tick, mine, coast)
        if not _inside(step, mine, tick):
            step = coast  # no step the base can make keeps the constraints: it coasts
        step = _accepted(step, reached, tick, coast)
        improvement = float(-(ev.gradient @ step))
        converged = ev.status is Status.CONVERGED
        # a base that cannot stop within the tick is in transit: its lack of progress is
        # no equilibrium, nor a stall (a member converged on its own stays converged)
        moving = bool(np.any(coast))
        no_progress = not converged and improvement <= tick.tolerance and not moving
        stalled = no_progress and not doms and ctrl.seeks_goal and ev.status is Status.RUNNING
        settled = converged or (no_progress and not stalled)
        tick.members.append(
            MemberResult(
                ctrl, ev, step, doms, improvement, settled, stalled, coast if mine else None
            )
        )
        return (len(tick.members) - 1,)
    if isinstance(node, SubjectTo):
        after = box is None or not _writes_base(node.subordinate, tick)
        dom = _visit(node.dominant, doms, tick, box, last and after)
        rest = box.less(_realized(dom, tick)) if box is not None else None
        sub = _visit(node.subordinate, doms + dom, tick, rest, last)
        return dom + sub
    writers = [m for m in node.members if box is not None and _writes_base(m, tick)]
    share = box.split(len(writers)) if box is not None and writers else None
    out: tuple[int, ...] = ()
    for m in node.members:
        out += _visit(m, doms, tick, share if any(m is w for w in writers) else None, last)
    return out


def _held_by_the_rest(m: MemberResult, command: np.ndarray, tolerance: float) -> MemberResult:
    """``m``, at its constrained equilibrium also when the *whole* command improves it by
    no more than ``tolerance`` per second: its own step would, but the others' steps undo
    it (a concurrent peer or a dominant that holds its goal against it). The composite's
    configuration then no longer moves it, which is the equilibrium the priorities define.
    """
    if m.at_equilibrium or m.stalled or m.moving or m.evaluation.status is not Status.RUNNING:
        return m
    if float(-(m.evaluation.gradient @ command)) > tolerance:
        return m
    return replace(m, at_equilibrium=True)


def evaluate_tree(
    node: Node,
    obs: Observation,
    mode: Mode = Mode.PROJECTION,
    dt: float = 0.05,
    tolerance: float = 1e-6,
    limits: PositionLimits | None = None,
    sideslip: NoSideslip | None = None,
    accept: SubjectToTolerance | None = None,
    acceleration: BaseAcceleration | None = None,
) -> CompositeResult:
    """One tick of a concurrent composition for the observation ``obs``.

    ``dt`` [s] is the control period (search mode tests candidates at
    ``q + step·dt``); ``tolerance`` is the potential change per second below
    which a member counts as settled. ``limits``, when given, keep every step
    from pushing a coordinate past its position limit; ``sideslip`` keeps a
    differential base's steps free of sideways motion; ``accept`` bounds how much worse a
    subordinate's step may make a dominant's exact figure (:class:`SubjectToTolerance`);
    ``acceleration`` keeps the base's part of the command within what its drive can
    change in ``dt`` from the measured velocity ``obs.qd`` (:class:`BaseAcceleration`;
    without ``obs.qd`` it does not apply). The composite converges when every member
    is at its constrained equilibrium (docs/semantics.md); it fails when any
    member fails. A stalled member keeps it running; the scheduler's step
    monitor fails the step when the stall persists.
    """
    node, controllers = _flat(node)
    evaluations = {id(c): c.evaluate(obs) for c in controllers}
    q = np.asarray(obs.q, dtype=float)
    rows, bounds = limits.rows(q) if limits is not None else (np.zeros((0, len(q))), np.zeros(0))
    hard = sideslip.rows(q) if sideslip is not None else np.zeros((0, len(q)))
    tick = _Tick(
        q,
        Mode(mode),
        dt,
        tolerance,
        evaluations,
        [],
        rows,
        bounds,
        hard,
        accept or SubjectToTolerance(),
    )
    box = None
    if acceleration is not None and obs.qd is not None:
        tick.motion = acceleration.rows(q)
        tick.base = (acceleration.x, acceleration.y, acceleration.theta)
        velocity = tick.motion @ np.asarray(obs.qd, dtype=float)
        box = _Box(velocity, acceleration.half_widths(dt))
    _visit(node, (), tick, box)
    columns = zip(*(np.asarray(m.step, dtype=float).tolist() for m in tick.members), strict=True)
    command = np.array([math.fsum(col) for col in columns])
    members = tuple(_held_by_the_rest(m, command, tolerance) for m in tick.members)
    failed = [m for m in members if m.evaluation.status is Status.FAILED]
    if failed:
        m = failed[0]
        return CompositeResult(
            command, members, Status.FAILED, f"{m.controller.label}: {m.evaluation.reason}"
        )
    done = all(m.at_equilibrium for m in members)
    return CompositeResult(command, members, Status.CONVERGED if done else Status.RUNNING)
