"""Anytime relaxation: complete after a mask change, then refined towards ``tol`` in chunks."""

from __future__ import annotations

import numpy as np
import pytest
from field_grids import unit_grid
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.errors import ParameterError
from cbdsl.fields import HarmonicField, RelaxSettings, check_completeness
from cbdsl.fields.scenarios import arm_boxes, base_boxes, spiral_maze


@st.composite
def changes(draw):
    """A random map, and the same map with its obstacles shifted and a few cells flipped."""
    ndim = draw(st.sampled_from([2, 3]))
    shape = tuple(draw(st.integers(4, 14 if ndim == 2 else 7)) for _ in range(ndim))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    density = draw(st.sampled_from([0.0, 0.1, 0.25, 0.35]))
    obstacles = rng.random(shape) < density
    goals = np.zeros(shape, bool)
    goals[tuple(int(rng.integers(0, s)) for s in shape)] = True
    axis = int(rng.integers(0, ndim))
    moved = np.roll(obstacles, int(rng.choice([-1, 1])), axis=axis)
    moved ^= rng.random(shape) < draw(st.sampled_from([0.0, 0.02, 0.1]))
    new_goals = np.roll(goals, int(rng.integers(-1, 2)), axis=axis)
    k = draw(st.sampled_from([1.0, 0.5]))
    return obstacles, goals, moved, new_goals, k


@settings(max_examples=60)
@given(changes())
def test_an_anytime_relaxation_after_a_mask_change_is_complete(change) -> None:
    obstacles, goals, moved, new_goals, k = change
    field = HarmonicField(unit_grid(obstacles.shape), RelaxSettings(boundary_k=k))
    field.set_masks(obstacles, goals)
    field.relax(warm=False)
    field.set_masks(moved, new_goals)
    report = field.relax(warm=True, until="complete")
    oracle = check_completeness(field)
    if not field.has_goals:
        assert not report.complete
        return
    assert report.complete and oracle.complete, report.reason
    assert report.stuck == oracle.stuck == 0
    # honest: a field that did not reach tol can be refined, one that did cannot
    assert field.refinable == (not report.converged)
    while field.refinable:
        assert field.refine(3).complete
    final = field.relax(warm=True)
    assert final.converged and final.complete


def _shifted_arm() -> tuple[HarmonicField, object]:
    arm = arm_boxes()
    field = HarmonicField(arm.grid)
    field.set_masks(arm.obstacles, arm.goals)
    assert field.relax(warm=False).converged
    return field, arm.shifted(axis=0, by=1)


def test_the_arm_field_is_complete_one_sweep_after_a_one_cell_shift() -> None:
    field, moved = _shifted_arm()
    field.set_masks(moved.obstacles, moved.goals)
    report = field.relax(warm=True, until="complete")
    assert report.complete and not report.converged
    assert report.sweeps == 1
    assert report.residual > field.settings.tol
    assert "refine" in report.reason
    assert check_completeness(field).complete


def _two_shifted_fields(sc, k: float) -> tuple[HarmonicField, HarmonicField]:
    """Two identical fields relaxed cold on ``sc``, then given its one-cell shift."""
    moved = sc.shifted(axis=0, by=1)
    fields = []
    for _ in range(2):
        f = HarmonicField(sc.grid, RelaxSettings(boundary_k=k))
        f.set_masks(sc.obstacles, sc.goals)
        f.relax(warm=False)
        f.set_masks(moved.obstacles, moved.goals)
        fields.append(f)
    return fields[0], fields[1]


@pytest.mark.parametrize(
    "scenario, k",
    [(base_boxes, 1.0), (base_boxes, 0.5), (base_boxes, 0.0), (arm_boxes, 1.0)],
    ids=["base-dirichlet", "base-blend", "base-neumann", "arm"],
)
def test_refining_in_chunks_takes_the_uninterrupted_sweeps_bit_for_bit(scenario, k) -> None:
    chunked, whole = _two_shifted_fields(scenario(), k)
    first = chunked.relax(warm=True, until="complete")
    sweeps = first.sweeps
    while chunked.refinable:
        rep = chunked.refine(7)
        assert rep.complete  # past 7 sweeps only if the field was not complete after them
        sweeps += rep.sweeps
    one = whole.relax(warm=True)
    assert one.converged and one.complete
    assert sweeps == one.sweeps
    assert np.array_equal(chunked.values, whole.values)
    done = chunked.refine(5)
    assert done.sweeps == 0 and done.converged and done.complete


