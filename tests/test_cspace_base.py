"""The base's C-space: obstacles grown by the footprint, the world's edges, goal cells."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from cbdsl.cspace import base_grid, base_obstacles, footprint_radius, map_base
from cbdsl.errors import BindingError, ParameterError
from cbdsl.geometry.polygon import distance as polygon_distance
from cbdsl.world import Obstacle, StartState, World, load_world

BASE_HEIGHT = 0.215
RADIUS = 0.26


def centres(grid) -> np.ndarray:
    cx = grid.lower[0] + (np.arange(grid.cells[0]) + 0.5) * grid.spacing[0]
    cy = grid.lower[1] + (np.arange(grid.cells[1]) + 0.5) * grid.spacing[1]
    return np.stack(np.meshgrid(cx, cy, indexing="ij"), axis=-1)


def reference_distance(world: World, points: np.ndarray, base_height: float) -> np.ndarray:
    """Distance [m] from points to the nearest base obstacle, by the NumPy polygon code."""
    d = np.full(points.shape[:-1], np.inf)
    for ob in world.base_obstacles(base_height).values():
        d = np.minimum(d, polygon_distance(ob.footprint, points))
    return d


def edge_distance(world: World, points: np.ndarray) -> np.ndarray:
    b = world.bounds
    x, y = points[..., 0], points[..., 1]
    return np.minimum.reduce([x - b.x[0], b.x[1] - x, y - b.y[0], b.y[1] - y])


@st.composite
def worlds(draw) -> World:
    obstacles = {}
    for n in range(draw(st.integers(1, 4))):
        x, y = draw(st.floats(0.5, 9.0)), draw(st.floats(0.5, 9.0))
        w, h = draw(st.floats(0.05, 2.0)), draw(st.floats(0.05, 2.0))
        if draw(st.booleans()):
            obstacles[f"o{n}"] = Obstacle(
                box=((x, y), (x + w, y + h)), z=(0.0, draw(st.floats(0.05, 2)))
            )
        else:
            obstacles[f"o{n}"] = Obstacle(
                polygon=((x, y), (x + w, y + 0.3 * h), (x + 0.4 * w, y + h)),
                z=(draw(st.sampled_from([0.0, 0.1, 0.5, 1.0])), 2.0),
            )
    return World(obstacles=obstacles, start=StartState(base=(9.99, 9.99)))


@given(worlds(), st.floats(0.0, 0.6), st.sampled_from([(49, 49), (30, 70), (97, 41)]))
def test_centre_mode_marks_exactly_the_cells_within_the_radius(world, radius, cells) -> None:
    grid = base_grid(world, cells)
    mask = base_obstacles(world, grid, radius, BASE_HEIGHT)
    c = centres(grid)
    d = np.minimum(reference_distance(world, c, BASE_HEIGHT), edge_distance(world, c))
    clear = np.abs(d - radius) > 1e-9  # ties may fall either way
    # free cells have their centre farther than the radius; marked ones within it
    assert np.all(d[~mask & clear] > radius)
    assert np.all(mask[(d <= radius) & clear])


@given(worlds(), st.floats(0.0, 0.6))
@settings(max_examples=40)
def test_conservative_mode_marks_every_cell_any_part_of_which_is_near(world, radius) -> None:
    grid = base_grid(world, (25, 25))
    loose = base_obstacles(world, grid, radius, BASE_HEIGHT)
    tight = base_obstacles(world, grid, radius, BASE_HEIGHT, conservative=True)
    assert np.all(tight[loose])  # it only adds cells
    # sample each cell on a 7 × 7 lattice including its edges
    h = grid.spacing
    u = np.linspace(-0.5, 0.5, 7)
    offsets = np.stack(np.meshgrid(u * h[0], u * h[1], indexing="ij"), axis=-1).reshape(-1, 2)
    samples = centres(grid)[:, :, None, :] + offsets[None, None]
    d = np.minimum(reference_distance(world, samples, BASE_HEIGHT), edge_distance(world, samples))
    near = d.min(axis=-1)
    assert np.all(tight[near < radius - 1e-9])  # a sampled point is within reach: marked
    lattice = float(np.hypot(*h)) / 12  # half the lattice diagonal
    assert np.all(near[tight] <= radius + lattice + 1e-9)  # marked: some point is near


def test_shelves_do_not_stop_the_base_and_walls_do() -> None:
    w = load_world("experiment2")
    m = map_base(w, RADIUS, BASE_HEIGHT)
    assert m.is_free((6.5, 6.0))  # under the shelf
    assert not m.is_free((5.0, 2.0))  # in the south wall
    assert not m.is_free((2.0, 4.1))  # on the crate
    assert not m.is_free((0.05, 5.0))  # at the world's edge
    taller = map_base(w, RADIUS, 0.4)  # a base taller than the shelf's underside
    assert not taller.is_free((6.5, 6.0))


def _component(mask: np.ndarray, m, xy) -> int:
    labels, _ = ndimage.label(~mask)
    return int(labels[m.cell_of(xy)])


@pytest.mark.parametrize("conservative", [False, True])
def test_the_experiment2_rooms_connect_through_the_door(conservative: bool) -> None:
    w = load_world("experiment2")
    m = map_base(w, RADIUS, BASE_HEIGHT, conservative=conservative)
    stops = [w.base_target(n).base for n in ("start", "pickup", "dropoff")]
    parts = {_component(m.obstacles, m, xy) for xy in stops}
    assert len(parts) == 1 and 0 not in parts
    # and the door is the only way: close it and the rooms part
    closed = m.obstacles.copy()
    closed[m.cell_of((5.0, 4.0))[0], :] = True
    assert _component(closed, m, stops[0]) != _component(closed, m, stops[2])


def test_experiment1_obstacle_leaves_room_on_both_sides() -> None:
    w = load_world("experiment1_obstacle")
    m = map_base(w, RADIUS, BASE_HEIGHT)
    assert not m.is_free((5.0, 3.0))
    assert m.is_free((5.0, 3.8)) and m.is_free((5.0, 2.2))
    assert _component(m.obstacles, m, (2.0, 3.0)) == _component(m.obstacles, m, (8.0, 3.0))


def test_the_thesis_grid() -> None:
    grid = base_grid(load_world("open"))
    assert grid.cells == (49, 49)
    assert grid.spacing == pytest.approx([10 / 49, 10 / 49])
    assert grid.spacing[0] == pytest.approx(0.204082, abs=1e-6)


def test_a_large_grid_matches_the_reference() -> None:
    w = load_world("experiment2")
    grid = base_grid(w, (1000, 1000))
    mask = base_obstacles(w, grid, RADIUS, BASE_HEIGHT)
    c = centres(grid)
    d = np.minimum(reference_distance(w, c, BASE_HEIGHT), edge_distance(w, c))
    clear = np.abs(d - RADIUS) > 1e-9
    assert np.array_equal(mask[clear], (d <= RADIUS)[clear])


def test_footprint_radius() -> None:
    assert footprint_radius(0.26) == 0.26
    # a 0.5 m × 0.3 m rectangle centred on the base sweeps its half diagonal
    rect = [[-0.25, -0.15], [0.25, -0.15], [0.25, 0.15], [-0.25, 0.15]]
    assert footprint_radius(rect) == pytest.approx(np.hypot(0.25, 0.15))
    # off-centre: the farthest vertex from the centre of rotation counts
    assert footprint_radius([[-0.1, -0.2], [0.5, -0.2], [0.5, 0.2], [-0.1, 0.2]]) == pytest.approx(
        np.hypot(0.5, 0.2)
    )
    for bad in (-0.1, float("nan"), [[0, 0], [1, 1]], [[0, 0], [1, 1], [1, 0], [0, 1]], [1, 2, 3]):
        with pytest.raises(ParameterError):
            footprint_radius(bad)


def test_bad_parameters_are_parameter_errors() -> None:
    w = load_world("open")
    grid = base_grid(w)
    with pytest.raises(ParameterError):
        base_obstacles(w, grid, -1.0, BASE_HEIGHT)
    with pytest.raises(ParameterError):
        base_obstacles(w, grid, RADIUS, 0.0)


# -- goals ---------------------------------------------------------------------------


def test_a_goal_is_the_cell_holding_the_target() -> None:
    w = load_world("experiment1")
    m = map_base(w, RADIUS, BASE_HEIGHT)
    goal = m.goal_mask("B")
    assert goal.sum() == 1 and goal[m.cell_of((8.0, 3.0))]
    assert m.grid.centre(m.cell_of((8.0, 3.0))) == pytest.approx(
        [8.0, 3.0], abs=m.grid.spacing[0] / 2
    )


@given(st.floats(0.3, 9.7), st.floats(0.3, 9.7), st.floats(0.0, 1.5))
@settings(max_examples=50)
def test_a_goal_with_tolerance_is_every_free_cell_within_it(x: float, y: float, tol: float) -> None:
    w = load_world("experiment2")
    m = map_base(w, RADIUS, BASE_HEIGHT)
    if not m.is_free((x, y)):
        with pytest.raises(BindingError):
            m.goal_mask((x, y), tolerance=tol)
        return
    goal = m.goal_mask((x, y), tolerance=tol)
    d = np.linalg.norm(centres(m.grid) - [x, y], axis=-1)
    expected = (d <= tol) & ~m.obstacles
    expected[m.cell_of((x, y))] = True
    assert np.array_equal(goal, expected)
    assert not np.any(goal & m.obstacles)


def test_the_target_tolerance_is_the_default(tmp_path) -> None:
    p = tmp_path / "w.toml"
    p.write_text(
        "[targets.g]\nbase = [5, 5]\ntolerance = 0.5\n[start]\nbase = [1, 1]\n", encoding="utf-8"
    )
    m = map_base(load_world(p), RADIUS, BASE_HEIGHT)
    assert m.goal_mask("g").sum() > 1
    assert m.goal_mask("g", tolerance=0.0).sum() == 1


def test_a_goal_in_an_obstacle_cell_is_rejected_naming_the_target(tmp_path) -> None:
    p = tmp_path / "w.toml"
    p.write_text(
        "[obstacles.crate]\nbox = [[4, 4], [5, 5]]\nz = [0, 0.3]\n\n"
        "[targets.near]\nbase = [5.2, 4.5]\n\n[start]\nbase = [1, 1]\n",
        encoding="utf-8",
    )
    w = load_world(p)  # 0.2 m from the crate: fine for the file, not for a 0.26 m base
    m = map_base(w, RADIUS, BASE_HEIGHT)
    with pytest.raises(BindingError) as info:
        m.goal_mask("near")
    d = info.value.diagnostics[0]
    assert "base target 'near' at (5.2, 4.5) is unreachable" in d.message
    assert "obstacle 'crate'" in d.message and "0.26 m" in d.message
    assert d.span is not None and d.span.line == 6 and d.span.file == str(p)
    thin = map_base(w, 0.05, BASE_HEIGHT)  # a thin robot fits
    assert thin.goal_mask("near").sum() == 1


def test_goal_lookups_check_the_kind_and_the_grid() -> None:
    m = map_base(load_world("experiment2"), RADIUS, BASE_HEIGHT)
    with pytest.raises(BindingError) as info:
        m.goal_mask("grasp")
    assert "not a base target" in str(info.value)
    with pytest.raises(ParameterError):
        m.goal_mask((12.0, 1.0))
    with pytest.raises(ParameterError):
        m.goal_mask("pickup", tolerance=-1.0)


def test_a_carried_arm_marks_cells_by_the_obstacles_at_its_height() -> None:
    """An overhanging shelf stops a base carrying its arm at the shelf's height, not below."""
    from cbdsl.cspace.base import base_grid, carried_arm_obstacles

    w = load_world("experiment2")
    grid = base_grid(w)
    shelf = w.obstacles["shelf"]  # z 0.35–0.6, over the floor
    low = carried_arm_obstacles(w, grid, 0.27, (0.1, 0.3))
    high = carried_arm_obstacles(w, grid, 0.27, (0.1, 0.45))
    x0, y0, x1, y1 = shelf.footprint_bounds
    under = grid.cell_of(np.array([(x0 + x1) / 2, (y0 + y1) / 2]))
    assert high[under] and not low[under]
    beside = grid.cell_of(np.array([x1 + 0.2, (y0 + y1) / 2]))  # 0.2 m off its east edge
    assert high[beside]
    clear = grid.cell_of(np.array([x1 + 0.6, (y0 + y1) / 2]))
    assert not high[clear]


