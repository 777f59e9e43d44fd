"""The hard cases: the spiral maze, long narrow corridors, the full 5-D arm grid, failures.

Along a corridor one cell wide every cell has two free neighbours and two walls,
so the exact discrete potential satisfies ``2n·Vᵢ = Vᵢ₋₁ + Vᵢ₊₁`` from the goal
to the dead end (``2n·V = V_prev`` there). Its ratios ``rᵢ = Vᵢ/Vᵢ₋₁`` follow
from the dead end backwards, ``rᵢ = 1/(2n − rᵢ₊₁)``, a stable recursion, and
``ln Vᵢ = Σ ln rⱼ``: an exact reference far below float64's range (the 49 × 49
maze reaches ``V ≈ 10⁻⁷¹³``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from field_grids import unit_grid

from cbdsl.fields import (
    CellStatus,
    HarmonicField,
    RelaxSettings,
    check_completeness,
)
from cbdsl.fields.scenarios import arm_boxes, base_boxes, corridor, serpentine, spiral_maze


def _path(scenario) -> list[tuple[int, ...]]:
    """The corridor's cells from the goal to the dead end (each has ≤ 2 free neighbours)."""
    free = ~scenario.obstacles
    goal = tuple(int(i) for i in np.argwhere(scenario.goals)[0])
    path = [goal]
    seen = {goal}
    while True:
        here = path[-1]
        nxt = None
        for axis in range(free.ndim):
            for d in (-1, 1):
                nb = list(here)
                nb[axis] += d
                nb = tuple(nb)
                inside = all(0 <= i < s for i, s in zip(nb, free.shape, strict=True))
                if inside and free[nb] and nb not in seen:
                    nxt = nb
        if nxt is None:
            return path
        seen.add(nxt)
        path.append(nxt)


def _exact_log_values(length: int, ndim: int) -> np.ndarray:
    """``ln V`` along a 1-cell corridor of ``length`` cells after the goal (goal excluded)."""
    r = np.empty(length)
    r[-1] = 1.0 / (2 * ndim)
    for i in range(length - 2, -1, -1):
        r[i] = 1.0 / (2 * ndim - r[i + 1])
    return np.cumsum(np.log(r))


def _relaxed(scenario, **settings):
    field = HarmonicField(scenario.grid, RelaxSettings(**settings))
    field.set_masks(scenario.obstacles, scenario.goals)
    return field, field.relax()


@pytest.mark.parametrize(
    "scenario",
    [spiral_maze(49), serpentine(49, 1), corridor(1000, 1)],
    ids=["spiral maze 49", "serpentine 49", "corridor 1000"],
)
def test_one_cell_corridors_are_complete_and_exact_beyond_float64(scenario) -> None:
    field, report = _relaxed(scenario, tol=1e-9)
    assert report.converged and report.complete, report.reason
    assert report.extended  # the values are far below float64's range
    oracle = check_completeness(field)
    assert oracle.complete and oracle.stuck == 0
    path = _path(scenario)
    assert oracle.longest_descent == len(path) - 1
    logs = np.asarray(field.log_values)
    mine = np.array([logs[c] for c in path[1:]])
    exact = _exact_log_values(len(path) - 1, scenario.grid.ndim)
    assert exact[-1] < -1000  # e.g. the maze's far end, V ≈ 10⁻⁷¹³
    # relative accuracy of V everywhere, tiny values included: |Δ ln V| ≈ |ΔV|/V
    assert np.max(np.abs(mine - exact)) < 1e-8
    # with the default tolerance, to about the tolerance
    default, _ = _relaxed(scenario)
    logs = np.asarray(default.log_values)
    assert np.max(np.abs(np.array([logs[c] for c in path[1:]]) - exact)) < 1e-6
    # and φ still strictly descends along the corridor toward the goal
    phi = np.asarray(field.phi_values)
    assert np.all(np.diff([phi[c] for c in path]) > 0)


@pytest.mark.parametrize("width", [2, 3, 5])
def test_wide_corridors_are_complete(width) -> None:
    for scenario in (corridor(600, width), serpentine(49, width)):
        field, report = _relaxed(scenario)
        assert report.converged and report.complete, (scenario.name, report.reason)
        assert check_completeness(field).complete


def test_spiral_maze_start_descends_to_the_goal_by_gradient() -> None:
    scenario = spiral_maze(49)
    field, _ = _relaxed(scenario)
    cell = scenario.start
    for _ in range(2000):
        if field.status[cell] == CellStatus.GOAL:
            break
        cell = field.candidate_moves(cell)[0].cell
    assert field.status[cell] == CellStatus.GOAL