def _relative_difference(a: HarmonicField, b: HarmonicField) -> float:
    la, lb = np.asarray(a.log_values), np.asarray(b.log_values)
    finite = np.isfinite(la)
    assert np.array_equal(finite, np.isfinite(lb))
    return float(np.max(np.abs(la[finite] - lb[finite])))


def test_a_refined_anytime_field_matches_a_cold_relaxation() -> None:
    field, moved = _shifted_arm()
    field.set_masks(moved.obstacles, moved.goals)
    field.relax(warm=True, until="complete")
    while field.refinable:
        field.refine(16)
    cold = HarmonicField(moved.grid)
    cold.set_masks(moved.obstacles, moved.goals)
    assert cold.relax(warm=False).converged
    # both within the problem's condition number times tol of the exact solution
    assert _relative_difference(field, cold) < 1e-6


def test_anytime_on_the_wide_range_path() -> None:
    maze = spiral_maze(49)
    field = HarmonicField(maze.grid)
    field.set_masks(maze.obstacles, maze.goals)
    assert field.relax(warm=False).extended
    obstacles = maze.obstacles.copy()
    free = np.argwhere(~obstacles & ~maze.goals)
    obstacles[tuple(free[-1])] = True  # close the far end of the corridor by one cell
    field.set_masks(obstacles, maze.goals)
    report = field.relax(warm=True, until="complete")
    assert report.extended and report.complete
    assert check_completeness(field).complete
    while field.refinable:
        assert field.refine(2).complete
    cold = HarmonicField(maze.grid)
    cold.set_masks(obstacles, maze.goals)
    cold.relax(warm=False)
    assert _relative_difference(field, cold) < 1e-5


def test_a_bounded_relaxation_is_continued_by_refine() -> None:
    sc = base_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    report = field.relax(warm=False, max_sweeps=5)
    assert report.sweeps == 5 and not report.converged
    assert field.refinable
    # refine's bound, then at least until complete
    rep = field.refine(1)
    assert rep.sweeps >= 1 and rep.complete
    while field.refinable:
        field.refine(50)
    assert field.relax(warm=True).sweeps == 1


def test_the_arguments_are_checked() -> None:
    sc = base_boxes()
    field = HarmonicField(sc.grid)
    with pytest.raises(ParameterError):
        field.relax()  # no masks
    field.set_masks(sc.obstacles, sc.goals)
    with pytest.raises(ParameterError, match="relax the field"):
        field.refine(4)
    with pytest.raises(ParameterError, match="until"):
        field.relax(until="settled")
    with pytest.raises(ParameterError, match="max_sweeps"):
        field.relax(max_sweeps=0)
    field.relax()
    with pytest.raises(ParameterError, match="max_sweeps"):
        field.refine(0)


def test_an_empty_goal_set_is_reported_whatever_the_mode() -> None:
    sc = base_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, np.zeros_like(sc.goals))
    report = field.relax(until="complete")
    assert not report.complete and "empty" in report.reason
    assert not field.refinable
    assert field.refine(3).sweeps == 0


@pytest.mark.parametrize("k", [1.0, 0.5], ids=["dirichlet", "blend"])
def test_refine_keeps_the_last_complete_values_and_its_budget(k: float) -> None:
    """Between two complete states the refined base field is incomplete for a while
    (measured: some 40 sweeps after a one-cell shift): the field shows its last
    complete values meanwhile, and no call sweeps more than it was given."""
    field, whole = _two_shifted_fields(base_boxes(), k)
    first = field.relax(warm=True, until="complete")
    assert first.complete
    kept = calls = 0
    while field.refinable:
        before = np.array(field.values)
        rep = field.refine(4)
        calls += 1
        assert 1 <= rep.sweeps <= 4
        assert rep.complete and check_completeness(field).complete
        if rep.reason and rep.reason.startswith("refining"):
            kept += 1
            assert np.array_equal(np.asarray(field.values), before)  # the last complete ones
        assert calls < 10_000
    if k == 1.0:
        assert kept > 0  # the path is taken on this map
    assert whole.relax(warm=True).converged
    assert np.array_equal(np.asarray(field.values), np.asarray(whole.values))


def test_a_relaxation_out_of_sweeps_says_so_rather_than_promise_a_refine() -> None:
    sc = base_boxes()
    field = HarmonicField(sc.grid, RelaxSettings(boundary_k=0.5, max_sweeps=20))
    field.set_masks(sc.obstacles, sc.goals)
    report = field.relax(warm=False)
    assert not report.converged and not field.refinable
    assert report.reason.startswith("not settled within max_sweeps = 20")
    assert field.refine(5).sweeps == 0
