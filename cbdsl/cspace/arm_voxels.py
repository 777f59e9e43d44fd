"""The voxel masks the arm's links are tested against: fixed ones, and the world's at a pose.

The arm's obstacle cells (:mod:`cbdsl.cspace.arm`) come from testing every link
of every joint cell against voxel masks in the manipulator-base frame. Because
the base moves in the plane (it translates in x, y and turns about z), some
obstacles sit still in that frame whatever the base pose, and are voxelised and
mapped to joint cells once:

* the **floor** and the **ceiling** (the world's z bounds): horizontal planes
  stay horizontal planes at the same height;
* the robot's own **base body**: the footprint (circle or polygon, base frame)
  extruded from the floor to :func:`body_top`.

Everything else moves with the base and is voxelised at each base pose: the
world's obstacle prisms and its four side walls (:func:`world_masks`).

Every mask is conservative in :func:`~cbdsl.cspace.voxels.obstacle_voxels`'s
sense: a voxel is occupied when its centre lies within ``inflate`` plus half a
voxel diagonal of the obstacle, where ``inflate`` is the link radius plus
:data:`POINT_SLACK`. One mask per distinct link radius, so each link is tested
against obstacles grown by its own radius.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from cbdsl.cspace import voxel_kernels
from cbdsl.cspace.frames import base_pose_matrix, check_rigid, manip_in_world, transform_points
from cbdsl.cspace.voxels import ROUNDING_SLACK, VoxelGrid, obstacle_voxels
from cbdsl.geometry import polygon
from cbdsl.robot.description import BaseSpec
from cbdsl.world.world import World

__all__ = [
    "FixedVoxels",
    "POINT_SLACK",
    "body_top",
    "side_wall_voxels",
    "world_masks",
]

#: Added to every link radius [m] before voxelising: the lookup tables store link
#: points as float32, which rounds a coordinate of 0.5 m by at most 3e-8 m.
POINT_SLACK = 1e-6

#: Beyond the world in x and y for the floor and ceiling planes [m].
_FAR = 1e9


def body_top(base: BaseSpec, mount: np.ndarray) -> float:
    """Height [m] of the base body's top face, as the arm's obstacle.

    The base's height, or the arm's mount height when the mount sits lower (the
    thesis robot: Appendix A mounts the arm 0.1195 m up, inside the Pioneer's
    0.215 m): the arm stands on the body, and a body reaching above its shoulder
    would block every configuration.
    """
    return min(float(base.height), float(mount[2, 3]))


def _footprint_distance(base: BaseSpec, xy: np.ndarray) -> np.ndarray:
    """Distance [m] from points ``(..., 2)`` (base frame) to the filled footprint (0 inside)."""
    poly = base.footprint_polygon
    if poly is not None:
        return polygon.distance(np.asarray(poly, dtype=float), xy)
    radius = base.footprint_radius
    assert radius is not None  # a BaseSpec has exactly one of footprint and footprint_radius
    return np.maximum(np.hypot(xy[..., 0], xy[..., 1]) - float(radius), 0.0)


class FixedVoxels:
    """Distances [m] from every voxel centre to the obstacles fixed in the manip-base frame.

    Built once per lookup table and world height range; :meth:`masks` thresholds
    them for a link radius. ``floor`` and ``ceiling`` are world heights [m] (the
    base frame's z is the world's), ``base`` the robot's base (``None``: no body).
    """

    def __init__(
        self,
        grid: VoxelGrid,
        mount: ArrayLike,
        floor: float,
        ceiling: float,
        base: BaseSpec | None,
    ) -> None:
        self.grid = grid
        mount = check_rigid(mount)
        idx = np.stack(np.meshgrid(*(np.arange(n) for n in grid.cells), indexing="ij"), axis=-1)
        centres = transform_points(mount, grid.centre(idx))  # base frame
        z = centres[..., 2]
        self.bounds = np.minimum(z - floor, ceiling - z)
        if base is None:
            self.body = None
        else:
            top = body_top(base, mount)
            dxy = _footprint_distance(base, centres[..., :2])
            dz = np.maximum(np.maximum(z - top, -z), 0.0)
            self.body = np.hypot(dxy, dz)

    def threshold(self, radius: float) -> float:
        """The centre distance [m] within which a voxel is occupied, for a link of ``radius``."""
        return radius + POINT_SLACK + self.grid.half_diagonal + ROUNDING_SLACK

    def masks(self, radius: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Occupied voxels of the floor and ceiling, and of the base body, for ``radius`` [m]."""
        t = self.threshold(radius)
        body = None if self.body is None else self.body <= t
        return self.bounds <= t, body


def _placement(
    grid: VoxelGrid, base_pose: ArrayLike, mount: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Voxel centres as ``w0 + i·a + j·b + k·c`` in the world (the kernels' arguments), and T."""
    T = manip_in_world(base_pose, mount)
    R, t = T[:3, :3], T[:3, 3]
    h = grid.cell_size
    w0 = np.ascontiguousarray(R @ (grid.lower + 0.5 * h) + t)
    a, b, c = (np.ascontiguousarray(R[:, axis] * h) for axis in range(3))
    return w0, a, b, c, T


def side_wall_voxels(
    world: World, base_pose: ArrayLike, mount: ArrayLike, grid: VoxelGrid, inflate: float
) -> np.ndarray | None:
    """Voxels within ``inflate`` + half a diagonal of the world's four side walls, or ``None``.

    ``None`` (nothing to mark) when the whole cube lies that far inside the
    world's x-y bounds, the usual case. The floor and ceiling are left out: they
    are fixed in the manip-base frame (:class:`FixedVoxels`).
    """
    mount = check_rigid(mount)
    w0, a, b, c, T = _placement(grid, base_pose, mount)
    threshold = inflate + grid.half_diagonal + ROUNDING_SLACK
    lo, hi = world.bounds.lower[:2], world.bounds.upper[:2]
    corners = np.array(list(itertools.product(*zip(grid.lower, grid.upper, strict=True))))
    xy = transform_points(T, corners)[:, :2]
    if np.all(xy > lo + threshold) and np.all(xy < hi - threshold):
        return None
    mask = grid.empty()
    bmin = np.array([lo[0], lo[1], -_FAR])
    bmax = np.array([hi[0], hi[1], _FAR])
    cells = np.array(grid.cells, dtype=np.int64)
    voxel_kernels.mark_outside_box(
        mask, w0, a, b, c, np.zeros(3, np.int64), cells, bmin, bmax, threshold
    )
    return mask


def world_masks(
    world: World,
    base_pose: ArrayLike,
    mount: ArrayLike,
    grid: VoxelGrid,
    radii: Sequence[float],
    *,
    bounds: bool = True,
) -> list[np.ndarray]:
    """The world's moving obstacles as voxels at ``base_pose``, one mask per link radius [m].

    Each mask is :func:`~cbdsl.cspace.voxels.obstacle_voxels` without the
    world's bounds, inflated by the radius plus :data:`POINT_SLACK`, joined (with
    ``bounds``) by the four side walls. The floor and ceiling are not included.
    """
    base_pose_matrix(base_pose)  # validates the pose
    out = []
    for radius in radii:
        inflate = float(radius) + POINT_SLACK
        mask = obstacle_voxels(world, base_pose, mount, grid, inflate, bounds=False)
        if bounds:
            walls = side_wall_voxels(world, base_pose, mount, grid, inflate)
            if walls is not None:
                mask |= walls
        out.append(mask)
    return out
