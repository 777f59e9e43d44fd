"""H: harmonic-function motion control (thesis 3.1.5, 4.2.1–4.2.5, 5.1.1.1).

An H controller holds one :class:`~cbdsl.fields.field.HarmonicField` over its
resource's C-space grid and a :class:`CSpaceMap` that says how the robot's
control coordinates ``q`` relate to that grid: which coordinates are the grid's
(σ), the obstacle and goal cells at the current configuration (the arm's move
with the base), and the goal's exact *terminal* residual.

Two regimes, one potential:

- **Far** (outside the goal's zone): ``Φ = φ(σ) + ½`` with ``φ = −ln V`` the
  relaxed harmonic potential (``docs/fields.md``: strictly monotone in the
  thesis's ``U``, so the same descent directions and no local minima). The step
  descends ``−∇φ`` at the resource's nominal speed; where the interpolated
  gradient vanishes (a saddle), or reverses from one tick to the next (a valley
  between cells), the best ranked neighbour move is taken (5.1.2) until the
  robot has left the cell: the discrete field is complete, its moves always descend.
- **Near** (within the zone the goal cells stand for: the goal tolerance plus
  half a cell): the coarse grid cannot place the robot precisely (11.25° of
  joint 2 is 3 cm at the wrist), so the exact residual takes over:
  ``Φ = ½ (‖r‖/zone)²`` with ``r`` the offset from the goal manifold (the hand's
  offset from its line, the base's from its point), and the step is the damped
  resolved-rate ``−k J_r⁺ r``. ``Φ ≤ ½`` near and ``≥ ½`` far, so the potential
  never rises on the way in. Throughout the near regime the controller *holds*:
  its task Jacobian ``J_r`` is what its subordinates must leave alone
  (docs/semantics.md), while its own step closes ``r``; at ``‖r‖ ≤ tolerance``
  it has converged. A base goal with a heading adds ``½ (e/π)²`` for the
  heading error ``e`` once the point is reached: the base turns in place at a
  rate braked within its angular acceleration (:func:`braked_turn_rate`), goes
  on turning while the point slips by up to ``TURN_DRIFT`` tolerances, and
  once aligned holds the point along its heading only.

Without a goal (``H^<Manip>φ`` in Experiment 2) the goal set is the *safe
region* (``cbdsl.fields.safe``): the potential is flat (neutral) there and rises
towards obstacles; the controller never seeks, it only keeps its resource clear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cbdsl.controllers.constrained import damped_pinv
from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status
from cbdsl.errors import ParameterError
from cbdsl.fields.field import HarmonicField, RelaxReport, Steps, finish
from cbdsl.fields.grid import GridSpec
from cbdsl.fields.redblack import PARALLEL_MIN_CELLS
from cbdsl.fields.topology import CellStatus

__all__ = ["CSpaceMap", "HarmonicController", "Terminal", "braked_speed", "braked_turn_rate"]

#: Sweeps a tick may spend refining a field that is complete but not yet converged (a
#: field not made in pieces: ``HarmonicController.piecewise`` off).
REFINE_SWEEPS = 16
#: The field work a tick does in pieces (maps and refining, see
#: ``HarmonicController.refresh``), in sweeps of the grid: pieces are done while they fit
#: (at least one a tick). A sweep of the thesis arm's grid takes 2.5–2.7 ms on the shared
#: two cores at load 0.3–3.5 (0.9 ms on a quiet machine), so 16 of them are about 42 ms;
#: 20 put refining ticks over the 50 ms period, while 12 put more ticks over the 10 ms
#: p99 (docs/fields.md).
PIECE_BUDGET = 16.0
#: Sweeps per piece of relaxing or refining in pieces.
SLICE_SWEEPS = 4
#: The cost of the masks' first piece, the obstacle cells: a whole tick's budget, so that
#: it is a tick's only piece (2.2 ms at the start of Experiment 1, 68 ms at Experiment 2's
#: drop-off table, quiet: it depends on what is in reach); and of classifying the masks
#: (14.8–24 ms) [sweep-equivalents].
MASKS_COST = PIECE_BUDGET
CLASSIFY_COST = 8.0
#: The sweeps before a cold relaxation (no earlier values) first checks completeness.
COLD_FIRST_CHECK = 4
#: A map is made in pieces on a grid of at least this many cells (a smaller one, the
#: base's, is mapped at once: its whole relaxation costs less than a piece).
PIECEWISE_CELLS = PARALLEL_MIN_CELLS
#: The potential reported while the ticks wait for a map made in pieces (no field yet).
MAPPING_POTENTIAL = 1e3
#: Refining stops once the field's largest relative residual is at most this: the
#: potential φ = −ln V is then right to about 1e-4, far below the differences between
#: neighbouring cells that descent acts on (docs/fields.md; the field's ``tol`` is 1e-9).
REFINE_TOL = 1e-4
#: Gain of the near-goal resolved-rate step [1/s].
NEAR_GAIN = 4.0
#: Far-regime gradients shorter than this are saddles: take the best neighbour move.
FLAT = 1e-9
#: within this many goal zones of its goal, a dominant H is judged by its exact residual
#: (cbdsl.composition.tree.dominant_figure): its field is too coarse to see what a
#: subordinate does to the hand there
RESIDUAL_BAND = 3.0
#: The potential reported while stepping out of an obstacle cell (φ is +inf there).
ESCAPE_POTENTIAL = 1e3
#: A far step whose direction has a cosine below this with the last tick's has reversed.
REVERSAL = -0.5
#: How many cells deep an obstacle cell may be escaped from (see ``_escape``).
ESCAPE_DEPTH = 3
#: A turn in place goes on while the point drifts up to this many tolerances off.
TURN_DRIFT = 2.0
#: The turn's rate is at most this share of the rate it could still stop from.
TURN_BRAKING = 0.5
#: A base's speed towards its goal point is at most this share of the speed it could
#: still stop from within the distance left.
DRIVE_BRAKING = 0.5


def braked_turn_rate(error: float, gain: float, acceleration: float | None) -> float:
    """The turn rate [rad/s] that closes a heading ``error`` [rad] without overshooting.

    Proportional (``−gain·error``) but never faster than ``TURN_BRAKING`` of
    ``√(2 α |error|)``, the rate from which a base limited to angular acceleration
    ``α`` [rad/s²] can still stop within the error: at full speed a base cannot
    brake within one gain's reach, overshoots, and swings about the heading.
    """
    rate = gain * abs(error)
    if acceleration is not None:
        rate = min(rate, TURN_BRAKING * math.sqrt(2.0 * acceleration * abs(error)))
    return -math.copysign(rate, error)


def braked_speed(distance: float, acceleration: float | None) -> float:
    """The fastest speed [m/s] a base heading for a point ``distance`` [m] away may drive.

    ``DRIVE_BRAKING`` of ``√(2 a d)``, the speed from which a drive limited to linear
    acceleration ``a`` [m/s²] can still stop within ``d``; unbounded without a limit. The
    straight distance is at most the way left, so the bound brakes early, never late: a
    base that reaches its goal at its nominal speed cannot stop there, overshoots, and
    turns back (out of a composed map's holding region, docs/semantics.md).
    """
    if acceleration is None:
        return math.inf
    return DRIVE_BRAKING * math.sqrt(2.0 * acceleration * max(distance, 0.0))


@dataclass(frozen=True)
class Terminal:
    """The exact goal residual at ``q``: offset ``r`` (k,), its Jacobian over all of q (k × n).

    ``tolerance``: ``‖r‖`` at which the goal is reached; ``zone``: ``‖r‖`` within
    which the near regime applies (the region the goal cells stand for).
    """

    r: np.ndarray
    jacobian: np.ndarray
    tolerance: float
    zone: float
    #: ``r`` is an offset in the grid's own coordinates (the base's point), so the
    #: near step is :meth:`CSpaceMap.steer` of ``−k r`` rather than a resolved rate
    planar: bool = False
    #: a base goal with a heading: the heading error [rad], turned out in place once
    #: the point is within tolerance (a differential base cannot do both at once)
    heading_error: float | None = None
    heading_tolerance: float = 0.05
    #: the base's angular acceleration limit [rad/s²]: the turn brakes within it
    turn_acceleration: float | None = None
    #: the base's linear acceleration limit [m/s²]: it brakes onto its goal point within it
    #: (:func:`braked_speed`, near and far)
    drive_acceleration: float | None = None


def _norm(v: np.ndarray) -> float:
    """``‖v‖₂`` of a vector, as ``np.linalg.norm`` computes it (√(v·v)), without its overhead."""
    return math.sqrt(float(v @ v))


@dataclass
class _Job:
    """Field work in pieces: its steps, and the cost of the piece it announced last."""

    steps: Steps
    announced: float | None = None


class CSpaceMap(Protocol):
    """How one resource's grid relates to the robot (see the module docstring)."""

    grid: GridSpec
    coords: np.ndarray  # indices of q that are the grid's coordinates (σ)
    #: descend the gradient averaged over a cell each way, not the exact one (a base's
    #: turn rate follows its direction: see HarmonicController._steering_gradient)
    steers_smoothly: bool

    def masks(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Obstacle and goal cells at configuration ``q``.

        A map may also offer ``mask_steps(q)``: the same in pieces (a generator whose
        return value is the pair, :data:`~cbdsl.fields.field.Steps`), which a map made in
        pieces uses.
        """

    def stale(self, q: np.ndarray) -> bool:
        """Whether the masks last given no longer hold at ``q`` (the base has moved, or
        the goal with the object it follows)."""

    def sense(self, objects: dict[str, tuple[float, float, float]]) -> None:
        """Take in the objects' sensed centres [m] (a goal that follows one moves with it)."""

    def terminal(self, q: np.ndarray) -> Terminal | None:
        """The exact goal residual, or ``None`` for a goal-free controller."""

    def coupling(self, q: np.ndarray, grad_sigma: np.ndarray) -> np.ndarray:
        """∇_q Φ over every coordinate, from ∇_σ φ (the arm's adds base columns)."""

    def steer(self, q: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The step over all of q that moves σ at ``velocity`` (a differential base turns)."""

    def turn(self, q: np.ndarray, rate: float) -> np.ndarray:
        """The step that turns the resource in place at ``rate`` [rad/s] (bases only)."""

    def equivalent(self, q: np.ndarray) -> np.ndarray:
        """σ on the last map that stands for ``q`` (``q[coords]`` unless the map moves)."""

    def residual_norm(self, q: np.ndarray) -> float | None:
        """``‖r‖`` of the exact goal residual at ``q`` (with a heading, ``√(‖r‖² + e_θ²)``,
        e_θ [rad]); ``None`` for a goal-free map. Cheaper than :meth:`terminal`."""


class HarmonicController(Controller):
    """Descend a relaxed harmonic field, then converge on the goal exactly (see module)."""

    def __init__(
        self,
        label: str,
        cspace: CSpaceMap,
        field: HarmonicField,
        outputs: np.ndarray,
        speed: np.ndarray,
        n: int,
        seeks_goal: bool = True,
    ) -> None:
        """``speed`` [units/s] per output coordinate: the far regime's nominal rates."""
        self.label = label
        self.cspace = cspace
        self.field = field
        self.outputs = np.asarray(outputs)
        self.speed = np.asarray(speed, dtype=float)
        self.seeks_goal = seeks_goal
        self._n = n
        self._mapped = False
        #: re-map when the masks go stale; off keeps the current masks (benchmarks)
        self.remap = True
        #: defer re-maps and refinement while the goal's exact residual governs the step
        #: (the near regime reads no field); off re-maps whenever the masks go stale
        self.lazy = True
        #: keep the field when a re-map's masks equal the last ones (nothing new in reach)
        self.skip_unchanged = True
        #: the masks of the last re-map, to compare the next re-map's with
        self._masks: tuple[np.ndarray, np.ndarray] | None = None
        self.refine_sweeps = REFINE_SWEEPS
        self.refine_tol = REFINE_TOL
        self.last_report = None
        #: the configuration of the last re-map (a refresh at the same one does nothing)
        self._mapped_at: np.ndarray | None = None
        #: field work in pieces: the map being made (the ticks wait for it) and the
        #: refinement under way (the ticks read the field as it was)
        self._mapping: _Job | None = None
        self._refining: _Job | None = None
        #: the field work a tick may do in pieces [sweep-equivalents of the grid]
        self.piece_budget = PIECE_BUDGET
        #: the time [s] of the tick that did the last piece (activation and evaluation
        #: refresh at the same tick: one piece)
        self._piece_time: float | None = None
        #: make maps in pieces (a large grid); off: every map at once
        self.piecewise = cspace.grid.size >= PIECEWISE_CELLS
        sel = np.zeros((len(cspace.coords), n))
        sel[np.arange(len(cspace.coords)), cspace.coords] = 1.0
        self._selection = sel
        #: where each σ coordinate sits among the outputs (σ are outputs for base and arm fields)
        self._sigma_pos = np.searchsorted(self.outputs, cspace.coords)
        #: turning in place to a goal heading (kept while the point drifts a little)
        self._turning = False
        #: the far regime's last unit direction in σ, and the cell it moves discretely from
        self._last_direction: np.ndarray | None = None
        self._discrete_cell: tuple[int, ...] | None = None
        grid = cspace.grid
        #: the grid's lower and upper edges and half a cell [σ units] (see _onto_grid)
        self._grid_edges = (
            np.asarray(grid.lower, dtype=float),
            np.asarray(grid.upper, dtype=float),
            0.5 * np.asarray(grid.spacing, dtype=float),
        )
        #: the half-width [σ units] of the far step's averaged gradient (None: the exact one)
        self._steer_step = (
            np.asarray(cspace.grid.spacing, dtype=float) if cspace.steers_smoothly else None
        )

    # ------------------------------------------------------------- the field

    @property
    def refine_sweeps(self) -> int:
        """The sweeps a tick spends refining a complete, not yet converged field that is
        not refined in pieces (:attr:`piecewise` off; in pieces: :attr:`piece_budget`)."""
        return self._refine_sweeps

    @refine_sweeps.setter
    def refine_sweeps(self, sweeps: int) -> None:
        if isinstance(sweeps, bool) or not isinstance(sweeps, int) or sweeps < 1:
            raise ParameterError(
                f"{self.label}: refine_sweeps is a whole number of sweeps of at least 1, "
                f"not {sweeps!r}"
            )
        self._refine_sweeps = sweeps

    @property
    def refine_tol(self) -> float:
        """The relative residual at which refining stops (0: the field's own ``tol``)."""
        return self._refine_tol

    @refine_tol.setter
    def refine_tol(self, tol: float) -> None:
        if isinstance(tol, bool) or not isinstance(tol, int | float) or not 0.0 <= tol < 1.0:
            raise ParameterError(
                f"{self.label}: refine_tol is a relative residual in [0, 1), not {tol!r}"
            )
        self._refine_tol = float(tol)

    def refresh(self, q: np.ndarray, time: float | None = None) -> None:
        """Map the field when it is read and not mapped, re-map it when its masks no
        longer hold at ``q``, else refine it a little.

        Field work is bounded per tick and removed where nothing is read:

        - With :attr:`lazy`, nothing is done while ``q`` lies within the goal's zone
          (:meth:`field_unread`): the step there is the exact residual's, so a map or
          re-map waits for the first tick that reads the field (a field never read, e.g.
          an arm holding its posture while the base drives, is never mapped).
        - A field that is read but not mapped (a step's first map, or a map gone stale
          at the step's activation) is made in pieces on a grid of
          :data:`PIECEWISE_CELLS` and up (:attr:`piecewise`): the obstacle and goal
          cells, their classification, the starting values, :data:`SLICE_SWEEPS` sweeps
          at a time, one completeness check, the report
          (:meth:`~cbdsl.fields.field.HarmonicField.relax_steps`), each tick doing the
          pieces that fit :attr:`piece_budget` (at least one); it is relaxed only until
          complete, to :attr:`refine_tol`. Until it is done the controller waits
          (:meth:`evaluate`: no step); what a tick does depends only on the pieces'
          announced costs, never on the clock, so runs stay reproducible.
        - A mapped field whose masks went stale while the step runs is re-mapped at once
          (warm, until complete: one or two sweeps after a small base move); with
          :attr:`skip_unchanged`, a re-map whose masks equal the last ones keeps the field.
        - A complete field not yet at :attr:`refine_tol` is refined on the ticks that
          read it: in pieces within the budget, nothing checked until the relaxation's
          stage has settled, the ticks reading the field as it was until the refined
          values are checked complete
          (:meth:`~cbdsl.fields.field.HarmonicField.refine_steps`); not piecewise,
          :attr:`refine_sweeps` sweeps a tick, each call checked.

        ``time`` [s]: the tick's time; a second refresh at the same time (activation,
        then the same tick's evaluation) does no further piece of a map, and a refresh at
        the configuration of the re-map just made does nothing.
        """
        if self._mapping is not None:
            if time is None or time != self._piece_time:
                self._piece_time = time
                self._step_map()
            return
        if self.lazy and self.field_unread(q):
            self._mapped_at = None
            return
        if not self._mapped:
            self._piece_time = time
            self._mapping = _Job(self._map_steps(np.array(q, dtype=float)))
            self._step_map()
            return
        if not self.remap or not self.cspace.stale(q):
            same = self._mapped_at is not None and np.array_equal(q, self._mapped_at)
            self._mapped_at = None
            if same:
                return
            self._refine()
            return
        obstacles, goals = self.cspace.masks(q)
        if self.skip_unchanged and self._same_masks(obstacles, goals):
            self._refine()
            self._mapped_at = np.array(q, dtype=float)  # as after a re-map: once a tick
            return
        self._refining = None  # the runs start again from the new masks
        self._masks = (obstacles, goals)
        self.field.set_masks(obstacles, goals)
        self.last_report = self.field.relax(warm=True, until="complete", tol=self._stage_tol)
        self._mapped_at = np.array(q, dtype=float)

    @property
    def _stage_tol(self) -> float | None:
        """The tolerance the field's relaxation settles at: :attr:`refine_tol` (0: the
        field's own)."""
        return self.refine_tol if self.refine_tol > 0.0 else None

    def _map_steps(self, q: np.ndarray) -> Steps[RelaxReport | None]:
        """Map the field at ``q`` in pieces, each announced by its cost (see :meth:`refresh`
        and :meth:`~cbdsl.fields.field.HarmonicField.relax_steps`); the report, ``None``
        when the masks came out as the field's own (it is valid as it is)."""
        self._refining = None
        steps = getattr(self.cspace, "mask_steps", None)
        piecewise = self.piecewise
        if piecewise:
            yield MASKS_COST
        if steps is not None and piecewise:
            obstacles, goals = yield from steps(q)
        else:
            obstacles, goals = self.cspace.masks(q)
        if self.skip_unchanged and self._same_masks(obstacles, goals):
            return None
        if piecewise:
            yield CLASSIFY_COST
        cold = self.last_report is None  # nothing to start from: not complete at once
        self._masks = None  # the field holds no masks' complete values until the end
        self.field.set_masks(obstacles, goals)
        report = yield from self.field.relax_steps(
            warm=True,
            until="complete",
            tol=self._stage_tol,
            slice_sweeps=SLICE_SWEEPS if piecewise else None,
            first_check=COLD_FIRST_CHECK if cold and piecewise else 1,
        )
        self._masks = (obstacles, goals)
        return report

    def _pieces(self, job: _Job) -> tuple[bool, object]:
        """Do ``job``'s pieces within :attr:`piece_budget` (at least one); ``(done, value)``."""
        spent = 0.0
        while True:
            cost = job.announced
            if cost is not None and spent > 0.0 and spent + cost > self.piece_budget:
                return False, None
            try:
                job.announced = next(job.steps)
            except StopIteration as done:
                return True, done.value
            spent += cost or 0.0

    def _step_map(self, at_once: bool = False) -> None:
        """This tick's pieces of the map being made (``at_once``: all that is left)."""
        assert self._mapping is not None
        if at_once:
            report = finish(self._mapping.steps)
        else:
            done, report = self._pieces(self._mapping)
            if not done:
                return
        self._mapping = None
        if report is not None:
            assert isinstance(report, RelaxReport)
            self.last_report = report
        self._mapped = True

    def _map_now(self, q: np.ndarray) -> None:
        """A field to read at once (``potential_at`` outside the zone): finish the map."""
        if self._mapping is None:
            self._mapping = _Job(self._map_steps(np.array(q, dtype=float)))
        self._step_map(at_once=True)

    def _refine(self) -> None:
        """Refine: one call of :attr:`refine_sweeps` sweeps, or this tick's pieces of
        refining in pieces (:attr:`piecewise`)."""
        last = self.last_report
        if not self.piecewise:
            if last is not None and last.residual <= self.refine_tol:
                return
            if self.field.refinable:
                self.last_report = self.field.refine(self.refine_sweeps)
            return
        if self._refining is None:
            if last is not None and (last.converged or last.residual <= self.refine_tol):
                return
            if not self.field.refinable:
                return
            self._refining = _Job(self.field.refine_steps(SLICE_SWEEPS))
        done, report = self._pieces(self._refining)
        if done:
            self._refining = None
            assert isinstance(report, RelaxReport)
            self.last_report = report

    def _same_masks(self, obstacles: np.ndarray, goals: np.ndarray) -> bool:
        last = self._masks
        if last is None:
            return False
        same = (last[0] is obstacles or np.array_equal(last[0], obstacles)) and (
            last[1] is goals or np.array_equal(last[1], goals)
        )
        if same:
            self._masks = (obstacles, goals)
        return same

    def field_unread(self, q: np.ndarray) -> bool:
        """Whether a tick at ``q`` reads no field: within the goal's zone (the near regime)."""
        term = self.cspace.terminal(q)
        return term is not None and _norm(term.r) <= term.zone

    @property
    def mapping(self) -> bool:
        """Whether a map is being made in pieces (the ticks wait for it)."""
        return self._mapping is not None

    def activate(self, obs: Observation) -> None:
        """Start the step: a field mapped for another base pose (or goal) is not read again
        before it is re-mapped, in pieces like a first map (see :meth:`refresh`)."""
        self._turning = False
        self._last_direction = self._discrete_cell = None
        self.cspace.sense(obs.objects)
        q = self._onto_grid(obs.q)
        self._mapping = None  # a map left unfinished by an earlier activation starts again
        if self._mapped and self.remap and self.cspace.stale(q):
            self._mapped = False
            self._refining = None
        self.refresh(q, obs.time)

    def _onto_grid(self, q) -> np.ndarray:
        """``q`` with σ taken onto the grid's edge where it lies outside by at most half a
        cell: a joint held at its end stop reads a little past it under sensor noise, and
        that reading is the edge cell's, not "off the grid". Further out stays off it."""
        q = np.asarray(q, dtype=float)
        coords = self.cspace.coords
        sigma = q[coords]
        lo, hi, slack = self._grid_edges
        if bool(((sigma >= lo) & (sigma <= hi)).all()):
            return q
        if bool(((sigma >= lo - slack) & (sigma <= hi + slack)).all()):
            q = q.copy()
            q[coords] = np.clip(sigma, lo, hi)
        return q

    # ------------------------------------------------------------- potential

    def _far(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        sigma = q[self.cspace.coords]
        phi, grad = self.field.potential_and_gradient(sigma)
        return float(phi) + 0.5, np.asarray(grad, dtype=float)

    def potential_at(self, q: np.ndarray) -> float:
        """Φ at ``q``; far from the goal, the field at ``q``'s equivalent σ.

        Between re-maps the field stands for the world seen from the base pose of
        the last map; a base that has moved since is accounted for by the map's
        :meth:`CSpaceMap.equivalent` configuration (the base coupling that
        :meth:`CSpaceMap.coupling` differentiates), so a base motion that the arm
        compensates does not look like a change of the arm's potential.
        """
        q = self._onto_grid(q)
        term = self.cspace.terminal(q)
        if term is not None and _norm(term.r) <= term.zone:
            near = 0.5 * float(term.r @ term.r) / term.zone**2
            if term.heading_error is not None and self._turning:
                near += 0.5 * (float(term.heading_error) / np.pi) ** 2  # as evaluate() has it
            return near
        if not self._mapped:
            self._map_now(q)
        phi, _ = self.field.potential_and_gradient(self.cspace.equivalent(q))
        return float(phi) + 0.5

    def residual_at(self, q: np.ndarray) -> float | None:
        """``‖r‖`` [m] of the exact goal residual; with a heading ``√(‖r‖² + e_θ²)``, e_θ [rad]."""
        return self.cspace.residual_norm(q)

    # ------------------------------------------------------------- one tick

    def _near(self, q: np.ndarray, term: Terminal) -> Evaluation:
        z2 = term.zone**2
        dist = _norm(term.r)
        potential = 0.5 * dist**2 / z2
        gradient = term.jacobian.T @ term.r / z2
        done = dist <= term.tolerance
        # keep closing r after convergence too: holding is active, not a dead band
        step = np.zeros(self._n)
        if term.heading_error is not None:
            err = float(term.heading_error)
            aligned = abs(err) <= term.heading_tolerance
            if done:
                self._turning = not aligned
            elif aligned or dist > TURN_DRIFT * term.tolerance:
                self._turning = False  # back to the point (hysteresis: not at every slip)
            done = done and aligned
        if term.heading_error is not None and self._turning:
            potential += 0.5 * (err / np.pi) ** 2
            gradient = gradient.copy()
            gradient[self.cspace.theta] += err / np.pi**2  # ∂/∂θ of the heading term
            rate = braked_turn_rate(err, NEAR_GAIN, term.turn_acceleration)
            step = self.cspace.turn(q, rate)
        elif term.heading_error is not None and done:
            # at the pose: hold the point along the heading only, never turning off it
            theta = float(q[self.cspace.theta])
            along = float(term.r[0] * math.cos(theta) + term.r[1] * math.sin(theta))
            speed = max(-self.speed[0], min(self.speed[0], -NEAR_GAIN * along))
            step = self.cspace.drive(q, speed)
        elif term.planar:
            v = -NEAR_GAIN * term.r
            over = float((np.abs(v) / self.speed[: len(v)]).max(initial=0.0))
            over = max(over, NEAR_GAIN * dist / braked_speed(dist, term.drive_acceleration))
            step = self.cspace.steer(q, v / over if over > 1.0 else v)
        else:
            J = term.jacobian[:, self.outputs]
            rate = -NEAR_GAIN * (damped_pinv(J) @ term.r)
            over = float((np.abs(rate) / self.speed).max(initial=0.0))
            step[self.outputs] = rate / over if over > 1.0 else rate
        task = term.jacobian
        if term.heading_error is not None:
            # the heading is part of the task: subordinates may not turn a held pose
            turn = np.zeros((1, self._n))
            turn[0, self.cspace.theta] = 1.0
            task = np.vstack([task, turn])
        return Evaluation(
            potential=potential,
            gradient=gradient,
            step=step,
            status=Status.CONVERGED if done else Status.RUNNING,
            task_jacobian=task,
            holding=True,
        )

    def _steering_gradient(self, sigma: np.ndarray, grad: np.ndarray) -> np.ndarray:
        """``∇φ`` averaged over one cell each way: ``(φ(σ + h eₖ) − φ(σ − h eₖ)) / 2h``.

        The exact gradient of the multilinear interpolant jumps across every cell face,
        and a differential base turns at a rate proportional to the lateral part of
        its steered direction, so each jump is a jolt of the turn rate: the base weaves
        from cell to cell. The central difference over ``±h`` is the interpolant's
        derivative averaged over two cells, continuous in σ. A component whose
        neighbour point is in an obstacle or off the grid keeps the exact value, and
        the average is used only while it still descends the interpolant (``g·∇φ >
        0``). Only a map with ``steers_smoothly`` asks for it (the base's: arm joints
        follow their rates directly, with nothing to jolt).
        """
        h = self._steer_step
        n = len(sigma)
        pts = np.repeat(sigma[None, :], 2 * n, axis=0)
        k = np.arange(n)
        pts[2 * k, k] += h
        pts[2 * k + 1, k] -= h
        phi, _ = self.field.potential_and_gradient(pts)
        ahead, behind = phi[0::2], phi[1::2]
        ok = np.isfinite(ahead) & np.isfinite(behind)
        smooth = np.where(ok, (ahead - behind) / (2.0 * h), grad)
        return smooth if float(smooth @ grad) > 0.0 else grad

    def _far_step(
        self,
        q: np.ndarray,
        grad: np.ndarray,
        previous: np.ndarray | None,
        term: Terminal | None = None,
    ) -> np.ndarray:
        """Down ``−∇φ`` at nominal speed; the best ranked neighbour move (5.1.2) instead where
        the gradient vanishes, or reverses the last tick's direction (a valley between
        cells, where ``−∇φ`` flips each tick), until the robot has left that cell. A map
        that ``steers_smoothly`` descends :meth:`_steering_gradient` instead of ``∇φ``.
        A planar goal (the base's) with a drive acceleration caps the speed at
        :func:`braked_speed` of the distance to the goal point beyond its zone, so the
        base enters the near regime slowly enough to stop there."""
        sigma = q[self.cspace.coords]
        if self._steer_step is not None and _norm(grad) > FLAT:
            grad = self._steering_gradient(sigma, grad)
        norm = _norm(grad)
        direction = -grad / norm if norm > FLAT else None
        cell = self.cspace.grid.cell_of(sigma)
        chatter = (
            direction is not None
            and previous is not None
            and float(direction @ previous) < REVERSAL
        )
        if direction is None or chatter or self._discrete_cell == cell:
            moves = self.field.candidate_moves_at(sigma)
            if not moves or moves[0].delta >= 0:
                return np.zeros(self._n)
            direction = np.asarray(moves[0].direction, dtype=float)
            direction = direction / _norm(direction)
            self._discrete_cell = cell
        else:
            self._discrete_cell = None
        self._last_direction = direction
        velocity = direction * self.speed[self._sigma_pos]
        if term is not None and term.planar and term.drive_acceleration is not None:
            left = _norm(term.r) - term.zone
            cap = braked_speed(left, term.drive_acceleration) + braked_speed(
                term.zone, term.drive_acceleration
            )
            fast = _norm(velocity)
            if fast > cap:
                velocity = velocity * (cap / fast)
        return self.cspace.steer(q, velocity)

    def _escape(self, q: np.ndarray) -> np.ndarray | None:
        """Out of an obstacle cell, towards the nearest cell a goal can be reached from.

        The maps are conservative (links inflated by their radius and half a voxel),
        so a configuration the robot truly holds, e.g. the hand just placed over a
        table, can sit in cells marked obstacle several deep. Breadth-first through
        any cells, up to :data:`ESCAPE_DEPTH` steps, for the nearest cells that reach
        a goal; among those the lowest ``φ``; the step heads for its centre. Cells the
        map marks *soft* (:attr:`soft_obstacles`: a composed base map's cells that only
        the composition forbids, where the hand cannot hold its dominant's goal) are
        crossed at any depth, so a base that has drifted out of its holding region
        heads back into it rather than failing.
        """
        grid = self.cspace.grid
        status = self.field.status
        phi = self.field.phi_values
        soft = getattr(self.cspace, "soft_obstacles", None)
        start = grid.cell_of(q[self.cspace.coords])
        frontier, seen = [start], {start}
        depth = 0
        while frontier:
            depth += 1
            nxt = []
            for cell in frontier:
                if depth > ESCAPE_DEPTH and (soft is None or not soft[cell]):
                    continue  # past the conservative depth, only soft cells lead on
                for k in range(grid.ndim):
                    for sgn in (-1, 1):
                        nb = list(cell)
                        nb[k] += sgn
                        t = tuple(nb)
                        if 0 <= nb[k] < grid.cells[k] and t not in seen:
                            seen.add(t)
                            nxt.append(t)
            free = [c for c in nxt if status[c] in (CellStatus.FREE, CellStatus.GOAL)]
            if free:
                best = min(free, key=lambda c: float(phi[c]))
                direction = grid.centre(best) - q[self.cspace.coords]
                norm = _norm(direction)
                if norm == 0.0:
                    return None
                return self.cspace.steer(q, direction / norm * self.speed[self._sigma_pos])
            frontier = nxt
        return None

    def _waiting(self, term: Terminal | None) -> Evaluation:
        """No step while the field is being mapped in pieces (:meth:`refresh`).

        Its task is σ, the coordinates its grid moves with (an arm's base: ``base`` of
        the map) and, where it has a goal, the goal's exact residual: a strict
        null-space subordinate moves none of them, and as a dominant it is judged by that
        residual (its field cannot say yet what a subordinate does to it).
        """
        zero = np.zeros(self._n)
        rows = [self._selection]
        coupled = getattr(self.cspace, "base", None)
        if coupled is not None:
            pin = np.zeros((len(coupled), self._n))
            pin[np.arange(len(coupled)), coupled] = 1.0
            rows.append(pin)
        if term is not None:
            rows.append(term.jacobian)
        task = np.vstack(rows)
        return Evaluation(
            MAPPING_POTENTIAL,
            zero,
            zero,
            Status.RUNNING,
            task_jacobian=task,
            residual_figure=term is not None,
        )

    def _unreachable(self, why: str) -> Evaluation:
        """A failed evaluation: "goal unreachable: ``why``", no step."""
        zero = np.zeros(self._n)
        return Evaluation(
            1.0,
            zero,
            zero,
            Status.FAILED,
            f"goal unreachable: {why}",
            task_jacobian=self._selection,
        )

    def evaluate(self, obs: Observation) -> Evaluation:
        # the far regime's direction of the last tick (None after any other regime)
        previous, self._last_direction = self._last_direction, None
        q = self._onto_grid(obs.q)
        self.cspace.sense(obs.objects)
        self.refresh(q, obs.time)
        term = self.cspace.terminal(q)
        if term is not None and _norm(term.r) <= term.zone:
            return self._near(q, term)
        if not self._mapped:
            return self._waiting(term)
        if term is not None and not self.field.has_goals:
            if term.planar:  # a followed base goal now in an obstacle cell or off the grid
                return self._unreachable("its point lies in no free cell of the base's map")
            # out of reach from here (the arm's goal cells move with the base): the exact
            # residual still says which way is better; the step monitor fails a stall or
            # an approach that no longer closes in (StepMonitor)
            return self._near(q, term)
        reach = self.field.reachability(q[self.cspace.coords])
        if not reach.reachable and reach.status == CellStatus.OBSTACLE:
            escape = self._escape(q)
            if escape is not None:  # a conservative obstacle cell: step out, do not fail
                return Evaluation(
                    ESCAPE_POTENTIAL,
                    np.zeros(self._n),
                    escape,
                    Status.RUNNING,
                    task_jacobian=self._selection,
                )
        if not reach.reachable:
            return self._unreachable(str(reach.reason))
        potential, grad_sigma = self._far(q)
        gradient = self.cspace.coupling(q, grad_sigma)
        if not self.seeks_goal and potential <= 0.5:
            zero = np.zeros(self._n)
            return Evaluation(
                potential, gradient, zero, Status.CONVERGED, task_jacobian=self._selection
            )
        return Evaluation(
            potential=potential,
            gradient=gradient,
            step=self._far_step(q, grad_sigma, previous, term),
            status=Status.RUNNING,
            task_jacobian=self._far_task(gradient),
            residual_figure=term is not None and _norm(term.r) <= RESIDUAL_BAND * term.zone,
        )

    def _far_task(self, gradient: np.ndarray) -> np.ndarray:
        """σ itself, and the direction outside σ along which φ changes (the arm field's base
        coupling): a strict null-space subordinate may move neither."""
        outside = gradient.copy()
        outside[self.cspace.coords] = 0.0
        norm = _norm(outside)
        if norm <= FLAT:
            return self._selection
        return np.vstack([self._selection, outside / norm])
