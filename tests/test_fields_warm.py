"""Warm-started re-relaxation: same field as a cold solve, and cheaper after a small change."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.fields import HarmonicField, RelaxSettings, check_completeness
from cbdsl.fields.scenarios import base_boxes, spiral_maze


def _field(scenario, **kw) -> HarmonicField:
    field = HarmonicField(scenario.grid, RelaxSettings(**kw))
    field.set_masks(scenario.obstacles, scenario.goals)
    assert field.relax(warm=False).complete
    return field


def _relative_difference(a: HarmonicField, b: HarmonicField) -> float:
    la, lb = np.asarray(a.log_values), np.asarray(b.log_values)
    finite = np.isfinite(la)
    assert np.array_equal(finite, np.isfinite(lb))
    return float(np.max(np.abs(la[finite] - lb[finite])))


@pytest.mark.parametrize("k", [1.0, 0.5], ids=["dirichlet", "blend"])
def test_warm_after_a_shift_equals_a_cold_solve(k) -> None:
    scenario = base_boxes()
    moved = scenario.shifted(axis=1, by=1)
    warm = _field(scenario, boundary_k=k, tol=1e-9)
    warm.set_masks(moved.obstacles, moved.goals)
    report = warm.relax(warm=True)
    assert report.warm and report.converged and report.complete
    cold = _field(moved, boundary_k=k, tol=1e-9)
    # the error is within the problem's condition number (≲ 10³) times tol of the truth
    assert _relative_difference(warm, cold) < 1e-6
    assert check_completeness(warm).complete


def test_unchanged_masks_need_no_relaxation() -> None:
    field = _field(base_boxes())
    report = field.relax(warm=True)
    assert report.warm and report.sweeps == 1  # one sweep confirms the residual


def test_a_moved_obstacle_costs_fewer_sweeps_warm_than_cold() -> None:
    scenario = base_boxes()
    moved = scenario.obstacles.copy()
    moved[5:15, 30:35] = False
    moved[6:16, 31:36] = True  # one box moves by one cell diagonally
    field = _field(scenario)
    field.set_masks(moved, scenario.goals)
    warm = field.relax(warm=True)
    cold = HarmonicField(scenario.grid)
    cold.set_masks(moved, scenario.goals)
    cold_report = cold.relax(warm=False)
    assert warm.complete and cold_report.complete
    assert warm.sweeps < 0.75 * cold_report.sweeps


def test_warm_start_on_the_wide_range_path() -> None:
    scenario = spiral_maze(49)
    field = _field(scenario)
    goals = np.zeros_like(scenario.goals)
    centre = tuple(int(i) for i in np.argwhere(scenario.goals)[0])
    # move the goal one step back along the corridor
    for d in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        nb = (centre[0] + d[0], centre[1] + d[1])
        if not scenario.obstacles[nb]:
            goals[nb] = True
            break
    field.set_masks(scenario.obstacles, goals)
    report = field.relax(warm=True)
    assert report.warm and report.extended and report.complete
    cold = HarmonicField(scenario.grid)
    cold.set_masks(scenario.obstacles, goals)
    cold.relax(warm=False)
    assert _relative_difference(field, cold) < 1e-5


def test_cells_that_change_status_are_reset() -> None:
    scenario = base_boxes()
    field = _field(scenario)
    walled = scenario.obstacles.copy()
    walled[:, 24] = True  # a wall: the left half loses its way to the goal
    field.set_masks(walled, scenario.goals)
    report = field.relax(warm=True)
    assert report.complete
    values = np.asarray(field.values)
    assert np.all(values[:, :24] == 0.0)  # cut off: held at the obstacle value
    assert np.all(values[:, 24] == 0.0)
