"""The arm's voxel map is sized from its reach; a box set in the robot file that cuts the
reach is named at bind time, at the obstacle's line in the world file.

The case of issue 15: a Panda mounted 0.65 m up, a wall shelf at 1.20–1.26 m. The
thesis's 0.96 m cube around the arm's base stops at 1.13 m and never saw the shelf.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cbdsl.cspace.arm import ArmLookup
from cbdsl.cspace.arm_coverage import unseen_obstacles
from cbdsl.cspace.voxels import VoxelGrid
from cbdsl.errors import RobotFileError, Severity
from cbdsl.robot import load_robot
from cbdsl.world.load import load_world

DATA = Path(__file__).parent / "data"
ROBOT = Path(__file__).parents[1] / "robots" / "panda_rover.toml"
WORLD = DATA / "panda_shelf.toml"
#: the base beside the shelf, facing along it (the shelf's near edge 0.4 m to the left)
BESIDE = (3.0, 3.9, 0.0)


def without_shelf():
    world = load_world(str(WORLD))
    return world.model_copy(update={"obstacles": {}})


@pytest.fixture(scope="module")
def robot():
    return load_robot(str(ROBOT))


@pytest.fixture(scope="module")
def fitted(robot) -> ArmLookup:
    return ArmLookup.build(robot)


def test_the_default_map_holds_every_link_point(fitted) -> None:
    vg = fitted.voxel_grid
    pts = np.asarray(fitted.point_table).reshape(-1, 3)
    assert np.all(pts >= vg.lower) and np.all(pts <= vg.upper)
    assert vg.upper[2] + 0.65 > 1.26  # the shelf's top, in the arm's base frame
    assert vg.size <= 96**3


def test_the_shelf_is_mapped_by_the_default_map_and_was_not_by_the_cube(robot, fitted) -> None:
    world = load_world(str(WORLD))
    empty = without_shelf()
    seen = fitted.world_obstacle_cells(world, BESIDE) & ~fitted.world_obstacle_cells(empty, BESIDE)
    assert np.count_nonzero(seen) > 1000
    cube = ArmLookup.build(robot, voxel_grid=VoxelGrid(), cache=False)
    missed = cube.world_obstacle_cells(world, BESIDE) & ~cube.world_obstacle_cells(empty, BESIDE)
    assert not missed.any()  # the old cube's blindness, for the record


def test_a_cell_the_shelf_blocks_really_meets_the_shelf(fitted) -> None:
    """A blocked cell's links, as capsules, come within a voxel of the shelf's prism."""
    world = load_world(str(WORLD))
    seen = fitted.world_obstacle_cells(world, BESIDE) & ~fitted.world_obstacle_cells(
        without_shelf(), BESIDE
    )
    from cbdsl.cspace.frames import manip_in_world

    T = manip_in_world(BESIDE, fitted.mount)
    rng = np.random.default_rng(15)
    shelf = world.obstacles["shelf"]
    (x0, y0), (x1, y1) = shelf.box
    slack = fitted.voxel_grid.half_diagonal * 2 + 1e-6
    for flat in rng.choice(np.flatnonzero(seen), 20, replace=False):
        seg = fitted.link_segments(np.unravel_index(flat, fitted.shape))
        t = np.linspace(0.0, 1.0, 200)[:, None]
        gaps = []
        for (a, b), r in zip(seg, fitted.link_radii, strict=True):
            p = (a + t * (b - a)) @ T[:3, :3].T + T[:3, 3]
            d = np.stack(
                [
                    np.maximum(0, np.maximum(x0 - p[:, 0], p[:, 0] - x1)),
                    np.maximum(0, np.maximum(y0 - p[:, 1], p[:, 1] - y1)),
                    np.maximum(0, np.maximum(shelf.z_min - p[:, 2], p[:, 2] - shelf.z_max)),
                ]
            )
            gaps.append(float(np.min(np.linalg.norm(d, axis=0))) - r)
        assert min(gaps) <= slack


def cube_robot(tmp_path: Path, voxels: str) -> Path:
    text = ROBOT.read_text(encoding="utf-8")
    path = tmp_path / "panda_cube.toml"
    path.write_text(f"{text}\n[resources.Manip.voxels]\n{voxels}\n", encoding="utf-8")
    return path


def policy(tmp_path: Path, robot: Path, main: str) -> Path:
    path = tmp_path / "p.cb"
    path.write_text(f'robot "{robot}"\nworld "{WORLD}"\n\nmain = {main}\n', encoding="utf-8")
    return path


def test_a_voxels_box_that_cuts_the_reach_is_warned_at_the_shelf(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    robot = cube_robot(
        tmp_path, "cell_size = 0.02\nlower = [-0.48, -0.48, -0.48]\nupper = [0.48, 0.48, 0.48]"
    )
    bound = load_policy(str(policy(tmp_path, robot, "H^<Manip>φ(tuck)")))
    warnings = [n for n in bound.bound.notes if n.severity is Severity.WARNING]
    shelf = next(n for n in warnings if "'shelf'" in n.message)
    assert shelf.span is not None and shelf.span.file == str(WORLD)
    assert shelf.span.line == 13
    assert "holds nothing above 1.13 m" in shelf.message
    assert "outside what the arm's maps can see" in shelf.message
    assert shelf.hint is not None and "sized from the arm's reach" in shelf.hint


def test_the_default_map_warns_of_nothing(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    bound = load_policy(str(policy(tmp_path, ROBOT, "H^<Manip>φ(tuck)")))
    assert not [n for n in bound.bound.notes if n.severity is Severity.WARNING]


def test_a_voxels_box_that_holds_the_reach_warns_of_nothing(fitted) -> None:
    vg = fitted.voxel_grid
    world = load_world(str(WORLD))
    found = unseen_obstacles(
        world, fitted.point_table, 0.07, (vg.lower, vg.upper), fitted.mount, [BESIDE[:2]]
    )
    assert found == []
    small = (vg.lower, vg.upper - np.array([0.0, 0.0, 0.8]))  # up to 1.16 m in the world
    found = unseen_obstacles(world, fitted.point_table, 0.07, small, fitted.mount, [BESIDE[:2]])
    assert [u.name for u in found] == ["shelf"]  # the ceiling (2 m) is out of reach
    far = unseen_obstacles(world, fitted.point_table, 0.07, small, fitted.mount, [(3.0, 2.0)])
    assert far == []  # from there no link comes near the shelf


@pytest.mark.parametrize(
    ("voxels", "says"),
    [
        ("cell_size = 0.0001", "greater than or equal to 0.002"),
        ("lower = [-1, -1, -1]", "give both lower and upper"),
        ("lower = [0, -1, -1]\nupper = [-1, 1, 1]", "x: lower (0) must be below upper (-1)"),
        ("cell_size = 0.002\nlower = [-1, -1, -1]\nupper = [1, 1, 1]", "over the budget"),
        ("cells = 3", "cells"),
    ],
)
def test_a_bad_voxels_key_is_refused_at_its_line(tmp_path: Path, voxels: str, says: str) -> None:
    path = cube_robot(tmp_path, voxels)
    with pytest.raises(RobotFileError) as info:
        load_robot(str(path))
    d = info.value.diagnostics[0]
    assert d.span is not None and d.span.file == str(path)
    assert d.span.line > ROBOT.read_text(encoding="utf-8").count("\n")
    assert says in d.message + (d.hint or "")