def test_base_grid_with_boxes_is_complete() -> None:
    scenario = base_boxes()
    field, report = _relaxed(scenario)
    assert report.converged and report.complete and report.method == "red-black"
    assert not report.extended
    oracle = check_completeness(field)
    assert oracle.complete and oracle.reachable == 49 * 49 - 340 - 4


def test_full_arm_grid_with_box_obstacles_is_complete() -> None:
    scenario = arm_boxes()
    field, report = _relaxed(scenario)
    assert report.converged and report.complete, report.reason
    oracle = check_completeness(field)
    assert oracle.cells == 32 * 16 * 16 * 16 * 8
    assert oracle.complete and oracle.stuck == 0 and oracle.descent_reaches_goal
    # the trap: held near U = 1, a third of these cells would be within 1e-8 of 1
    u = np.asarray(field.u_values)[np.asarray(field.status) == CellStatus.FREE]
    assert np.mean(u > 1 - 1e-8) > 0.2
    v = np.asarray(field.values)[np.asarray(field.status) == CellStatus.FREE]
    assert v.min() > 0 and np.isfinite(np.log(v)).all()


def test_an_empty_goal_set_fails_quickly_with_a_reason() -> None:
    field = HarmonicField(unit_grid((40, 40)))
    obstacles = np.zeros((40, 40), bool)
    field.set_masks(obstacles, np.zeros((40, 40), bool))
    report = field.relax()
    assert not report.complete and report.sweeps == 0  # no relaxation loop runs at all
    assert report.reason == "the goal set is empty"
    r = field.reachability(np.array([0.5, 0.5]))
    assert not r.reachable and r.reason == "the goal set is empty"
    assert math.isinf(field.potential(np.array([0.5, 0.5])))


def test_goals_inside_obstacles_are_reported() -> None:
    field = HarmonicField(unit_grid((10, 10)))
    obstacles = np.zeros((10, 10), bool)
    obstacles[3:6, 3:6] = True
    goals = np.zeros((10, 10), bool)
    goals[4, 4] = True
    field.set_masks(obstacles, goals)
    report = field.relax()
    assert not report.complete and "inside an obstacle" in (report.reason or "")


def test_unreachable_goal_and_start_in_obstacle_are_reported() -> None:
    field = HarmonicField(unit_grid((20, 20)))
    obstacles = np.zeros((20, 20), bool)
    obstacles[:, 10] = True  # a wall cutting the grid in two
    goals = np.zeros((20, 20), bool)
    goals[5, 2] = True
    field.set_masks(obstacles, goals)
    report = field.relax()
    assert report.complete  # complete where a goal can be reached
    cut_off = field.reachability(np.array([0.5, 0.9]))
    assert not cut_off.reachable and "no goal can be reached" in (cut_off.reason or "")
    assert cut_off.status == CellStatus.UNREACHABLE
    wall = field.reachability(np.array([0.5, 10.5 / 20]))
    assert not wall.reachable and "inside an obstacle" in (wall.reason or "")
    off = field.reachability(np.array([1.5, 0.5]))
    assert not off.reachable and "off the grid" in (off.reason or "")
    ok = field.reachability(np.array([0.1, 0.1]))
    assert ok.reachable and ok.reason is None
    # the cut-off side is held at the obstacle value: infinite potential, no moves
    assert math.isinf(field.potential(np.array([0.5, 0.9])))
    assert np.all(np.asarray(field.values)[:, 11:] == 0.0)


def test_pure_neumann_in_a_walled_region_is_reported_flat() -> None:
    obstacles = np.zeros((12, 12), bool)
    obstacles[2, 2:9] = obstacles[8, 2:9] = True
    obstacles[2:9, 2] = obstacles[2:9, 8] = True
    goals = np.zeros((12, 12), bool)
    goals[5, 5] = True
    field = HarmonicField(unit_grid((12, 12)), RelaxSettings(boundary_k=0.0))
    field.set_masks(obstacles, goals)
    report = field.relax()
    assert not report.complete and "walled in" in (report.reason or "")
    # any Dirichlet share restores strict descent inside the box
    blended = HarmonicField(unit_grid((12, 12)), RelaxSettings(boundary_k=0.3))
    blended.set_masks(obstacles, goals)
    assert blended.relax().complete


def test_every_loop_is_bounded_by_max_sweeps() -> None:
    scenario = base_boxes()
    _, report = _relaxed(scenario, max_sweeps=5)
    assert not report.converged and report.sweeps <= 5
    assert "max_sweeps" in (report.reason or "")
