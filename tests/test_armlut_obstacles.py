"""Arm obstacle cells: the exact voxel traversal, its culling, and no capsule slipping through."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.cspace import ArmLookup, VoxelGrid, manip_in_world, transform_points
from cbdsl.cspace import arm_kernels as kernels
from cbdsl.cspace.arm_voxels import POINT_SLACK, body_top
from cbdsl.errors import ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.robot import load_robot
from cbdsl.world import Obstacle, StartState, World

COARSE = GridSpec(cells=(8, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(math.pi,) * 5)
HD = VoxelGrid().half_diagonal
SAMPLES = 240  # per link, for the reference distances (≤ 0.7 mm apart)


@pytest.fixture(scope="module")
def lookup() -> ArmLookup:
    """The tables over the thesis's own cube (96³ × 10 mm), which these masks are drawn in."""
    return ArmLookup.build(load_robot("pioneer2_edubot"), COARSE, VoxelGrid(), cache=False)


def world_of(*obstacles: Obstacle) -> World:
    return World(
        obstacles={f"o{i}": ob for i, ob in enumerate(obstacles)}, start=StartState(base=(0.1, 0.1))
    )


def link_samples(lookup: ArmLookup, pose) -> np.ndarray:
    """World points along every link of every cell: (N, L, SAMPLES, 3)."""
    seg = lookup.points[:, lookup.link_pairs].astype(float)  # (N, L, 2, 3)
    t = np.linspace(0.0, 1.0, SAMPLES)[:, None]
    pts = seg[:, :, None, 0] + t * (seg[:, :, None, 1] - seg[:, :, None, 0])
    return transform_points(manip_in_world(pose, lookup.mount), pts)


def box_distance(box: Obstacle, points: np.ndarray) -> np.ndarray:
    """Distance [m] from points to a box obstacle (what ``Obstacle.distance`` gives, faster)."""
    (x0, y0), (x1, y1) = box.box
    lo, hi = np.array([x0, y0, box.z_min]), np.array([x1, y1, box.z_max])
    return np.linalg.norm(np.maximum(np.maximum(lo - points, points - hi), 0.0), axis=-1)


def clearance(lookup: ArmLookup, distances: np.ndarray) -> np.ndarray:
    """Per cell and link: sampled distance minus the link's radius [m], (N, L)."""
    return distances.min(axis=-1) - lookup.link_radii


# -- the traversal kernels --------------------------------------------------------------


def visited(a: np.ndarray, b: np.ndarray, n: int) -> set[tuple[int, int, int]]:
    """The voxels the DDA from a to b visits (voxel units, grid n³), one probe mask each."""
    out = set()
    mask = np.zeros((n, n, n), np.uint8)
    for v in np.ndindex(n, n, n):
        mask[v] = 1
        if kernels._segment_hits(mask, *a, *b):
            out.add(v)
        mask[v] = 0
    return out


def segment_meets_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, eps: float) -> bool:
    """Whether the segment a–b meets the closed unit box at ``lo`` grown by ``eps``."""
    t0, t1 = 0.0, 1.0
    d = b - a
    for k in range(3):
        if abs(d[k]) < 1e-15:
            if not (lo[k] - eps <= a[k] <= lo[k] + 1 + eps):
                return False
            continue
        ta, tb = sorted(((lo[k] - eps - a[k]) / d[k], (lo[k] + 1 + eps - a[k]) / d[k]))
        t0, t1 = max(t0, ta), min(t1, tb)
    return t0 <= t1


coords = st.floats(0.0, 6.0, allow_nan=False)


@settings(max_examples=60)
@given(st.lists(coords, min_size=3, max_size=3), st.lists(coords, min_size=3, max_size=3))
def test_the_traversal_covers_the_segment_with_voxels_it_meets(a, b) -> None:
    a, b = np.array(a), np.array(b)
    seen = visited(a, b, 6)
    assert seen
    for v in seen:
        assert segment_meets_box(a, b, np.array(v, float), 1e-9)
    for t in np.linspace(0.0, 1.0, 97):
        p = a + t * (b - a)
        assert any(
            np.all(p >= np.array(v) - 1e-9) and np.all(p <= np.array(v) + 1 + 1e-9) for v in seen
        )


def test_block_distances_refuse_a_field_too_small() -> None:
    with pytest.raises(ValueError, match="too small"):
        kernels.block_distances(np.zeros((8, 8, 8), np.uint8), np.empty((1, 1, 1), np.int16))


