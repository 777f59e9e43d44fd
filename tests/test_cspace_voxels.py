"""The arm's Cartesian side: frames, voxel grids, obstacle and goal voxels at a base pose."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.cspace import (
    VoxelGrid,
    base_pose_matrix,
    goal_voxels,
    manip_in_world,
    obstacle_voxels,
    thesis_mount,
    transform_points,
    world_in_manip,
)
from cbdsl.cspace.distance import goal_distance
from cbdsl.cspace.frames import check_rigid, invert
from cbdsl.errors import BindingError, ParameterError
from cbdsl.world import (
    BoxTarget,
    LineTarget,
    Obstacle,
    PointTarget,
    SphereTarget,
    StartState,
    World,
    load_world,
)

SMALL = VoxelGrid(cells=(20, 24, 16), cell_size=0.04)  # 0.8 × 0.96 × 0.64 m, centred


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@st.composite
def mounts(draw) -> np.ndarray:
    if draw(st.booleans()):
        return thesis_mount()
    axis = np.array([draw(st.floats(-1, 1)) for _ in range(3)]) + np.array([0, 0, 1.5])
    T = np.eye(4)
    T[:3, :3] = rotation(axis, draw(st.floats(-math.pi, math.pi)))
    T[:3, 3] = [draw(st.floats(-0.2, 0.2)), draw(st.floats(-0.2, 0.2)), draw(st.floats(0.0, 0.5))]
    return T


poses = st.tuples(st.floats(1.0, 9.0), st.floats(1.0, 9.0), st.floats(-math.pi, math.pi))


@st.composite
def obstacles_near(draw, pose) -> Obstacle:
    """An obstacle within half a metre or so of the robot at ``pose``."""
    x, y = pose[0] + draw(st.floats(-0.6, 0.4)), pose[1] + draw(st.floats(-0.6, 0.4))
    w, h = draw(st.floats(0.02, 0.6)), draw(st.floats(0.02, 0.6))
    z0 = draw(st.floats(0.0, 0.5))
    z = (z0, z0 + draw(st.floats(0.01, 0.6)))
    if draw(st.booleans()):
        return Obstacle(box=((x, y), (x + w, y + h)), z=z)
    return Obstacle(
        polygon=((x, y), (x + w, y + 0.2 * h), (x + 0.5 * w, y + h), (x, y + 0.6 * h)), z=z
    )


def world_of(*obstacles: Obstacle) -> World:
    return World(
        obstacles={f"o{i}": ob for i, ob in enumerate(obstacles)}, start=StartState(base=(0.1, 0.1))
    )


def voxel_centres_in_world(grid: VoxelGrid, pose, mount) -> np.ndarray:
    idx = np.stack(np.meshgrid(*(np.arange(n) for n in grid.cells), indexing="ij"), axis=-1)
    return transform_points(manip_in_world(pose, mount), grid.centre(idx))


# -- frames --------------------------------------------------------------------------


def test_the_thesis_mount_is_appendix_a() -> None:
    T = thesis_mount()
    rng = np.random.default_rng(7)
    for x, y, z in rng.uniform(-0.5, 0.5, (20, 3)):
        # A.7–A.9: manipulator base → base
        assert transform_points(T, [x, y, z]) == pytest.approx([y + 0.125, -x, z + 0.1195])
        # A.10–A.12: base → manipulator base
        assert transform_points(invert(T), [x, y, z]) == pytest.approx([-y, x - 0.125, z - 0.1195])


@given(poses, st.floats(-5, 5), st.floats(-5, 5), st.floats(-1, 1))
def test_base_pose_matches_appendix_a(pose, x: float, y: float, z: float) -> None:
    X, Y, th = pose
    # A.1–A.3 and A.4–A.6
    world = transform_points(base_pose_matrix(pose), [x, y, z])
    assert world == pytest.approx(
        [x * math.cos(th) - y * math.sin(th) + X, x * math.sin(th) + y * math.cos(th) + Y, z]
    )
    back = transform_points(invert(base_pose_matrix(pose)), [x, y, z])
    assert back == pytest.approx(
        [
            x * math.cos(th) + y * math.sin(th) - X * math.cos(th) - Y * math.sin(th),
            -x * math.sin(th) + y * math.cos(th) + X * math.sin(th) - Y * math.cos(th),
            z,
        ],
        abs=1e-9,
    )


@given(poses, mounts(), st.lists(st.floats(-10, 10), min_size=3, max_size=3))
def test_world_and_manip_frames_round_trip(pose, mount, point) -> None:
    there = transform_points(world_in_manip(pose, mount), point)
    back = transform_points(manip_in_world(pose, mount), there)
    assert back == pytest.approx(point, abs=1e-9)
    assert world_in_manip(pose, mount) @ manip_in_world(pose, mount) == pytest.approx(np.eye(4))


def test_a_mount_must_be_rigid() -> None:
    for bad in (
        np.eye(3),
        np.diag([2.0, 1, 1, 1]),
        np.diag([1.0, 1, -1, 1]),
        np.full((4, 4), np.nan),
    ):
        with pytest.raises(ParameterError):
            check_rigid(bad)
    with pytest.raises(ParameterError):
        obstacle_voxels(load_world("open"), (5, 5, 0), np.eye(3))
    for pose in ((5, 5), (5, 5, float("nan"))):
        with pytest.raises(ParameterError):
            obstacle_voxels(load_world("open"), pose, thesis_mount())


# -- the voxel grid ------------------------------------------------------------------


def test_the_default_grid_is_the_thesis_cube_centred_on_the_arm() -> None:
    g = VoxelGrid()
    assert g.cells == (96, 96, 96) and g.cell_size == 0.01
    assert g.lower == pytest.approx([-0.48] * 3) and g.upper == pytest.approx([0.48] * 3)
    assert g.size == 96**3 and g.half_diagonal == pytest.approx(0.00866, abs=1e-5)
    spec = g.grid_spec()
    assert spec.cells == g.cells and spec.spacing == pytest.approx([0.01] * 3)
    assert VoxelGrid(cells=(10, 20, 30), cell_size=0.1).lower == pytest.approx([-0.5, -1.0, -1.5])
    assert VoxelGrid(origin=(0, 0, 0)).lower == pytest.approx([0, 0, 0])


@given(st.lists(st.floats(-0.47, 0.47), min_size=3, max_size=3))
def test_voxel_of_and_centre_agree(point) -> None:
    g = VoxelGrid()
    idx, inside = g.voxel_of(point)
    assert inside and np.all(np.abs(g.centre(idx) - point) <= g.cell_size / 2 + 1e-12)
    _, outside = g.voxel_of([0.5, 0.0, 0.0])
    assert not outside


def test_bad_grids_are_rejected() -> None:
    with pytest.raises(ValueError):
        VoxelGrid(cells=(1, 4, 4))
    with pytest.raises(ValueError):
        VoxelGrid(cell_size=-0.01)


# -- obstacles -----------------------------------------------------------------------


@given(st.data(), poses, mounts(), st.floats(0.0, 0.06))
@settings(max_examples=60)
def test_obstacle_voxels_match_the_distance_to_the_inflated_prism(
    data, pose, mount, inflate
) -> None:
    ob = data.draw(obstacles_near(pose))
    mask = obstacle_voxels(world_of(ob), pose, mount, SMALL, inflate, bounds=False)
    d = ob.distance(voxel_centres_in_world(SMALL, pose, mount))
    threshold = inflate + SMALL.half_diagonal
    clear = np.abs(d - threshold) > 1e-8
    # every voxel whose centre lies inside the inflated obstacle is marked ...
    assert np.all(mask[d <= inflate])
    # ... none whose centre is farther than the inflation plus half a diagonal ...
    assert not np.any(mask[(d > threshold) & clear])
    # ... and exactly those within it
    assert np.array_equal(mask[clear], (d <= threshold)[clear])


@given(st.data(), poses, mounts(), st.floats(0.0, 0.05), st.integers(0, 2**32 - 1))
@settings(max_examples=40)
def test_every_voxel_the_inflated_obstacle_reaches_into_is_marked(data, pose, mount, inflate, seed):
    """Independent of the distance code: sample points of the inflated prism."""
    ob = data.draw(obstacles_near(pose))
    mask = obstacle_voxels(world_of(ob), pose, mount, SMALL, inflate, bounds=False)
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = ob.footprint_bounds
    pts = rng.uniform([x0, y0, ob.z_min], [x1, y1, ob.z_max], (3000, 3))
    pts = pts[ob.contains(pts)]
    offsets = rng.normal(size=pts.shape)
    offsets *= (inflate * rng.uniform(0, 1, len(pts)) ** (1 / 3))[:, None] / np.linalg.norm(
        offsets, axis=1, keepdims=True
    )
    idx, inside = SMALL.voxel_of(transform_points(world_in_manip(pose, mount), pts + offsets))
    hit = idx[inside]
    assert np.all(mask[hit[:, 0], hit[:, 1], hit[:, 2]])


def test_obstacle_voxels_on_the_thesis_cube() -> None:
    w = load_world("experiment2")
    pose = (8.0, 7.5, 0.0)  # at the drop-off, facing the table
    g = VoxelGrid()
    mask = obstacle_voxels(w, pose, thesis_mount(), g, 0.02)
    centres = voxel_centres_in_world(g, pose, thesis_mount())
    d = np.min([ob.distance(centres) for ob in w.obstacles.values()], axis=0)
    b = w.bounds
    wall = np.min(
        [
            centres[..., 0] - b.x[0],
            b.x[1] - centres[..., 0],
            centres[..., 1] - b.y[0],
            b.y[1] - centres[..., 1],
            centres[..., 2] - b.z[0],
            b.z[1] - centres[..., 2],
        ],
        axis=0,
    )
    threshold = 0.02 + g.half_diagonal
    expected = (d <= threshold) | (wall <= threshold)
    clear = (np.abs(d - threshold) > 1e-8) & (np.abs(wall - threshold) > 1e-8)
    assert np.array_equal(mask[clear], expected[clear])
    # the drop-off table, a floor block, is an arm obstacle where the arm reaches it
    table = w.obstacles["table"]
    assert mask[table.distance(centres) == 0].all() and (table.distance(centres) == 0).any()
    # and the floor is one too, unless asked not to
    below = centres[..., 2] < 0
    assert mask[below].all()
    deep = centres[..., 2] < -threshold - 1e-8
    assert not obstacle_voxels(w, pose, thesis_mount(), g, 0.02, bounds=False)[deep].any()


def test_obstacles_out_of_reach_mark_nothing() -> None:
    w = load_world("experiment2")
    assert not obstacle_voxels(w, (2.0, 2.0, 0.3), thesis_mount(), bounds=False).any()
    assert not obstacle_voxels(
        load_world("open"), (5.0, 5.0, 1.0), thesis_mount(), inflate=0.0, bounds=False
    ).any()


def test_the_arm_sees_the_shelf_only_when_under_it() -> None:
    w = load_world("experiment2")
    g = VoxelGrid()
    under = obstacle_voxels(w, (6.5, 6.0, 0.0), thesis_mount(), g, bounds=False)
    centres = voxel_centres_in_world(g, (6.5, 6.0, 0.0), thesis_mount())
    assert under[w.obstacles["shelf"].distance(centres) == 0].all()
    assert not under[centres[..., 2] < 0.3].any()  # nothing low: the base passes under


def test_bad_inflation_is_a_parameter_error() -> None:
    with pytest.raises(ParameterError):
        obstacle_voxels(load_world("open"), (5, 5, 0), thesis_mount(), inflate=-0.01)


# -- goals ---------------------------------------------------------------------------


@st.composite
def targets_near(draw, pose):
    def near() -> tuple[float, float, float]:
        return (
            pose[0] + draw(st.floats(-0.5, 0.5)),
            pose[1] + draw(st.floats(-0.5, 0.5)),
            draw(st.floats(0.0, 0.6)),
        )

    kind = draw(st.sampled_from(["point", "line", "box", "sphere"]))
    if kind == "point":
        return PointTarget(point=near())
    if kind == "line":
        a = near()
        b = tuple(v + draw(st.floats(0.01, 2.0)) * s for v, s in zip(a, (1, -1, 0.1), strict=True))
        return LineTarget(line=(a, b))
    if kind == "box":
        lo = near()
        return BoxTarget(box=(lo, tuple(v + draw(st.floats(0.01, 0.4)) for v in lo)))
    return SphereTarget(sphere=near(), radius=draw(st.floats(0.01, 0.3)))


@given(st.data(), poses, mounts(), st.floats(0.0, 0.1))
@settings(max_examples=80)
def test_goal_voxels_are_the_voxels_near_the_target(data, pose, mount, tol) -> None:
    target = data.draw(targets_near(pose))
    mask = goal_voxels(target, pose, mount, SMALL, tol)
    d, _ = goal_distance(target, voxel_centres_in_world(SMALL, pose, mount))
    threshold = max(tol, SMALL.half_diagonal)
    clear = np.abs(d - threshold) > 1e-8
    assert np.array_equal(mask[clear], (d <= threshold)[clear])
    # every voxel the target passes through is a goal, however thin the target
    if isinstance(target, LineTarget):
        pts = target.start + np.linspace(0, 1, 500)[:, None] * (target.end - target.start)
    elif isinstance(target, PointTarget):
        pts = np.array([target.point])
    else:
        pts = np.array([target.centre])
    idx, inside = SMALL.voxel_of(transform_points(world_in_manip(pose, mount), pts))
    hit = idx[inside]
    assert np.all(mask[hit[:, 0], hit[:, 1], hit[:, 2]])


def test_the_experiment1_line_is_reachable_at_a_and_out_of_the_cube_at_b() -> None:
    w = load_world("experiment1")
    line = w.cartesian_target("line")
    at_a = goal_voxels(line, (2.0, 3.0, 0.0), thesis_mount())
    at_b = goal_voxels(line, (8.0, 3.0, 0.0), thesis_mount())
    assert at_a.sum() > 100 and not at_b.any()


def test_goal_tolerance_defaults_to_the_targets() -> None:
    p = PointTarget(point=(5.3, 5.0, 0.2), tolerance=0.05)
    loose = goal_voxels(p, (5, 5, 0), thesis_mount())
    tight = goal_voxels(p, (5, 5, 0), thesis_mount(), tolerance=0.0)
    assert tight.sum() <= 8 and loose.sum() > 400 and np.all(loose[tight])


def test_goal_voxels_need_a_cartesian_target() -> None:
    w = load_world("experiment2")
    for name in ("stow", "pickup"):
        with pytest.raises(BindingError):
            goal_voxels(w.target(name), (2.6, 7.5, 0.0), thesis_mount())
    with pytest.raises(ParameterError):
        goal_voxels(w.cartesian_target("grasp"), (2.6, 7.5, 0.0), thesis_mount(), tolerance=-1)
