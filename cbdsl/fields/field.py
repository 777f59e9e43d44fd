"""A harmonic potential field on one grid: masks in, a complete relaxed potential out.

:class:`HarmonicField` is what an H controller holds. Give it obstacle and goal
masks (:meth:`~HarmonicField.set_masks`), relax it (:meth:`~HarmonicField.relax`,
warm-started from the previous solution after the masks change), and ask it
for the potential, its gradient, the ranked candidate moves or whether a goal
can be reached from a configuration.

Three representations of the same field, named everywhere they appear:

* ``U`` — the thesis's potential: goals 0, obstacles and the artificial
  boundary 1, harmonic in between (:attr:`~HarmonicField.u_values`). Far from
  the goal it is within rounding of 1, so it is for display only.
* ``V = 1 − U`` — what is stored and relaxed: goals 1, obstacles 0. Small
  values keep full relative precision (:attr:`~HarmonicField.values`,
  :attr:`~HarmonicField.log_values`).
* ``φ = −ln V`` — the controller potential: 0 at goals, ``+∞`` at obstacles, a
  strictly increasing function of ``U`` (same descent directions and critical
  points), with gradients that do not vanish far from the goal
  (:meth:`~HarmonicField.potential`, :meth:`~HarmonicField.gradient`,
  :attr:`~HarmonicField.phi_values`).

The boundary condition is the blend ``U = k·U_D + (1 − k)·U_N`` of thesis
3.1.5.1 (``RelaxSettings.boundary_k``); both problems are solved and blended in
``V``. A relaxation stops when the relative residual is below ``tol`` *and*
the field is complete (:mod:`cbdsl.fields.completeness`); otherwise it keeps
sweeping at a tighter tolerance, within ``max_sweeps``.

After a mask change a controller need not wait for ``tol``: an *anytime*
relaxation (``relax(warm=True, until="complete")``) sweeps in chunks of 1, 2, 4,
8, … sweeps and stops at the first check that finds the field complete, and says
so (``complete=True, converged=False``); :meth:`~HarmonicField.refine` then goes on
towards ``tol`` in bounded chunks, along exactly the sweeps one uninterrupted
relaxation takes, and while the refined values are incomplete the field keeps
showing its last complete ones. Far from the goal the
relative residual falls slowly (``V`` is tiny there) while the order of the
values, which is all descent needs, is right after a sweep or two.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass
from typing import Literal, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from cbdsl.errors import ParameterError
from cbdsl.fields import extended, padded
from cbdsl.fields.completeness import Parts, delta_phi, neighbourhood, pack_parts, stuck_cells
from cbdsl.fields.grid import GridSpec
from cbdsl.fields.interpolate import node_gradient, potential_and_gradient
from cbdsl.fields.memory import check_budget
from cbdsl.fields.moves import CandidateMove, candidate_moves, steps
from cbdsl.fields.relax import Classification, Geometry, Relaxation, Solution
from cbdsl.fields.settings import RelaxSettings
from cbdsl.fields.topology import CellStatus, anchored, classify
from cbdsl.fields.validated import ValidatedModel

__all__ = [
    "CHECK_COST",
    "HarmonicField",
    "REPORT_COST",
    "Reachability",
    "RelaxReport",
    "STAGE_COST",
    "Steps",
    "finish",
]

#: How often a relaxation that is settled but not complete tightens its tolerance.
REFINEMENTS = 6
_TOL_FLOOR = 1e-14

#: What a relaxation sweeps until: ``tol`` and complete, or only complete (anytime).
Until = Literal["converged", "complete"]


class _RelaxCall(ValidatedModel):
    """The arguments of :meth:`HarmonicField.relax`, checked."""

    warm: bool
    until: Until
    max_sweeps: int | None = Field(ge=1)
    tol: float | None = Field(default=None, ge=_TOL_FLOOR, lt=1.0)
    slice_sweeps: int | None = Field(default=None, ge=1)
    first_check: int = Field(default=1, ge=1)


class _RefineCall(ValidatedModel):
    """The arguments of :meth:`HarmonicField.refine`, checked."""

    max_sweeps: int = Field(ge=1)


class _StepsCall(ValidatedModel):
    """The arguments of :meth:`HarmonicField.refine_steps`, checked."""

    slice_sweeps: int = Field(ge=1)


#: the report a generator of field work returns
_R = TypeVar("_R")
#: field work in bounded pieces: each ``next()`` does the piece announced last and yields
#: the next one's cost [sweep-equivalents]; the report comes back as the generator's
#: return value (:func:`finish` runs the rest at once)
Steps = Generator[float, None, _R]

#: What the pieces of :meth:`HarmonicField.relax_steps` cost, in sweeps of the same grid
#: (the thesis arm's 2²⁰ cells at load 3.5, minimum of seven: a sweep 2.5 ms, a
#: relaxation's starting values and packing 13.7 ms — 10–27 ms in runs —, a completeness
#: check on one core 1.3 ms, the report's residual on one core 2.6 ms and unpacking 7.5 ms).
STAGE_COST = 8.0
CHECK_COST = 1.0
REPORT_COST = 4.0


def finish(steps: Steps[_R]) -> _R:
    """Run field work given in pieces (:meth:`HarmonicField.relax_steps`, …) to its end."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


