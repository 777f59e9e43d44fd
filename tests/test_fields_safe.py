"""The safe region, and the neutral potential of an H controller with no goal."""

from __future__ import annotations

import numpy as np
import pytest

from cbdsl.errors import ParameterError
from cbdsl.fields import CellStatus, GridSpec, HarmonicField, clearance, safe_region
from cbdsl.fields.scenarios import base_boxes


def test_clearance_counts_chebyshev_cells_to_obstacles_and_the_edge() -> None:
    obstacles = np.zeros((7, 9), bool)
    obstacles[3, 4] = True
    c = clearance(obstacles)
    assert c[3, 4] == 0
    assert c[0, 0] == 1 and c[6, 8] == 1  # the grid's edge
    assert c[2, 3] == 1 and c[2, 4] == 1  # touching the obstacle, diagonally too
    assert c[1, 1] == 2 and c[3, 1] == 2
    assert c.max() == 2


def test_safe_region_and_its_fallback() -> None:
    obstacles = np.zeros((11, 11), bool)
    assert safe_region(obstacles, 3).sum() == 49  # two cells in from the edge: 7 × 7
    assert safe_region(obstacles, 99).sum() == 1  # only the centre cell has clearance 6
    assert not safe_region(np.ones((4, 4), bool), 1).any()
    with pytest.raises(ParameterError):
        safe_region(obstacles, 0)


def test_goal_less_field_is_neutral_in_the_safe_region_and_rises_toward_obstacles() -> None:
    scenario = base_boxes()
    goals = safe_region(scenario.obstacles, 3)
    field = HarmonicField(scenario.grid)
    field.set_masks(scenario.obstacles, goals)
    report = field.relax()
    assert report.complete
    phi = np.asarray(field.phi_values)
    assert np.all(phi[goals] == 0.0)  # neutral: flat wherever clearance ≥ 3
    free = np.asarray(field.status) == CellStatus.FREE
    assert np.all(phi[free] > 0)
    c = clearance(scenario.obstacles)
    # closer to an obstacle is higher, on average, at every clearance level
    means = [phi[free & (c == k)].mean() for k in (1, 2)]
    assert means[0] > means[1]
    # from any cell near an obstacle, descent leads back into the safe region
    cell = (20, 12)  # next to the boxes
    for _ in range(100):
        if field.status[cell] == CellStatus.GOAL:
            break
        cell = field.candidate_moves(cell)[0].cell
    assert goals[cell]


def test_safe_region_in_five_dimensions() -> None:
    grid = GridSpec(cells=(8, 6, 6, 6, 4), lower=(0.0,) * 5, upper=(1.0,) * 5)
    obstacles = np.zeros(grid.shape, bool)
    obstacles[3:5, 2:4, :, :, :] = True
    goals = safe_region(obstacles, 2)
    assert goals.any()
    field = HarmonicField(grid)
    field.set_masks(obstacles, goals)
    assert field.relax().complete