def test_hold_cells_are_the_cells_within_the_arms_reach_of_the_target() -> None:
    """A ring-shaped workspace (ρ 0.3–0.5 m at z 0.25 m) holds a line from a band either side."""
    from cbdsl.cspace.base import connected_cells, hold_cells
    from cbdsl.cspace.reach import WorkspaceProfile
    from cbdsl.fields.grid import GridSpec

    angles = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)
    radii = np.linspace(0.3, 0.5, 21)
    ring = np.array([(r * np.cos(a), r * np.sin(a), 0.25) for r in radii for a in angles])
    profile = WorkspaceProfile.from_positions(ring)
    grid = GridSpec(lower=(0.0, 0.0), upper=(10.0, 10.0), cells=(50, 50))
    line = np.array([(x, 5.0, 0.25) for x in np.linspace(2.0, 8.0, 601)])
    hold = hold_cells(grid, profile, line, 0.0)
    index = np.stack(np.meshgrid(np.arange(50), np.arange(50), indexing="ij"), axis=-1)
    centres = grid.centre(index.reshape(-1, 2)).reshape(50, 50, 2)
    off = np.abs(centres[..., 1] - 5.0)
    along = (centres[..., 0] > 2.6) & (centres[..., 0] < 7.4)
    # a cell near the line reaches the line's points 0.3–0.5 m along it, so the whole band
    assert hold[along & (off < 0.49)].all()
    assert not hold[off > 0.51].any()
    assert not hold[centres[..., 0] > 8.51].any() and not hold[centres[..., 0] < 1.49].any()
    band = connected_cells(hold, (25, 23))  # y = 4.7: 0.3 m below the line
    assert band[25, 23] and band[25, 26] and (band == hold).all()
    assert not connected_cells(hold, (25, 10)).any()  # a start outside the cells: none
