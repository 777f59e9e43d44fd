"""Arm goal cells: Cartesian targets within tolerance + r_cell, postures, the voxel → cell table."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.cspace import ArmLookup, arm_masks, goal_voxels, manip_in_world, transform_points
from cbdsl.cspace.arm import REACH_SLACK
from cbdsl.cspace.distance import goal_distance
from cbdsl.errors import BindingError, ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.robot import load_robot
from cbdsl.world import (
    BaseTarget,
    BoxTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
    SphereTarget,
    load_world,
)

COARSE = GridSpec(cells=(8, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(math.pi,) * 5)


@pytest.fixture(scope="module")
def robot():
    return load_robot("pioneer2_edubot")


@pytest.fixture(scope="module")
def lookup(robot) -> ArmLookup:
    return ArmLookup.build(robot, COARSE, cache=False)


def ee_world(lookup: ArmLookup, pose) -> np.ndarray:
    ee = np.asarray(lookup.ee_positions, dtype=float)
    return transform_points(manip_in_world(pose, lookup.mount), ee).reshape(*lookup.shape, 3)


poses = st.tuples(st.floats(1.0, 9.0), st.floats(1.0, 9.0), st.floats(-math.pi, math.pi))


@settings(max_examples=50)
@given(
    pose=poses,
    arm=st.lists(st.floats(0.0, math.pi), min_size=5, max_size=5),
    tolerance=st.sampled_from([None, 0.0, 0.01, 0.05]),
)
def test_a_reachable_point_is_never_lost_between_cell_centres(
    robot, lookup, pose, arm, tolerance
) -> None:
    p = robot.frame_position(robot.configuration(base=pose, arm=arm), "ee")
    target = PointTarget(point=tuple(p))
    goals = lookup.goal_cells(target, pose, tolerance)
    assert goals[COARSE.cell_of(np.array(arm))]  # the cell holding the configuration
    d, _ = goal_distance(target, ee_world(lookup, pose))
    assert goals[np.unravel_index(np.argmin(d), lookup.shape)]  # the nearest cell centre
    limit = (tolerance or 0.0) + lookup.cell_reach.reshape(lookup.shape)
    assert np.all(d[goals] <= limit[goals] + REACH_SLACK + 1e-9)


@pytest.mark.parametrize(
    "target",
    [
        PointTarget(point=(5.3, 5.1, 0.3), tolerance=0.02),
        LineTarget(line=((5.0, 4.6, 0.25), (5.6, 5.3, 0.3))),
        BoxTarget(box=((5.2, 4.9, 0.1), (5.4, 5.2, 0.2))),
        SphereTarget(sphere=(5.2, 5.3, 0.35), radius=0.05, tolerance=0.01),
    ],
)
def test_goal_cells_are_the_cells_within_tolerance_plus_r_cell(lookup, target) -> None:
    pose = (5.0, 5.0, 0.3)
    goals = lookup.goal_cells(target, pose)
    d, _ = goal_distance(target, ee_world(lookup, pose))
    assert np.allclose(lookup.ee_distances(target, pose), d, atol=1e-6)
    limit = (target.tolerance or 0.0) + lookup.cell_reach.reshape(lookup.shape) + REACH_SLACK
    clear = np.abs(d - limit) > 1e-6  # away from rounding ties
    assert np.array_equal(goals[clear], (d <= limit)[clear])
    assert goals.any() and not goals.all()


def test_a_wider_tolerance_marks_more_cells(lookup) -> None:
    target = PointTarget(point=(5.3, 5.1, 0.3))
    few = lookup.goal_cells(target, (5.0, 5.0, 0.3), 0.0)
    many = lookup.goal_cells(target, (5.0, 5.0, 0.3), 0.1)
    assert np.all(few <= many) and many.sum() > few.sum()
    assert not lookup.goal_cells(target, (1.0, 1.0, 0.0)).any()  # out of reach


def test_a_posture_marks_its_cell_and_neighbours_within_tolerance(lookup, robot) -> None:
    stow = load_world("experiment2").posture("stow")
    q = np.array(stow.joints(robot.name))
    one = lookup.goal_cells(stow)
    assert one.sum() == 1 and one[COARSE.cell_of(q)]
    h = COARSE.spacing
    wide = lookup.posture_cells(q, tolerance=float(h.max()))
    centres = np.stack(
        np.meshgrid(
            *[
                COARSE.centre(np.zeros(5))[k] + h[k] * np.arange(n)
                for k, n in enumerate(COARSE.cells)
            ],
            indexing="ij",
        ),
        -1,
    )
    near = np.all(np.abs(centres - q) <= h.max(), axis=-1)
    near[COARSE.cell_of(q)] = True
    assert np.array_equal(wide, near) and wide.sum() > 1


def test_bad_targets_are_reported(lookup) -> None:
    with pytest.raises(BindingError, match="not a base target"):
        lookup.goal_cells(BaseTarget(base=(1.0, 2.0)), (0.0, 0.0, 0.0))
    with pytest.raises(ParameterError, match="needs the base pose"):
        lookup.goal_cells(PointTarget(point=(1.0, 1.0, 0.2)))
    with pytest.raises(ParameterError, match="tolerance"):
        lookup.goal_cells(PointTarget(point=(1.0, 1.0, 0.2)), (0.0, 0.0, 0.0), -0.1)
    with pytest.raises(BindingError, match="5 joint values, not 3"):
        lookup.posture_cells([0.1, 0.2, 0.3])
    with pytest.raises(BindingError, match="outside the arm's grid"):
        lookup.posture_cells([0.1, 0.2, 0.3, 4.0, 0.5])
    keyed = PostureTarget(joints_deg={"tiago": (0.0,) * 7})
    with pytest.raises(BindingError, match="no joint values for robot 'pioneer2_edubot'"):
        lookup.goal_cells(keyed)


def test_the_voxel_to_cells_table_inverts_the_end_effector_voxels(lookup) -> None:
    v = np.asarray(lookup.ee_voxel)
    total = 0
    for voxel in np.unique(v[v >= 0])[:200]:
        cells = lookup.ee_cells(np.unravel_index(int(voxel), lookup.voxel_grid.cells))
        assert np.array_equal(cells, np.flatnonzero(v == voxel))
        total += cells.size
    assert total > 0
    indptr, cells = lookup._csr()
    assert cells.size == np.count_nonzero(v >= 0) and indptr[-1] == cells.size
    with pytest.raises(ParameterError, match="a voxel index is"):
        lookup.ee_cells((96, 0, 0))


def test_ee_mask_is_the_thesis_goal_mapping(lookup) -> None:
    pose = (5.0, 5.0, 0.3)
    for tolerance in (0.1, 0.25):
        target = PointTarget(point=(5.3, 5.1, 0.3), tolerance=tolerance)
        voxels = goal_voxels(target, pose, lookup.mount, lookup.voxel_grid)
        cells = lookup.ee_mask(voxels)
        v = np.asarray(lookup.ee_voxel).reshape(lookup.shape)
        assert np.array_equal(cells, (v >= 0) & voxels.reshape(-1)[np.maximum(v, 0)])
        # ours keeps a superset: the thesis mapping loses goals between cell centres
        ours = lookup.goal_cells(target, pose)
        assert np.all(cells <= ours) and ours.any()
        assert cells.any() == (tolerance > 0.2)  # on this coarse grid, 0.1 m is lost
    with pytest.raises(ParameterError, match="a voxel mask has shape"):
        lookup.ee_mask(np.zeros((4, 4, 4), bool))


def test_arm_masks_gives_free_goal_cells_and_the_obstacles(lookup) -> None:
    w = load_world("experiment2")
    pose = (8.0, 7.5, 0.0)  # the drop-off, the table ahead
    masks = arm_masks(lookup, w, pose, "release")
    obstacles, goals = masks
    assert obstacles.shape == goals.shape == COARSE.cells
    assert goals.any() and not np.any(goals & obstacles)
    raw = lookup.goal_cells(w.target("release"), pose)
    assert np.array_equal(goals, raw & ~obstacles)
    assert np.array_equal(obstacles, lookup.world_obstacle_cells(w, pose))
    assert not arm_masks(lookup, w, pose).goals.any()
    with pytest.raises(BindingError, match="has no target 'nope'") as info:
        arm_masks(lookup, w, pose, "nope")
    assert "release" in info.value.diagnostics[0].choices
