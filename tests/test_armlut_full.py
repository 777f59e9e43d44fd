"""The one test over the thesis's full 32 × 16 × 16 × 16 × 8 arm grid (1,048,576 cells)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cbdsl.cspace import ArmLookup, arm_masks, arm_mount, manip_in_world, transform_points
from cbdsl.cspace.arm_voxels import POINT_SLACK, body_top
from cbdsl.cspace.frames import invert
from cbdsl.robot import load_robot
from cbdsl.world import load_world


def test_the_thesis_grid_maps_experiment2(tmp_path: Path, rng) -> None:
    robot = load_robot("pioneer2_edubot")
    lookup = ArmLookup.build(robot, cache=tmp_path)
    grid = lookup.grid
    assert grid.cells == (32, 16, 16, 16, 8) and lookup.size == 1_048_576
    assert lookup.nbytes < 100 * 2**20
    again = ArmLookup.build(robot, cache=tmp_path)
    assert again.loaded and np.array_equal(again.point_table, lookup.point_table)

    # the tables agree with Pinocchio at random cells
    manip_from_world = invert(arm_mount(robot))
    cells = [tuple(int(i) for i in rng.integers(0, grid.cells)) for _ in range(100)]
    for cell in cells:
        q = robot.configuration(base=(0.0, 0.0, 0.0), arm=list(grid.centre(cell)))
        expected = transform_points(manip_from_world, robot.link_segments(q))
        assert np.allclose(lookup.link_segments(cell), expected, atol=1e-6)
        idx, inside = lookup.voxel_grid.voxel_of(expected[-1, 1])
        flat = int(np.ravel_multi_index(tuple(idx), lookup.voxel_grid.cells)) if inside else -1
        assert lookup.ee_voxel[lookup.flat_index(cell)] == flat

    # experiment 2 at the drop-off: the table ahead, the release point above it
    world = load_world("experiment2")
    pose = (8.0, 7.5, 0.0)
    obstacles, goals = arm_masks(lookup, world, pose, "release")
    assert goals.sum() > 100 and not np.any(goals & obstacles)
    assert 0.1 < obstacles.mean() < 0.5
    start = world.start.pose
    start_obstacles = lookup.world_obstacle_cells(world, start)
    for name in ("stow", "carry"):
        q = np.array(world.posture(name).joints(robot.name))
        assert not start_obstacles[grid.cell_of(q)]

    # no capsule slips through at a sample of cells; none far from everything is marked
    sample = rng.choice(lookup.size, 4000, replace=False)
    seg = lookup.points[sample][:, lookup.link_pairs].astype(float)  # (n, L, 2, 3)
    t = np.linspace(0.0, 1.0, 200)[:, None]
    pts = seg[:, :, None, 0] + t * (seg[:, :, None, 1] - seg[:, :, None, 0])
    world_pts = transform_points(manip_in_world(pose, lookup.mount), pts)
    lo, hi = world.bounds.lower, world.bounds.upper
    d = np.minimum((world_pts - lo).min(axis=-1), (hi - world_pts).min(axis=-1))
    for ob in world.obstacles.values():
        (x0, y0), (x1, y1) = ob.box
        blo, bhi = np.array([x0, y0, ob.z_min]), np.array([x1, y1, ob.z_max])
        gap = np.maximum(np.maximum(blo - world_pts, world_pts - bhi), 0.0)
        d = np.minimum(d, np.linalg.norm(gap, axis=-1))
    base_pts = transform_points(lookup.mount, pts)  # the robot's own base body
    top = body_top(robot.base, lookup.mount)
    dxy = np.maximum(np.hypot(base_pts[..., 0], base_pts[..., 1]) - robot.base.footprint_radius, 0)
    body = np.hypot(dxy, np.maximum(base_pts[..., 2] - top, 0.0))
    body[:, lookup.base_links] = np.inf
    clearance = np.minimum(d, body).min(axis=-1) - lookup.link_radii
    marked = obstacles.reshape(-1)[sample]
    # points outside the voxel cube are not checked: leave those links out
    inside = np.all(np.abs(seg) < 0.48, axis=(2, 3))
    touching = ((clearance < 0.0) & inside).any(axis=1)
    assert touching.sum() > 100 and not np.any(touching & ~marked)
    hd = lookup.voxel_grid.half_diagonal
    far = (clearance > 2 * hd + POINT_SLACK + 1e-3).all(axis=1)
    assert far.sum() > 100 and not np.any(far & marked)