class RelaxReport(BaseModel):
    """What one relaxation did and whether the field it left is complete."""

    model_config = ConfigDict(frozen=True)

    #: sweeps over the grid, summed over both boundary problems of a blend
    sweeps: int
    #: largest relative residual ``|GS(V) − V| / GS(V)`` over relaxed cells at the end
    residual: float
    #: wall-clock time of the relaxation [s]
    seconds: float
    #: the relative residual reached ``tol`` within ``max_sweeps``
    converged: bool
    #: a goal exists and every reachable cell has a strictly descending neighbour
    complete: bool
    #: why the field is not converged and complete (``None`` when it is both)
    reason: str | None = None
    #: "red-black", "distance-order" (the wide-range path), or both for a blend
    method: str
    #: whether values are held with per-cell exponents (beyond float64's range)
    extended: bool
    #: whether the previous solution was the starting point
    warm: bool
    #: reachable cells whose only descending neighbours are diagonal
    saddles: int = 0
    #: reachable cells with no descending neighbour at all
    stuck: int = 0


@dataclass(frozen=True, slots=True)
class Reachability:
    """Whether a goal can be reached from a configuration, and if not, why.

    A plain frozen record, not a validated model: controllers ask for it every tick,
    and the field builds it only from values it has checked itself.
    """

    reachable: bool
    reason: str | None
    cell: tuple[int, ...] | None
    status: CellStatus | None


def _as_mask(name: str, mask: np.ndarray, grid: GridSpec) -> np.ndarray:
    arr = np.asarray(mask)
    if arr.shape != grid.shape:
        raise ParameterError(
            f"the {name} mask has shape {arr.shape}, but the grid is {grid.shape}",
            expected=(f"a boolean array of shape {grid.shape}",),
        )
    if arr.dtype != np.bool_:
        raise ParameterError(
            f"the {name} mask must be a boolean array, not {arr.dtype}",
            expected=("a numpy array of dtype bool",),
        )
    return np.ascontiguousarray(arr).ravel()


