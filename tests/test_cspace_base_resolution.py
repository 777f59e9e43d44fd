"""The base grid's resolution: the robot's grid where it resolves the way, finer where not."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.cspace.base_resolution import SCALES, choose_base_map, corridor_cells, resolves
from cbdsl.world import Obstacle, StartState, World
from cbdsl.world.targets import BaseTarget

RADIUS, HEIGHT = 0.26, 0.215


def _door_world(door: float) -> World:
    """A wall across x = 5 m of a 10 m × 10 m world, with one door ``door`` [m] wide."""
    lo, hi = 5.0 - door / 2, 5.0 + door / 2
    return World(
        obstacles={
            "south": Obstacle(box=((4.9, 0.0), (5.1, lo)), z=(0.0, 2.0)),
            "north": Obstacle(box=((4.9, hi), (5.1, 10.0)), z=(0.0, 2.0)),
        },
        targets={"B": BaseTarget(base=(8.0, 5.0))},
        start=StartState(base=(2.0, 5.0)),
    )


@given(st.integers(3, 12), st.integers(3, 12), st.integers(0, 2**32 - 1))
def test_a_corridor_cell_is_a_free_cell_with_four_free_neighbours(nx, ny, seed) -> None:
    free = np.random.default_rng(seed).random((nx, ny)) < 0.7
    inner = corridor_cells(free)
    for i in range(nx):
        for j in range(ny):
            around = [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)]
            want = free[i, j] and all(0 <= a < nx and 0 <= b < ny and free[a, b] for a, b in around)
            assert inner[i, j] == want


def test_an_open_world_keeps_the_robots_grid() -> None:
    world = _door_world(4.0)
    chosen = choose_base_map(world, RADIUS, HEIGHT, (49, 49))
    assert chosen.bmap.grid.cells == (49, 49) and not chosen.refined
    assert chosen.resolved == ("B",) and chosen.coarse_unresolved == ()


def test_a_door_the_robots_grid_leaves_one_cell_wide_is_resolved_on_a_finer_grid() -> None:
    # 2r + 0.28 m: a 0.28 m free corridor, one or two cell centres at 0.204 m
    world = _door_world(2 * RADIUS + 0.28)
    coarse = choose_base_map(world, RADIUS, HEIGHT, (49, 49))
    assert coarse.refined and coarse.coarse_unresolved == ("B",) and coarse.resolved == ("B",)
    assert coarse.bmap.grid.cells[0] > 49
    start, goal = np.array([2.0, 5.0]), np.array([8.0, 5.0])
    assert resolves(coarse.bmap, start, goal)
    # the coarsest such grid: every coarser candidate leaves the door unresolved
    from cbdsl.cspace.base import map_base

    for scale in SCALES:
        cells = tuple(int(np.ceil(49 * scale - 1e-9)) for _ in range(2))
        if cells[0] >= coarse.bmap.grid.cells[0]:
            break
        assert not resolves(map_base(world, RADIUS, HEIGHT, cells), start, goal)


def test_a_door_narrower_than_the_robot_is_never_resolved() -> None:
    world = _door_world(2 * RADIUS - 0.05)
    chosen = choose_base_map(world, RADIUS, HEIGHT, (49, 49))
    assert chosen.unresolved == ("B",) and chosen.resolved == ()
    assert not chosen.refined  # nothing finer resolves more: the coarser grid stays
