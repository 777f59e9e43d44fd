"""The arm's lookup tables agree with Pinocchio: link points, end-effector voxels, r_cell."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.cspace import ArmLookup, VoxelGrid, arm_mount, transform_points
from cbdsl.cspace.arm import arm_chain
from cbdsl.cspace.frames import invert, thesis_mount
from cbdsl.errors import ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.paths import data_dir
from cbdsl.robot import RobotModel, load_robot
from cbdsl.robot.builder import build_robot
from cbdsl.world import load_world

COARSE = GridSpec(cells=(8, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(math.pi,) * 5)


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return load_robot("pioneer2_edubot")


@pytest.fixture(scope="module")
def lookup(robot: RobotModel) -> ArmLookup:
    return ArmLookup.build(robot, COARSE, cache=False)


def arm_q(robot: RobotModel, arm: np.ndarray) -> np.ndarray:
    return robot.configuration(base=(0.0, 0.0, 0.0), arm=list(arm))


def random_cells(rng: np.random.Generator, shape: tuple[int, ...], n: int) -> list[tuple]:
    return [tuple(int(i) for i in rng.integers(0, shape)) for _ in range(n)]


def test_the_thesis_mount_is_the_robots(robot: RobotModel) -> None:
    assert np.allclose(arm_mount(robot), thesis_mount(), atol=1e-12)


def test_link_points_equal_pinocchio_at_random_cells(robot, lookup, rng) -> None:
    manip_from_world = invert(arm_mount(robot))
    for cell in random_cells(rng, COARSE.cells, 40):
        q = arm_q(robot, COARSE.centre(cell))
        expected = transform_points(manip_from_world, robot.link_segments(q))
        assert np.allclose(lookup.link_segments(cell), expected, atol=1e-6)


def test_the_end_effector_lands_in_its_voxel(robot, lookup, rng) -> None:
    vg = lookup.voxel_grid
    manip_from_world = invert(arm_mount(robot))
    inside = 0
    for cell in random_cells(rng, COARSE.cells, 60):
        q = arm_q(robot, COARSE.centre(cell))
        ee = transform_points(manip_from_world, robot.frame_position(q, "ee"))
        idx, ok = vg.voxel_of(ee)
        stored = int(lookup.ee_voxel[lookup.flat_index(cell)])
        expected = int(np.ravel_multi_index(tuple(idx), vg.cells)) if ok else -1
        assert stored == expected
        inside += bool(ok)
    assert inside > 40  # the cube holds the arm's reach but for full extension


def test_cell_reach_is_the_jacobian_bound(robot, lookup, rng) -> None:
    h = COARSE.spacing
    for cell in random_cells(rng, COARSE.cells, 40):
        J = robot.jacobian(arm_q(robot, COARSE.centre(cell)), "ee", "Manip")[:3]
        expected = float(np.sum(np.linalg.norm(J, axis=0) * h / 2))
        assert lookup.cell_reach[lookup.flat_index(cell)] == pytest.approx(expected, rel=1e-5)


@settings(max_examples=60)
@given(
    cell=st.tuples(*(st.integers(0, n - 1) for n in COARSE.cells)),
    offset=st.lists(st.floats(-0.5, 0.5), min_size=5, max_size=5),
    corner=st.booleans(),
)
def test_the_end_effector_stays_within_r_cell_of_the_centre(
    robot, lookup, cell, offset, corner
) -> None:
    u = np.sign(offset) * 0.5 if corner else np.array(offset)
    q = COARSE.centre(cell) + u * COARSE.spacing
    ee = robot.link_points_batch(q[None])[0, lookup.ee_point]
    centre = lookup.ee_positions[lookup.flat_index(cell)]
    assert np.linalg.norm(ee - centre) <= lookup.cell_reach[lookup.flat_index(cell)] + 1e-6


def test_each_point_depends_on_its_leading_joints_only(lookup) -> None:
    # joint 5's origin lies on joint 4's axis: θ4 does not move it
    assert lookup.point_depths.tolist() == [0, 1, 2, 3, 3, 5]
    assert lookup.link_depths.tolist() == [1, 2, 3, 3, 5]
    table = np.asarray(lookup.point_table).reshape(len(lookup.point_names), *COARSE.cells, 3)
    for m, depth in enumerate(lookup.point_depths):
        trailing = table[m][(slice(None),) * depth + (slice(0, 1),) * (5 - depth)]
        assert np.allclose(np.broadcast_to(trailing, table[m].shape), table[m], rtol=0, atol=1e-7)
        if depth > 0:  # and does depend on its last leading joint
            first = table[m][(slice(None),) * (depth - 1) + (slice(0, 1),) * (6 - depth)]
            assert np.ptp(table[m] - first, axis=depth - 1).max() > 1e-3


@pytest.mark.parametrize(
    ("name", "cells"), [("tiago", (3, 2, 2, 3, 2, 2, 2)), ("so100_rover", (4, 4, 3, 3, 2))]
)
def test_other_robots_tables_equal_pinocchio(name, cells, rng) -> None:
    robot = load_robot(name)
    spec = robot.manip.grid_spec()
    grid = GridSpec(cells=cells, lower=spec.lower, upper=spec.upper)
    lookup = ArmLookup.build(robot, grid, cache=False)
    manip_from_world = invert(arm_mount(robot))
    for cell in random_cells(rng, cells, 15):
        q = robot.configuration(base=(0.0, 0.0, 0.0), arm=list(grid.centre(cell)))
        expected = transform_points(manip_from_world, robot.link_segments(q))
        assert np.allclose(lookup.link_segments(cell), expected, atol=1e-6)
        ee = transform_points(manip_from_world, robot.frame_position(q, robot.manip.ee))
        assert np.allclose(lookup.ee_positions[lookup.flat_index(cell)], ee, atol=1e-6)


def test_an_end_effector_off_the_links_is_added_to_the_chain(tmp_path: Path, rng) -> None:
    src = data_dir("robots")
    shutil.copy(src / "pioneer2_edubot.urdf", tmp_path / "pioneer2_edubot.urdf")
    text = (src / "pioneer2_edubot.toml").read_text(encoding="utf-8")
    # the last link ends at joint5: the gripper tip is no link point any more
    text = text.replace('from = "joint5"\nto = "ee"', 'from = "joint4"\nto = "joint5"')
    (tmp_path / "short.toml").write_text(text, encoding="utf-8")
    robot = build_robot(tmp_path / "short.toml")
    assert "ee" not in robot.chain.point_names
    chain, ee_point = arm_chain(robot)
    assert chain.point_names[ee_point] == "ee" and ee_point == robot.chain.n_points
    lookup = ArmLookup.build(robot, COARSE, cache=False)
    manip_from_world = invert(arm_mount(robot))
    for cell in random_cells(rng, COARSE.cells, 10):
        q = arm_q(robot, COARSE.centre(cell))
        ee = transform_points(manip_from_world, robot.frame_position(q, "ee"))
        assert np.allclose(lookup.ee_positions[lookup.flat_index(cell)], ee, atol=1e-6)


def test_an_arm_without_link_capsules_meets_nothing(tmp_path: Path) -> None:
    src = data_dir("robots")
    shutil.copy(src / "pioneer2_edubot.urdf", tmp_path / "pioneer2_edubot.urdf")
    text = (src / "pioneer2_edubot.toml").read_text(encoding="utf-8")
    cut = text.index("[[resources.Manip.links]]")
    text = text[:cut] + text[text.index("[resources.Gripper]") :]
    (tmp_path / "bare.toml").write_text(text, encoding="utf-8")
    robot = build_robot(tmp_path / "bare.toml")
    lookup = ArmLookup.build(robot, COARSE, cache=False)
    assert lookup.point_names == ("ee",) and len(lookup.link_pairs) == 0
    world = load_world("experiment2")
    assert not lookup.world_obstacle_cells(world, (8.0, 7.5, 0.0)).any()
    assert lookup.goal_cells(world.target("release"), (8.0, 7.5, 0.0)).any()


def test_bad_grids_are_parameter_errors(robot) -> None:
    with pytest.raises(ParameterError, match="4 dimensions but the arm has 5 joints"):
        ArmLookup.build(
            robot, GridSpec(cells=(4,) * 4, lower=(0.0,) * 4, upper=(1.0,) * 4), cache=False
        )
    wide = GridSpec(cells=(2, 2, 2, 2, 2), lower=(0.0,) * 5, upper=(7.0,) * 5)
    with pytest.raises(ParameterError, match="wider than 180°"):
        ArmLookup.build(robot, wide, cache=False)
    huge = GridSpec(cells=(64,) * 5, lower=(0.0,) * 5, upper=(1.0,) * 5)
    with pytest.raises(ParameterError, match=r"would take 80\.0 GiB \(at most 2 GiB\)") as info:
        ArmLookup.build(robot, huge, cache=False)
    assert info.value.diagnostics[0].hint == "use fewer cells per joint"


def test_the_table_is_compact_and_read_only(lookup) -> None:
    n = COARSE.size
    assert lookup.point_table.dtype == np.float32 and lookup.point_table.shape == (6, n, 3)
    assert lookup.points.shape == (n, 6, 3) and lookup.ee_positions.shape == (n, 3)
    assert lookup.nbytes == 6 * n * 3 * 4 + n * 4 + n * 4
    with pytest.raises(ValueError, match="read-only"):
        lookup.point_table[0, 0, 0] = 1.0
    vg = lookup.voxel_grid  # fitted to the arm's reach, on the thesis cube's lattice
    pts = np.asarray(lookup.point_table).reshape(-1, 3)
    assert np.all(pts >= vg.lower + vg.cell_size) and np.all(pts <= vg.upper - vg.cell_size)
    assert vg.cell_size == VoxelGrid().cell_size
    np.testing.assert_allclose(np.round(vg.lower / vg.cell_size), vg.lower / vg.cell_size)


def test_the_arm_maps_flat_cell_is_the_lookups(lookup, rng) -> None:
    from cbdsl.controllers.harmonic_maps import _FlatCell

    flat = _FlatCell(lookup.grid)
    lo, hi = np.array(lookup.grid.lower), np.array(lookup.grid.upper)
    span = hi - lo
    for x in rng.uniform(lo - 0.1 * span, hi + 0.1 * span, size=(200, len(lo))):
        assert flat(x) == lookup.flat_index(lookup.grid.cell_of(x))
    for x in (lo, hi, lo + lookup.grid.spacing):  # edges and cell boundaries
        assert flat(x) == lookup.flat_index(lookup.grid.cell_of(x))