class HarmonicField:
    """A harmonic potential over ``grid``, relaxed by SOR with ``settings``.

    Raises :class:`~cbdsl.errors.ParameterError` when the grid's arrays would not
    fit the settings' memory budget.
    """

    def __init__(self, grid: GridSpec, settings: RelaxSettings | None = None) -> None:
        self.settings = settings if settings is not None else RelaxSettings()
        self.grid = grid
        self.estimated_bytes = check_budget(grid, self.settings)
        self._geom = Geometry(grid)
        self._cls: Classification | None = None
        self._solutions: dict[bool, Solution] = {}
        self._m: np.ndarray | None = None
        self._e: np.ndarray | None = None
        self._parts: list[tuple[float, np.ndarray, np.ndarray | None]] = []
        self._packed: Parts | None = None
        self._goals_blocked = 0
        self._any_goal = False
        # the relaxation in progress: one run per boundary problem, at tolerance _tol
        self._runs: dict[bool, Relaxation] = {}
        self._tol = self.settings.tol
        self._stages = 0
        self._run_sweeps = 0
        self._last: RelaxReport | None = None
        #: the report of the values queries read (after a refine() that kept the last
        #: complete values, not the same as ``_last``, the runs' state)
        self._shown: RelaxReport | None = None
        self._steps: np.ndarray | None = None  # the 3ⁿ − 1 neighbour steps, for checks
        self._fresh = False  # the parts and display values are those of the runs now

    # ----------------------------------------------------------------- masks

    def set_masks(self, obstacles: np.ndarray, goals: np.ndarray) -> None:
        """Set the obstacle and goal cells (boolean arrays of the grid's shape).

        A cell in both masks is an obstacle. The previous solution is kept for a
        warm start; cells whose status changed are reset when relaxing.
        """
        obst = _as_mask("obstacle", obstacles, self.grid)
        goal = _as_mask("goal", goals, self.grid)
        self._goals_blocked = int(np.count_nonzero(goal & obst))
        status, dist, dmax = classify(obst, goal, self._geom.bits, self._geom.strides)
        need_anchor = self.settings.boundary_k < 1.0
        anch = anchored(status, self._geom.bits, self._geom.strides) if need_anchor else None
        self._cls = Classification(status=status, dist=dist, dmax=dmax, anchored=anch)
        self._any_goal = bool(np.any(status == CellStatus.GOAL))
        self._m = None
        self._e = None
        self._parts = []
        self._packed = None
        self._runs = {}
        self._last = None
        self._shown = None
        self._fresh = False

    # ----------------------------------------------------------------- relax

    def relax(
        self,
        warm: bool = True,
        until: Until = "converged",
        max_sweeps: int | None = None,
        tol: float | None = None,
    ) -> RelaxReport:
        """Relax the field from its previous values (``warm``) or from the initial guess.

        ``until="converged"``: until the relative residual is below ``tol`` and the
        field is complete (tightening the tolerance while it is settled but not
        complete, see the module docstring). ``until="complete"`` (*anytime*): sweep
        only until the field is complete — checked after chunks of 1, 2, 4, 8, … sweeps — and
        report ``complete=True, converged=False`` if the residual is still above
        ``tol`` then; :meth:`refine` goes on towards ``tol`` later, in bounded chunks,
        along exactly the sweeps an uninterrupted relaxation would take. Settling
        before it is complete, an anytime relaxation goes on as ``"converged"`` does.

        ``max_sweeps`` bounds this call's sweeps (default and at most the settings'
        ``max_sweeps``, which bounds a relaxation with all its refinements). ``tol``:
        the relative residual this relaxation settles at (default the settings' ``tol``;
        an H controller relaxes to its own refining tolerance, far coarser).
        """
        return finish(self.relax_steps(warm, until, max_sweeps, tol))

    def relax_steps(
        self,
        warm: bool = True,
        until: Until = "converged",
        max_sweeps: int | None = None,
        tol: float | None = None,
        slice_sweeps: int | None = None,
        first_check: int = 1,
    ) -> Steps[RelaxReport]:
        """:meth:`relax` in bounded pieces, each announced before it is done.

        With ``slice_sweeps``, each ``next()`` does the piece the previous one announced
        and returns the cost of the next [sweep-equivalents of this grid] (the first
        ``next()`` only announces): the start of the relaxation (its starting values,
        :data:`STAGE_COST`), at most ``slice_sweeps`` sweeps (their number), one
        completeness check (:data:`CHECK_COST`) or the final report
        (:data:`REPORT_COST`). The pieces together do exactly what :meth:`relax` does,
        bit for bit. Between pieces the field must not be read (its masks are set, its
        values are those being relaxed); :func:`finish` runs the rest at once.
        ``first_check``: the sweeps before an anytime relaxation first checks
        completeness (chunks of ``first_check``, twice that, …; a cold start is not
        complete after one sweep, and a check costs many).
        """
        call = _RelaxCall(
            warm=warm,
            until=until,
            max_sweeps=max_sweeps,
            tol=tol,
            slice_sweeps=slice_sweeps,
            first_check=first_check,
        )
        if self._cls is None:
            raise ParameterError("set the obstacle and goal masks before relaxing the field")
        t0 = time.perf_counter()
        problems = self._problems()
        was_warm = call.warm and all(p in self._solutions for p in problems)
        if not call.warm:
            self._solutions = {}
        self._run_sweeps = 0
        self._stages = 0
        self._runs = {}
        if not self._any_goal:
            return self._no_goal(t0, was_warm)
        if call.slice_sweeps is not None:
            yield STAGE_COST
        self._start_stage(self.settings.tol if call.tol is None else call.tol)
        budget = self._call_budget(call.max_sweeps)
        self._shown = yield from self._drive(
            call.until, budget, t0, was_warm, call.slice_sweeps, first_check=call.first_check
        )
        return self._shown

    def refine(self, max_sweeps: int) -> RelaxReport:
        """Go on relaxing towards ``tol``, at most ``max_sweeps`` sweeps; never lose completeness.

        Continues the relaxation the last :meth:`relax` left (after
        ``until="complete"``, or a ``max_sweeps`` bound) exactly where it stopped.
        The values between two complete states can be incomplete for a while; if
        the field was complete before this call and the refined values are not yet,
        the field keeps its last complete values (what every query reads) and the
        report says so, while the refinement goes on from where it is at the next
        call. Nothing to do (converged, or out of the settings' sweeps): a report of
        the field as it is, with ``sweeps=0``.
        """
        call = _RefineCall(max_sweeps=max_sweeps)
        t0, shown, idle = self._refine_begin()
        if idle is not None:
            return idle
        kept = self._keep() if shown.complete else None
        report = finish(self._drive("converged", self._call_budget(call.max_sweeps), t0, True))
        return self._refined(report, kept, shown, t0)

    def refine_steps(self, slice_sweeps: int) -> Steps[RelaxReport]:
        """Refine until the relaxation's stage ends, in pieces of ``slice_sweeps`` sweeps.

        Unlike repeated :meth:`refine` calls, nothing is checked or measured while the
        relaxation is inside its stage: the field shows its values as they were (kept
        apart, so every query between pieces reads them) until the stage has settled
        or run out of sweeps; then one piece checks completeness and the next reports,
        showing the refined values if they are complete (else the kept ones, and
        :attr:`refinable` says whether to go on). Nothing to do: the report of the
        field as it is, with ``sweeps=0``, and no piece.
        """
        call = _StepsCall(slice_sweeps=slice_sweeps)
        t0, shown, idle = self._refine_begin()
        if idle is not None:
            return idle
        kept = self._keep() if shown.complete else None
        if kept is not None:  # queries read the copies while the runs sweep
            self._m, self._e, self._parts, self._packed = kept
        budget = self._call_budget(None)
        report = yield from self._drive(
            "converged", budget, t0, True, call.slice_sweeps, quiet=True, kept=kept
        )
        return self._refined(report, kept, shown, t0)

    def _refine_begin(self) -> tuple[float, RelaxReport, RelaxReport | None]:
        """The start of a refinement: its clock, the report the field shows, and that
        report with ``sweeps=0`` when there is nothing to refine (else ``None``)."""
        if self._last is None:
            raise ParameterError("relax the field before refining it")
        t0 = time.perf_counter()
        shown = self._shown or self._last
        if self.refinable:
            return t0, shown, None
        idle = shown.model_copy(
            update={"sweeps": 0, "seconds": time.perf_counter() - t0, "warm": True}
        )
        return t0, shown, idle

    def _refined(self, report: RelaxReport, kept: tuple | None, shown, t0: float) -> RelaxReport:
        """After refining: show ``report``'s values if complete, else the ``kept`` ones."""
        if report.complete or kept is None:
            self._shown = report
            return report
        self._m, self._e, self._parts, self._packed = kept
        self._shown = shown.model_copy(
            update={
                "sweeps": report.sweeps,
                "seconds": time.perf_counter() - t0,
                "warm": True,
                "reason": (
                    f"refining: after {report.sweeps} more sweeps the refined values are not "
                    f"complete yet ({report.stuck} reachable cells with no strictly "
                    "descending neighbour), so the field keeps its last complete values; "
                    "refine() goes on"
                ),
            }
        )
        return self._shown

    def _keep(self) -> tuple:
        """Copies of the values queries read: ``(M, E, parts, packed parts)``.

        Copies, because the runs sweep (and unpack into) the very arrays the field
        shows.
        """
        assert self._m is not None
        parts = [(w, m.copy(), None if e is None else e.copy()) for w, m, e in self._parts]
        if len(parts) == 1:
            m, e = parts[0][1], parts[0][2]
        else:
            m, e = self._m.copy(), None if self._e is None else self._e.copy()
        return m, e, parts, pack_parts(parts)

    @property
    def refinable(self) -> bool:
        """Whether the last relaxation stopped short of ``tol`` with sweeps left (see refine)."""
        if not self._runs or self._run_sweeps >= self.settings.max_sweeps:
            return False
        if any(not r.finished for r in self._runs.values()):
            return True
        settled = all(r.settled for r in self._runs.values())
        last = self._last
        return last is not None and last.stuck > 0 and settled and self._may_tighten()

    # the relaxation's stages and chunks

    def _call_budget(self, max_sweeps: int | None) -> int:
        left = max(self.settings.max_sweeps - self._run_sweeps, 1)
        return left if max_sweeps is None else min(max_sweeps, left)

    def _start_stage(self, tol: float) -> None:
        """New relaxations of every problem at ``tol``, from the values held now."""
        assert self._cls is not None
        s = self.settings
        self._tol = tol
        self._stages += 1
        self._runs = {
            p: Relaxation(
                self._geom,
                self._cls,
                neumann=p,
                omega=s.omega,
                tol=tol,
                max_sweeps=max(s.max_sweeps - self._run_sweeps, 1),
                warm=self._solutions.get(p),
            )
            for p in self._problems()
        }

    def _may_tighten(self) -> bool:
        return self._stages <= REFINEMENTS and self._tol > _TOL_FLOOR

    def _drive(
        self,
        until: str,
        budget: int,
        t0: float,
        was_warm: bool,
        slice_sweeps: int | None = None,
        quiet: bool = False,
        kept: tuple | None = None,
        first_check: int = 1,
    ) -> Steps[RelaxReport]:
        """Sweep the current stage within ``budget`` sweeps until ``until`` holds; report.

        In pieces (a generator, :func:`finish` runs it at once): with ``slice_sweeps``,
        it announces (yields the cost of) every at most that many sweeps, every
        completeness check and the report before doing it (see :meth:`relax_steps`).
        ``quiet``: no check while the stage is still pending, only once it has ended
        (see :meth:`refine_steps`), a finished run keeping its packed arrays for that
        check and the report's residual (the fast passes on them); ``kept``: the values
        the field shows between pieces
        (a check shows the values it checks; they are shown again only by the report).
        ``first_check``: the first chunk of an anytime relaxation [sweeps].
        """
        sliced = slice_sweeps is not None
        done = 0
        chunk = first_check
        checked = False  # the values have not changed since the last completeness check
        saddles = stuck = 0
        while True:
            pending = [r for r in self._runs.values() if not r.finished]
            if pending and done < budget:
                for p, run in self._runs.items():
                    if run.finished or done >= budget:
                        continue
                    # a blend's problems share this call's sweeps, so that neither waits
                    left = budget - done
                    share = max(left // sum(not r.finished for r in self._runs.values()), 1)
                    step = share if until == "converged" else min(chunk, left)
                    taken = 0
                    while taken < step and not run.finished:
                        piece = step - taken
                        if slice_sweeps is not None:
                            piece = min(slice_sweeps, piece)
                            yield float(piece)
                        k = run.advance(piece)
                        taken += k
                        done += k
                        self._run_sweeps += k
                        self._fresh = False
                        if run.finished and not quiet:
                            self._solutions[p] = run.solution()  # frees its packed arrays
                        if k == 0:
                            break
                chunk *= 2
                checked = until == "complete"
                if checked:
                    if sliced:
                        yield CHECK_COST
                    saddles, stuck = self._check()
                    if stuck == 0 and not self._walled_flat():
                        break
                continue
            if quiet and pending:
                break  # inside the stage: nothing checked until it has ended
            if not checked:
                if sliced:
                    yield CHECK_COST
                saddles, stuck = self._check()
                if kept is not None:
                    self._m, self._e, self._parts, self._packed = kept
                    self._fresh = False  # the report shows the runs' values again
            checked = False
            if pending:  # out of this call's sweeps inside the stage
                break
            settled = all(r.settled for r in self._runs.values())
            out_of_sweeps = self._run_sweeps >= self.settings.max_sweeps
            if stuck == 0 or not settled or out_of_sweeps or not self._may_tighten():
                break
            if done >= budget:
                break  # refine() tightens on its next call
            for p, run in self._runs.items():
                self._solutions[p] = run.solution()  # the next stage starts from them
            if sliced:
                yield STAGE_COST
            self._start_stage(max(self._tol / 100.0, _TOL_FLOOR))
        if quiet and any(not r.finished for r in self._runs.values()):
            return self._pending_report(done, t0)
        if sliced:
            yield REPORT_COST
        return self._report(done, t0, was_warm, saddles, stuck)

    def _pending_report(self, sweeps: int, t0: float) -> RelaxReport:
        """A quiet refinement out of sweeps inside its stage: the field as it was shown."""
        shown = self._shown or self._last
        assert shown is not None
        return shown.model_copy(
            update={"sweeps": sweeps, "seconds": time.perf_counter() - t0, "warm": True}
        )

    def _check(self) -> tuple[int, int]:
        """``(saddles, stuck)`` of the values held now.

        A Dirichlet field on the padded layout is checked on its packed arrays (no
        unpacking); any other brings the parts up to date and checks them.
        """
        geom = self._geom
        if self._steps is None:
            self._steps = neighbourhood(geom.ndim, geom.grid.strides)[0]
        run = self._runs.get(False)
        plain = len(self._runs) == 1 and run is not None and run.packed is not None
        if plain and geom.kernels is padded:
            # on one core: 1.3 ms on the thesis arm at load 3, where on two a busy core
            # held it to 22–68 ms at load 3–7
            return padded.stuck_cells(geom.layout, *run.packed, self._steps, parallel=False)
        for p, r in self._runs.items():
            self._solutions[p] = r.solution()
        self._blend()
        assert self._cls is not None
        return stuck_cells(self._packed, self._cls.status, geom.bits, geom.shape, geom.strides)

    def _report(
        self, sweeps: int, t0: float, was_warm: bool, saddles: int, stuck: int
    ) -> RelaxReport:
        runs = self._runs
        settled = all(r.settled for r in runs.values())
        residual = max(r.residual() for r in runs.values())
        for p, run in runs.items():
            self._solutions[p] = run.solution()  # frees a finished run's packed arrays
        if not self._fresh:
            self._blend()
        # a refine() can go on only while the settings' sweeps last
        pending = any(not r.finished for r in runs.values())
        pending = pending and self._run_sweeps < self.settings.max_sweeps
        self._last = RelaxReport(
            sweeps=sweeps,
            residual=residual,
            seconds=time.perf_counter() - t0,
            converged=settled,
            complete=stuck == 0 and not self._walled_flat(),
            reason=self._reason(settled, stuck, residual, pending),
            method=" + ".join(sorted({r.method for r in runs.values()})),
            extended=self._e is not None,
            warm=was_warm,
            saddles=saddles,
            stuck=stuck,
        )
        return self._last

    def _no_goal(self, t0: float, was_warm: bool) -> RelaxReport:
        assert self._cls is not None
        self._m, self._e = np.zeros(self._cls.status.size), None
        self._parts = [(1.0, self._m, None)]
        self._packed = pack_parts(self._parts)
        reason = "the goal set is empty"
        if self._goals_blocked:
            reason = f"every goal cell ({self._goals_blocked}) lies inside an obstacle"
        self._last = RelaxReport(
            sweeps=0,
            residual=0.0,
            seconds=time.perf_counter() - t0,
            converged=True,
            complete=False,
            reason=reason,
            method="none",
            extended=False,
            warm=was_warm,
        )
        return self._last

    def _problems(self) -> tuple[bool, ...]:
        """The boundary problems to solve: ``False`` Dirichlet, ``True`` Neumann."""
        k = self.settings.boundary_k
        return tuple(p for p, w in ((False, k), (True, 1.0 - k)) if w > 0.0)

    def _blend(self) -> None:
        """The field's parts ``[(weight, M, E)]`` and, for display, their rounded sum."""
        k = self.settings.boundary_k
        problems = self._problems()
        if len(problems) == 1:
            sol = self._solutions[problems[0]]
            self._m, self._e = sol.m, sol.e
            self._parts = [(1.0, sol.m, sol.e)]
        else:
            d, n = self._solutions[False], self._solutions[True]
            self._m, self._e = extended.blend(k, (d.m, d.e), (n.m, n.e))
            self._parts = [(k, d.m, d.e), (1.0 - k, n.m, n.e)]
        self._packed = pack_parts(self._parts)
        self._fresh = True

    def _walled_flat(self) -> int:
        """Reachable cells where a pure Neumann field is flat (walled-in components)."""
        assert self._cls is not None
        if self.settings.boundary_k != 0.0 or self._cls.anchored is None:
            return 0
        return int(np.count_nonzero((self._cls.status == CellStatus.FREE) & ~self._cls.anchored))

    def _reason(self, settled: bool, stuck: int, residual: float, pending: bool) -> str | None:
        walled = self._walled_flat()
        if walled:
            return (
                f"pure Neumann (boundary_k = 0): {walled} reachable cells lie in regions "
                "walled in by obstacles (or reaching the grid's edge only through a goal), "
                "where the Neumann potential is flat at the goal value; use boundary_k > 0"
            )
        if not settled and pending and not stuck:
            return (
                f"complete, not yet converged: relative residual {residual:.2e} > tol "
                f"{self._tol:g}; refine() goes on towards it"
            )
        if not settled and pending:
            return (
                f"stopped after this call's sweeps (relative residual {residual:.2e} > tol "
                f"{self._tol:g}), {stuck} reachable cells with no strictly descending "
                "neighbour yet; refine() goes on"
            )
        if not settled:
            return (
                f"not settled within max_sweeps = {self.settings.max_sweeps} sweeps "
                f"(relative residual {residual:.2e} > tol {self.settings.tol:g})"
            )
        if stuck and self.settings.boundary_k == 0.0:
            return (
                f"pure Neumann (boundary_k = 0): {stuck} reachable cells sit on flat spots "
                "(a dead end, or a pocket entered through a single cell, has zero Neumann "
                "gradient); use boundary_k > 0"
            )
        if stuck:
            return f"{stuck} reachable cells have no strictly descending neighbour"
        return None

    # ------------------------------------------------------------ the values

    def _require(self) -> tuple[np.ndarray, np.ndarray | None]:
        if self._m is None:
            raise ParameterError("the field has not been relaxed since its masks were set")
        return self._m, self._e

    def _completeness_inputs(self) -> tuple[Parts, np.ndarray, Geometry]:
        self._require()
        assert self._cls is not None and self._packed is not None
        return self._packed, self._cls.status, self._geom

    @staticmethod
    def _readonly(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        out = a.reshape(shape).view()
        out.flags.writeable = False
        return out

    @property
    def status(self) -> np.ndarray:
        """:class:`CellStatus` of every cell (read-only ``uint8`` array of the grid's shape)."""
        if self._cls is None:
            raise ParameterError("the field has no masks yet")
        return self._readonly(self._cls.status, self.grid.shape)

    @property
    def values(self) -> np.ndarray:
        """``V = 1 − U`` per cell (read-only float64; 0 where it is below float64's range)."""
        m, e = self._require()
        return self._readonly(extended.to_float(m, e), self.grid.shape)

    @property
    def log_values(self) -> np.ndarray:
        """``ln V`` per cell, exact even where ``V`` underflows (``−inf`` at obstacles)."""
        m, e = self._require()
        return self._readonly(extended.log_values(m, e), self.grid.shape)

    @property
    def phi_values(self) -> np.ndarray:
        """The controller potential ``φ = −ln V`` per cell (``+inf`` at obstacles).

        For a blend this is ``−ln`` of the rounded blend; comparisons, moves and
        gradients use the parts themselves (see :mod:`cbdsl.fields.completeness`).
        """
        return self._readonly(-self.log_values, self.grid.shape)

    @property
    def u_values(self) -> np.ndarray:
        """The thesis's ``U = 1 − V`` per cell (rounds to 1 far from the goal)."""
        return self._readonly(1.0 - self.values, self.grid.shape)

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays the field holds now."""
        total = self._geom.nbytes
        if self._cls is not None:
            total += self._cls.status.nbytes + self._cls.dist.nbytes
            if self._cls.anchored is not None:
                total += self._cls.anchored.nbytes
        seen = set()
        for arr in [self._m, self._e] + [
            a for s in self._solutions.values() for a in (s.m, s.e, s.status)
        ]:
            if arr is not None and id(arr) not in seen:
                seen.add(id(arr))
                total += arr.nbytes
        total += sum(r.nbytes for r in self._runs.values())
        return int(total)

    # ---------------------------------------------------------- the queries

    def _points(self, x: np.ndarray) -> tuple[np.ndarray, bool]:
        arr = np.asarray(x, dtype=float)
        single = arr.ndim == 1
        pts = arr.reshape(1, -1) if single else arr
        if pts.ndim != 2 or pts.shape[1] != self.grid.ndim:
            raise ParameterError(
                f"a configuration on this grid has {self.grid.ndim} coordinates; got an array "
                f"of shape {arr.shape}"
            )
        return pts, single

    def potential_and_gradient(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``φ(x)`` and ``∇φ(x)`` (see :meth:`potential`), one row of ``x`` per point."""
        self._require()
        pts, single = self._points(x)
        phi, grad = potential_and_gradient(
            self._parts,
            self._geom.shape,
            self._geom.strides,
            self.grid.lower_array,
            self.grid.spacing,
            pts,
        )
        if single:
            return phi[0], grad[0]
        return phi, grad

    def potential(self, x: np.ndarray) -> float | np.ndarray:
        """The controller potential ``φ = −ln V`` at ``x`` (grid units; rows for many points).

        ``V`` is the multilinear interpolation of the cell values; ``+inf`` where it
        is 0 (inside obstacles) and off the grid.
        """
        phi, _ = self.potential_and_gradient(x)
        return float(phi) if np.ndim(phi) == 0 else phi

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """``∇φ`` at ``x`` [1/m or 1/rad]; a controller descends along ``−∇φ``.

        The exact gradient of the interpolated potential; 0 where ``φ`` is infinite.
        """
        _, grad = self.potential_and_gradient(x)
        return grad

    def deltas(self, cell: tuple[int, ...], diagonal: bool = False) -> dict[tuple[int, ...], float]:
        """``φ(cell + step) − φ(cell)`` for the axis steps (or all ``3ⁿ − 1``).

        Computed from the field's parts, so the sign is exact even where a blend
        rounds to a constant. ``+inf`` into obstacles, cut-off cells and off the
        grid; ``−inf`` out of an obstacle into a free cell.
        """
        self._require()
        assert self._cls is not None and self._packed is not None
        here = self._cell(cell)
        status = self._cls.status
        strides = self.grid.strides
        c = sum(i * s for i, s in zip(here, strides, strict=True))
        inside = status[c] in (CellStatus.FREE, CellStatus.GOAL)
        out = {}
        for step in steps(self.grid.ndim, diagonal):
            nb = tuple(i + d for i, d in zip(here, step, strict=True))
            if any(not 0 <= i < n for i, n in zip(nb, self.grid.cells, strict=True)):
                out[step] = np.inf
                continue
            j = sum(i * s for i, s in zip(nb, strides, strict=True))
            if status[j] not in (CellStatus.FREE, CellStatus.GOAL):
                out[step] = np.inf
            elif not inside:
                out[step] = -np.inf
            else:
                out[step] = float(delta_phi(*self._packed, c, j))
        return out

    def node_gradient(self, cell: tuple[int, ...]) -> np.ndarray:
        """Thesis 4.2.5's central-difference ``∇φ`` at a cell centre (one-sided at walls)."""
        return node_gradient(self.deltas(cell), self.grid.spacing)

    def candidate_moves(
        self, cell: tuple[int, ...], diagonal: bool = False
    ) -> tuple[CandidateMove, ...]:
        """The moves from ``cell`` to its neighbours with their exact ``Δφ``, best first."""
        here = self._cell(cell)
        return candidate_moves(here, self.deltas(here, diagonal), self.grid.spacing)

    def candidate_moves_at(
        self, x: np.ndarray, diagonal: bool = False
    ) -> tuple[CandidateMove, ...]:
        """:meth:`candidate_moves` from the cell holding configuration ``x``."""
        return self.candidate_moves(self.grid.cell_of(x), diagonal)

    def _cell(self, cell: tuple[int, ...]) -> tuple[int, ...]:
        idx = tuple(int(i) for i in cell)
        if len(idx) != self.grid.ndim or any(
            not 0 <= i < n for i, n in zip(idx, self.grid.cells, strict=False)
        ):
            raise ParameterError(f"cell {idx} is not on the {self.grid.shape} grid")
        return idx

    @property
    def has_goals(self) -> bool:
        """Whether the current masks leave any goal cell (a goal inside an obstacle is none)."""
        return self._cls is not None and self._any_goal

    def reachability(self, x: np.ndarray) -> Reachability:
        """Whether a goal can be reached from ``x``, with the reason when it cannot."""
        if self._cls is None:
            raise ParameterError("the field has no masks yet")
        x = np.asarray(x, dtype=float)
        if not self.grid.contains(x):
            return Reachability(
                reachable=False, reason="the configuration is off the grid", cell=None, status=None
            )
        cell = self.grid.cell_of(x)
        st = CellStatus(int(self.status[cell]))
        if not self._any_goal:
            reason: str | None = "the goal set is empty"
        elif st == CellStatus.OBSTACLE:
            reason = "the configuration is inside an obstacle"
        elif st == CellStatus.UNREACHABLE:
            reason = "no goal can be reached: the free region holding this cell has no goal"
        else:
            reason = None
        return Reachability(reachable=reason is None, reason=reason, cell=cell, status=st)

    def __repr__(self) -> str:
        cells = "×".join(str(c) for c in self.grid.cells)
        state = "relaxed" if self._m is not None else "unrelaxed"
        return f"HarmonicField({cells}, k={self.settings.boundary_k:g}, {state})"
