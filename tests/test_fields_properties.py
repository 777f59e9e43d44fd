"""Property tests over random obstacle maps: no local minima, descent reaches the goal.

For random 2-D and 3-D maps and goal sets and any boundary blend ``k`` the
relaxed field is complete: no free cell connected to a goal is a local minimum
of ``U`` (a local maximum of ``V``), and greedy descent from a random free cell,
walked here with the field's own ranked candidate moves, reaches a goal. The
one exception is the pure Neumann field (``k = 0``) on a component walled in
by obstacles, where the exact potential is flat; the relaxation says so.

The blend keeps the property because ``B = k·V_D + (1 − k)·V_N`` satisfies the
sub-mean-value inequality over a cell's non-obstacle neighbours (``docs/fields.md``);
that inequality is checked directly too.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

from cbdsl.fields import CellStatus, GridSpec, HarmonicField, RelaxSettings, check_completeness


@st.composite
def maps(draw, ndim: int):
    shape = tuple(draw(st.integers(3, 12 if ndim == 2 else 6)) for _ in range(ndim))
    seed = draw(st.integers(0, 2**32 - 1))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.4]))
    rng = np.random.default_rng(seed)
    obstacles = rng.random(shape) < density
    goals = np.zeros(shape, bool)
    for _ in range(draw(st.integers(1, 3))):
        goals[tuple(int(rng.integers(0, s)) for s in shape)] = True
    start = tuple(int(rng.integers(0, s)) for s in shape)
    return obstacles, goals, start


def _relaxed(obstacles, goals, k):
    n = obstacles.ndim
    grid = GridSpec(cells=obstacles.shape, lower=(0.0,) * n, upper=(1.0,) * n)
    field = HarmonicField(grid, RelaxSettings(boundary_k=k))
    field.set_masks(obstacles, goals)
    return field, field.relax()


def _stuck_cells(field: HarmonicField) -> int:
    """An oracle independent of the completeness kernels: free cells none of whose
    ``3ⁿ − 1`` neighbours has a strictly larger ``ln V`` (off the grid counts as none)."""
    log_v = np.asarray(field.log_values, dtype=float)
    free = np.asarray(field.status) == CellStatus.FREE
    padded = np.pad(log_v, 1, constant_values=-np.inf)
    centre = tuple(slice(1, n + 1) for n in log_v.shape)
    rises = np.zeros(log_v.shape, dtype=bool)
    for offset in itertools.product((-1, 0, 1), repeat=log_v.ndim):
        if any(offset):
            window = tuple(
                slice(1 + o, n + 1 + o) for o, n in zip(offset, log_v.shape, strict=True)
            )
            rises |= padded[window] > padded[centre]
    return int((free & ~rises).sum())


def _walk(field: HarmonicField, start: tuple[int, ...], limit: int) -> bool:
    """Greedy descent with the best candidate move; True if it reaches a goal."""
    cell = start
    for _ in range(limit):
        if field.status[cell] == CellStatus.GOAL:
            return True
        moves = field.candidate_moves(cell) or field.candidate_moves(cell, diagonal=True)
        down = [m for m in moves if m.delta < 0]
        if not down:
            down = [m for m in field.candidate_moves(cell, diagonal=True) if m.delta < 0]
        if not down:
            return False
        cell = down[0].cell
    return False


def _neumann_flat_spots_are_ties(field: HarmonicField) -> None:
    """Every cell a pure Neumann field is stuck at has a neighbour of equal value (a plateau)."""
    v = np.pad(np.asarray(field.values), 1)
    free = np.pad(np.asarray(field.status) == CellStatus.FREE, 1)
    best = np.zeros_like(v)
    for axis in range(v.ndim):
        for shift in (-1, 1):
            best = np.maximum(best, np.roll(v, shift, axis=axis))
    stuck = free & (best <= v)
    assert stuck.any()
    assert np.all(np.abs(best - v)[stuck] <= 1e-5 * v[stuck])


def _check(obstacles, goals, start, k) -> None:
    field, report = _relaxed(obstacles, goals, k)
    assert report.converged, report.reason
    if k == 0.0 and not report.complete:
        # the exact Neumann potential is flat in walled-in regions and dead ends
        assert report.reason is not None and "pure Neumann" in report.reason
        if "flat spots" in report.reason:
            _neumann_flat_spots_are_ties(field)
        return
    assert report.complete, report.reason
    oracle = check_completeness(field)
    assert oracle.complete or oracle.goals == 0
    assert oracle.stuck == 0
    assert _stuck_cells(field) == 0  # and by an oracle that shares no code with the field
    if field.status[start] == CellStatus.FREE:
        assert _walk(field, start, limit=obstacles.size + 1)


@given(maps(2), st.sampled_from([1.0, 0.5, 0.1, 0.0]))
def test_2d_fields_are_complete(case, k) -> None:
    obstacles, goals, start = case
    assume((goals & ~obstacles).any())
    _check(obstacles, goals, start, k)


@given(maps(3), st.sampled_from([1.0, 0.5, 0.1, 0.0]))
def test_3d_fields_are_complete(case, k) -> None:
    obstacles, goals, start = case
    assume((goals & ~obstacles).any())
    _check(obstacles, goals, start, k)


@given(maps(2), st.one_of(st.just(0.0), st.floats(1e-12, 1.0)))
def test_any_blend_is_sub_mean_value_and_reports_honestly(case, k) -> None:
    obstacles, goals, _ = case
    assume((goals & ~obstacles).any())
    field, report = _relaxed(obstacles, goals, k)
    assert report.converged
    # never silently incomplete: the report and an independent oracle agree, with a reason
    stuck = _stuck_cells(field)
    assert report.complete == (stuck == 0 and not (report.reason or "").count("walled"))
    assert (report.reason is None) == (report.complete and report.converged)
    if k >= 0.05:
        assert report.complete, report.reason
    # B(i) ≤ mean of B over the non-obstacle axis neighbours, boundary counted at 0
    v = np.pad(np.asarray(field.values), 1)  # the artificial boundary: V = 0
    free = np.pad(np.asarray(field.status) == CellStatus.FREE, 1)
    wall = np.pad(np.asarray(field.status) == CellStatus.OBSTACLE, 1)
    total = np.zeros_like(v)
    count = np.zeros_like(v)
    for axis in range(v.ndim):
        for shift in (-1, 1):
            nb_v = np.roll(v, shift, axis=axis)
            nb_wall = np.roll(wall, shift, axis=axis)
            total += np.where(nb_wall, 0.0, nb_v)
            count += np.where(nb_wall, 0.0, 1.0)
    mean = np.divide(total, count, out=np.zeros_like(total), where=count > 0)
    slack = 1e-5 * v  # the relaxation's relative tolerance, with margin
    assert np.all((v <= mean + slack)[free])


@given(maps(2))
def test_descent_steps_strictly_decrease_phi(case) -> None:
    obstacles, goals, start = case
    assume((goals & ~obstacles).any())
    field, _ = _relaxed(obstacles, goals, 1.0)
    phi = np.asarray(field.phi_values)
    cell = start
    if field.status[cell] != CellStatus.FREE:
        return
    last = math.inf
    for _ in range(obstacles.size):
        if field.status[cell] == CellStatus.GOAL:
            break
        assert phi[cell] < last
        last = phi[cell]
        cell = field.candidate_moves(cell, diagonal=True)[0].cell
    assert field.status[cell] == CellStatus.GOAL
