"""Field work in pieces: relax_steps and refine_steps do what relax and refine do."""

from __future__ import annotations

import numpy as np
import pytest
from field_grids import unit_grid
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.fields import HarmonicField, RelaxSettings, check_completeness
from cbdsl.fields.field import CHECK_COST, REPORT_COST, STAGE_COST, finish
from cbdsl.fields.relax import SweepTimes, sweep_adaptively
from cbdsl.fields.scenarios import arm_boxes


@st.composite
def maps(draw):
    ndim = draw(st.sampled_from([2, 3]))
    shape = tuple(draw(st.integers(4, 12 if ndim == 2 else 7)) for _ in range(ndim))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    obstacles = rng.random(shape) < draw(st.sampled_from([0.0, 0.1, 0.3]))
    goals = np.zeros(shape, bool)
    goals[tuple(int(rng.integers(0, s)) for s in shape)] = True
    k = draw(st.sampled_from([1.0, 0.5]))
    return obstacles, goals, k, draw(st.sampled_from([1, 2, 3])), draw(st.sampled_from([1, 4]))


def _drain(steps) -> tuple[list[float], object]:
    """Every piece's announced cost, and the report."""
    costs = []
    while True:
        try:
            costs.append(next(steps))
        except StopIteration as done:
            return costs, done.value


@settings(max_examples=40)
@given(maps(), st.sampled_from(["complete", "converged"]), st.sampled_from([None, 1e-4]))
def test_relaxing_in_pieces_is_relaxing_at_once_bit_for_bit(case, until, tol) -> None:
    obstacles, goals, k, piece, first = case
    fields = [HarmonicField(unit_grid(obstacles.shape), RelaxSettings(boundary_k=k)) for _ in "ab"]
    for f in fields:
        f.set_masks(obstacles, goals)
    whole = finish(fields[0].relax_steps(until=until, tol=tol, first_check=first))
    costs, pieces = _drain(
        fields[1].relax_steps(until=until, tol=tol, slice_sweeps=piece, first_check=first)
    )
    assert pieces.model_dump(exclude={"seconds"}) == whole.model_dump(exclude={"seconds"})
    assert np.array_equal(fields[0].values, fields[1].values)
    if fields[1].has_goals:
        assert costs[0] == STAGE_COST and costs[-1] == REPORT_COST
        assert all(c <= piece or c in (STAGE_COST, CHECK_COST) for c in costs[1:-1])
        assert sum(c <= piece for c in costs) >= -(-whole.sweeps // piece)


def test_refining_in_pieces_shows_the_kept_values_until_checked() -> None:
    sc = arm_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    first = field.relax(warm=False, until="complete", tol=1e-4)
    assert first.complete and not first.converged and field.refinable
    shown = field.values.copy()
    steps = field.refine_steps(4)
    pieces = 0
    while True:
        try:
            cost = next(steps)
        except StopIteration as done:
            report = done.value
            break
        pieces += 1
        assert cost in (4.0, CHECK_COST, REPORT_COST) or cost < 4
        assert np.array_equal(field.values, shown)  # what a tick between pieces reads
    assert pieces > 2 and report.converged and report.complete
    assert check_completeness(field).complete and not field.refinable
    # the same sweeps as an uninterrupted relaxation to the same tolerance
    other = HarmonicField(sc.grid)
    other.set_masks(sc.obstacles, sc.goals)
    other.relax(warm=False, until="converged", tol=1e-4)
    assert np.array_equal(other.values, field.values)


def test_nothing_to_refine_is_no_piece() -> None:
    sc = arm_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    field.relax(warm=False, tol=1e-3)
    assert not field.refinable
    costs, report = _drain(field.refine_steps(4))
    assert costs == [] and report.sweeps == 0


@pytest.mark.parametrize("bad", [0, -1])
def test_a_piece_is_at_least_one_sweep(bad) -> None:
    from cbdsl.errors import ParameterError

    sc = arm_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    with pytest.raises(ParameterError):
        next(field.relax_steps(slice_sweeps=bad))


class _Clock:
    """Fake sweeps: parallel costs 1, serial 2; records the mode of each."""

    def __init__(self) -> None:
        self.now = 0.0
        self.modes: list[bool] = []

    def clock(self) -> float:
        return self.now

    def __call__(self, chunks: int) -> int:
        self.modes.append(chunks > 1)
        self.now += 1.0 if chunks > 1 else 2.0
        return 5


def test_sweep_timing_carried_over_chunks_probes_as_one_call_does() -> None:
    one = _Clock()
    sweep_adaptively(one, 8, 60, probe_every=24, clock=one.clock)
    chunked = _Clock()
    times = SweepTimes()
    for _ in range(15):
        sweep_adaptively(chunked, 8, 4, probe_every=24, clock=chunked.clock, times=times)
    assert chunked.modes == one.modes
    assert sum(not m for m in chunked.modes) == 3  # sweeps 2, 26, 50: not every chunk's 2nd


def test_the_checks_on_one_core_count_what_they_count_on_all() -> None:
    from cbdsl.fields import padded
    from cbdsl.fields.completeness import neighbourhood

    sc = arm_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    field.relax(warm=False, until="complete", max_sweeps=2)  # mid-relaxation: saddles
    (run,) = field._runs.values()
    layout = field._geom.layout
    steps = neighbourhood(sc.grid.ndim, sc.grid.strides)[0]
    both = [padded.stuck_cells(layout, *run.packed, steps, p) for p in (True, False)]
    assert both[0] == both[1]
    inv = 1.0 / (2 * sc.grid.ndim)
    res = [padded.max_relative_residual(layout, *run.packed, inv, False, p) for p in (True, False)]
    assert res[0] == res[1] > 0.0