def test_block_distances_are_chessboard_distances(rng) -> None:
    for shape in ((10, 9, 7), (8, 8, 8), (96, 96, 96)):
        mask = (rng.random(shape) < 2e-4).astype(np.uint8)
        mask[tuple(rng.integers(0, shape))] = 1
        out = np.empty(tuple(-(-n // kernels.BLOCK) for n in shape), np.int16)
        kernels.block_distances(mask, out)
        occ = np.unique(np.argwhere(mask) // kernels.BLOCK, axis=0)
        blocks = np.argwhere(np.ones(out.shape, bool))
        if len(blocks) > 3000:
            blocks = blocks[rng.choice(len(blocks), 3000, replace=False)]
        expected = np.abs(blocks[:, None, :] - occ[None]).max(axis=2).min(axis=1)
        assert np.array_equal(out[tuple(blocks.T)], expected)


def test_culling_never_changes_the_answer(rng) -> None:
    t_lo, t_hi = np.empty(24), np.empty(24)
    for trial in range(300):
        mask = (rng.random((24, 24, 24)) < rng.choice([1e-4, 1e-3, 1e-2])).astype(np.uint8)
        D = np.empty((24 // kernels.BLOCK,) * 3, np.int16)
        kernels.block_distances(mask, D)
        a = rng.uniform(0, 24, 3)
        b = a + rng.normal(0, 6, 3)
        b = np.clip(b, 0, 24)
        plain = kernels._segment_hits(mask, *a, *b)
        culled = kernels._segment_hits_culled(mask, D, *a, *(b - a), t_lo, t_hi)
        assert plain == culled, trial


# -- lookup-level marking ----------------------------------------------------------------


def test_the_box_distance_is_the_obstacles(rng) -> None:
    box = Obstacle(box=((0.1, 0.2), (0.3, 0.5)), z=(0.1, 0.4))
    pts = rng.uniform(-0.5, 1.0, (500, 3))
    assert np.allclose(box_distance(box, pts), box.distance(pts))


def test_a_link_through_a_box_marks_its_cell_and_far_cells_stay_free(lookup) -> None:
    pose = (5.0, 5.0, 0.4)
    cell = (2, 1, 2, 1, 0)
    seg = transform_points(manip_in_world(pose, lookup.mount), lookup.link_segments(cell))
    mid = seg[2].mean(axis=0)  # the forearm (joint3 → joint4), halfway along
    box = Obstacle(
        box=((mid[0] - 0.01, mid[1] - 0.01), (mid[0] + 0.01, mid[1] + 0.01)),
        z=(mid[2] - 0.01, mid[2] + 0.01),
    )
    cells = lookup.world_obstacle_cells(world_of(box), pose, bounds=False, self_collision=False)
    assert cells[cell]
    d = clearance(lookup, box_distance(box, link_samples(lookup, pose))).min(axis=1)
    far = np.flatnonzero(d > 0.2)
    assert far.size > 100 and not cells.reshape(-1)[far].any()


def small_boxes(pose):
    x, y = pose[0], pose[1]
    return st.builds(
        lambda dx, dy, w, h, z0, dz: Obstacle(
            box=((x + dx, y + dy), (x + dx + w, y + dy + h)), z=(z0, z0 + dz)
        ),
        st.floats(-0.6, 0.5),
        st.floats(-0.6, 0.5),
        st.floats(0.005, 0.15),
        st.floats(0.005, 0.15),
        st.floats(0.0, 0.6),
        st.floats(0.005, 0.2),
    )


@st.composite
def scenes(draw):
    pose = (draw(st.floats(2.0, 8.0)), draw(st.floats(2.0, 8.0)), draw(st.floats(-3.2, 3.2)))
    return pose, draw(small_boxes(pose))


@settings(max_examples=30)
@given(scenes())
def test_no_capsule_slips_through_and_no_far_cell_is_marked(lookup, scene) -> None:
    pose, box = scene
    cells = lookup.world_obstacle_cells(world_of(box), pose, bounds=False, self_collision=False)
    gap = clearance(lookup, box_distance(box, link_samples(lookup, pose)))  # ≥ the exact gap
    touching = (gap < 0.0).any(axis=1)
    assert not np.any(touching & ~cells.reshape(-1))
    # a marked cell has a link whose voxel centre lay within r + HD, so within r + 2·HD
    far = (gap > 2 * HD + POINT_SLACK + 1e-3).all(axis=1)
    assert not np.any(far & cells.reshape(-1))


def test_the_fixed_obstacles_are_the_floor_the_ceiling_and_the_base(lookup) -> None:
    robot = load_robot("pioneer2_edubot")
    fixed = lookup.fixed_obstacle_cells(0.0, 0.6).reshape(-1)
    pts = link_samples(lookup, (0.0, 0.0, 0.0))  # base frame
    z = pts[..., 2]
    planes = np.minimum(z, 0.6 - z)
    top = body_top(robot.base, lookup.mount)
    assert top == pytest.approx(0.1195)
    dxy = np.maximum(np.hypot(pts[..., 0], pts[..., 1]) - robot.base.footprint_radius, 0.0)
    body = np.hypot(dxy, np.maximum(z - top, 0.0))
    body[:, lookup.base_links] = np.inf  # the shoulder stands on the base
    gap = clearance(lookup, np.minimum(planes, body))
    assert not np.any((gap < 0.0).any(axis=1) & ~fixed)
    assert not np.any((gap > 2 * HD + 1e-3).all(axis=1) & fixed)
    assert 0.05 < fixed.mean() < 0.5
    without_body = lookup.fixed_obstacle_cells(0.0, 0.6, self_collision=False)
    assert np.all(without_body <= lookup.fixed_obstacle_cells(0.0, 0.6))


def test_a_world_wall_in_reach_blocks_the_arm_reaching_through_it(lookup) -> None:
    robot = load_robot("pioneer2_edubot")
    neutral = COARSE.cell_of(robot.neutral[list(robot.manip.indices)])
    w = world_of()
    facing_wall = (0.4, 5.0, math.pi)  # the arm reaches 0.42 m forward at neutral
    assert lookup.world_obstacle_cells(w, facing_wall)[neutral]
    assert not lookup.world_obstacle_cells(w, facing_wall, bounds=False)[neutral]
    assert not lookup.world_obstacle_cells(w, (5.0, 5.0, 0.0))[neutral]


def test_an_empty_world_far_from_walls_leaves_the_fixed_cells(lookup) -> None:
    w = world_of()
    cells = lookup.world_obstacle_cells(w, (5.0, 5.0, 1.0))
    assert np.array_equal(cells, lookup.fixed_obstacle_cells(*w.bounds.z))
    free = lookup.world_obstacle_cells(w, (5.0, 5.0, 1.0), bounds=False, self_collision=False)
    assert not free.any()


def test_obstacle_cells_takes_one_mask_or_one_per_link(lookup, rng) -> None:
    vg = lookup.voxel_grid
    mask = vg.empty()
    mask[60:70, 40:56, 50:70] = True
    one = lookup.obstacle_cells(mask)
    assert one.shape == COARSE.cells and one.any() and not one.all()
    stack = np.stack([mask] * 5)
    assert np.array_equal(lookup.obstacle_cells(stack), one)
    only_ee = lookup.obstacle_cells(mask, link_masks=[-1, -1, -1, -1, 0])
    assert np.all(only_ee <= one) and only_ee.sum() < one.sum()
    assert not lookup.obstacle_cells(vg.empty()).any()


@pytest.mark.parametrize(
    ("voxels", "link_masks", "message"),
    [
        (np.zeros((4, 4, 4), bool), None, "voxel masks must have shape"),
        (np.zeros((2, 96, 96, 96), bool), None, "2 voxel masks for 5 links"),
        (np.zeros((96, 96, 96), bool), [0, 0, 0], "one entry per link"),
        (np.zeros((96, 96, 96), bool), [0, 0, 0, 0, 1], "each −1 or a mask index"),
    ],
)
def test_bad_obstacle_masks_are_parameter_errors(lookup, voxels, link_masks, message) -> None:
    with pytest.raises(ParameterError, match=message):
        lookup.obstacle_cells(voxels, link_masks=link_masks)


@pytest.mark.parametrize("pose", [(1.0, 2.0), (1.0, math.nan, 0.0)])
def test_a_bad_base_pose_is_a_parameter_error(lookup, pose) -> None:
    with pytest.raises(ParameterError, match="a base pose is three finite numbers"):
        lookup.world_obstacle_cells(world_of(), pose)
