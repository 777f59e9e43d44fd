"""The fine-grid shortest path of a disc: collision-free, never shorter than the straight line."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.scenarios.shortest import clearance_grid, shortest_path
from cbdsl.world import World

R = 0.26  # the thesis robot's swing radius [m]


def _world(obstacles: dict, size: float = 4.0) -> World:
    return World(
        bounds={"x": (0.0, size), "y": (0.0, size), "z": (0.0, 2.0)},
        obstacles=obstacles,
        start={"base": (0.05, 0.05)},  # outside every generated box
    )


def _samples(points: np.ndarray, step: float = 0.005) -> np.ndarray:
    out = [points[0]]
    for a, b in itertools.pairwise(points):
        n = max(2, int(np.linalg.norm(b - a) / step) + 1)
        out.extend(a + np.linspace(0, 1, n)[1:, None] * (b - a))
    return np.array(out)


def test_open_world_path_is_the_straight_line() -> None:
    grid = clearance_grid(_world({}), base_height=0.2)
    a, b = (0.6, 0.7), (3.3, 2.9)
    sp = shortest_path(grid, R, a, b)
    straight = math.dist(a, b)
    assert sp.length is not None
    assert straight <= sp.length <= straight * 1.005
    assert sp.grid_length >= sp.length  # string pulling never lengthens the cell path


def test_door_narrower_than_the_disc_has_no_path_and_a_wider_one_has() -> None:
    def walls(width: float) -> dict:
        lo, hi = 2.0 - width / 2, 2.0 + width / 2
        return {
            "south": {"box": ((1.9, 0.0), (2.1, lo)), "z": (0.0, 2.0)},
            "north": {"box": ((1.9, hi), (2.1, 4.0)), "z": (0.0, 2.0)},
        }

    a, b = (0.8, 0.8), (3.2, 0.8)
    narrow = clearance_grid(_world(walls(2 * R - 0.02)), base_height=0.2)
    assert shortest_path(narrow, R, a, b).length is None
    wide = clearance_grid(_world(walls(2 * R + 0.28)), base_height=0.2)
    sp = shortest_path(wide, R, a, b)
    # the centre crosses x = 2 within the door less the radius: |y − 2| <= 0.14
    via = (2.0, 2.0 - 0.14)
    lower = math.dist(a, via) + math.dist(via, b)
    assert sp.length is not None and lower - 1e-9 <= sp.length <= 1.05 * lower


def test_a_shelf_above_the_base_is_no_obstacle() -> None:
    shelf = {"shelf": {"box": ((1.5, 0.0), (2.5, 4.0)), "z": (0.5, 0.8)}}
    grid = clearance_grid(_world(shelf), base_height=0.3)
    assert shortest_path(grid, R, (0.6, 2.0), (3.4, 2.0)).length is not None
    blocked = clearance_grid(_world(shelf), base_height=0.6)
    assert shortest_path(blocked, R, (0.6, 2.0), (3.4, 2.0)).length is None


boxes = st.lists(
    st.tuples(st.floats(0.8, 3.2), st.floats(0.8, 3.2), st.floats(0.1, 0.6), st.floats(0.1, 0.6)),
    min_size=1,
    max_size=4,
)


@settings(max_examples=12)
@given(boxes)
def test_every_path_is_collision_free_and_no_shorter_than_straight(spec) -> None:
    obstacles = {
        f"b{k}": {"box": ((x - w, y - h), (x + w, y + h)), "z": (0.0, 1.0)}
        for k, (x, y, w, h) in enumerate(spec)
    }
    world = _world(obstacles)
    grid = clearance_grid(world, base_height=0.2)
    a, b = (0.3, 0.3), (3.7, 3.7)
    sp = shortest_path(grid, R, a, b)
    if sp.length is None:
        return
    assert sp.length >= math.dist(a, b) - 1e-9
    pts = _samples(sp.points)
    assert (grid.at(pts) > R).all()
    # the clearance grid is exact at cell centres: check it against the obstacles directly
    from cbdsl.geometry.polygon import distance

    centres = np.array([grid.centre(*grid.index(p)) for p in pts[::20]])
    exact = np.min([distance(ob.footprint, centres) for ob in world.obstacles.values()], axis=0)
    assert np.allclose(np.minimum(exact, grid.at(centres)), grid.at(centres))
