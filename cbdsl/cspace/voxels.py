"""The Cartesian side of the arm's C-space mapping: obstacles and goals as voxels.

The thesis maps the arm's obstacles and goals into its joint grid through lookup
tables between joint cells and 10 mm Cartesian cells of a 960 mm cube in the
manipulator-base frame (section 5.1.1.1, Table 5.1). The joint side of those
tables comes from forward kinematics (a later stage); this module fills the
Cartesian side for the current base pose:

* :class:`VoxelGrid`: a box of cubic voxels in the manip-base frame; index
  ``[i, j, k]`` runs along that frame's x, y and z. ``VoxelGrid()`` is the
  thesis's cube, 96 × 96 × 96 cells of 0.01 m centred on the manipulator base.
  An arm's lookup tables size theirs from the arm's reach instead
  (:func:`fit_voxel_grid`): the box of every link point at every joint cell
  centre, so no obstacle a link can meet lies outside it.
* :func:`obstacle_voxels`: every obstacle prism of the world (and, by default,
  the world's walls, floor and ceiling), carried into the manip-base frame at a
  base pose, inflated by a link radius, voxelised **conservatively**: a voxel is
  marked when its centre lies within ``inflate`` plus half a voxel diagonal
  (√3/2 · 0.01 m ≈ 8.7 mm) of the obstacle, so every voxel that any part of the
  inflated obstacle reaches into is marked (and a few that only nearly do).
* :func:`goal_voxels`: a Cartesian target (point → ball, line → capsule, box,
  sphere) as voxels whose centre lies within ``max(tolerance, half diagonal)``
  of it, so every voxel the target passes through is a goal, however thin.

Purely geometric: the arm side never asks whether an obstacle "affects the
arm"; a floor block is marked where it is. Both functions cull each shape to
its bounding box carried into the grid before the numba kernels in
:mod:`cbdsl.cspace.voxel_kernels` test individual voxels, so obstacles out of
reach cost nothing.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydantic import BaseModel, ConfigDict, Field, model_validator

from cbdsl.cspace import voxel_kernels as kernels
from cbdsl.cspace.frames import invert, manip_in_world, transform_points
from cbdsl.errors import BindingError, ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.world.targets import (
    BoxTarget,
    CartesianTarget,
    LineTarget,
    PointTarget,
    SphereTarget,
)
from cbdsl.world.world import World

__all__ = [
    "AUTO_CELL_SIZE",
    "AUTO_VOXEL_BUDGET",
    "ROUNDING_SLACK",
    "VoxelGrid",
    "fit_voxel_grid",
    "goal_voxels",
    "obstacle_voxels",
]

#: Added to every threshold [m] so that rounding never drops a voxel that a shape
#: only just touches (a point on a voxel's corner is exactly half a diagonal away).
ROUNDING_SLACK = 1e-9


class VoxelGrid(BaseModel):
    """A box of cubic voxels in the manipulator-base frame.

    ``cells`` per axis, ``cell_size`` [m], ``origin`` the lower corner [m]
    (default: the cube centred on the manipulator base).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    cells: tuple[int, int, int] = (96, 96, 96)
    cell_size: float = Field(default=0.01, gt=0.0)
    origin: tuple[float, float, float] = (-0.48, -0.48, -0.48)
    """The lower corner [m]; not given, ``_centred_by_default`` centres the box of the
    given ``cells`` and ``cell_size`` on the base (this default is that of the defaults)."""

    @model_validator(mode="before")
    @classmethod
    def _centred_by_default(cls, data: Any) -> Any:
        if isinstance(data, dict) and "origin" not in data:
            cells = data.get("cells", (96, 96, 96))
            size = data.get("cell_size", 0.01)
            # on bad cells or size, leave it to the field validators to report them
            with contextlib.suppress(TypeError, ValueError):
                data = {**data, "origin": tuple(-0.5 * float(n) * float(size) for n in cells)}
        return data

    @model_validator(mode="after")
    def _positive_cells(self) -> VoxelGrid:
        if min(self.cells) < 2:
            raise ValueError(f"a voxel grid needs at least two cells per axis, not {self.cells}")
        return self

    @property
    def lower(self) -> np.ndarray:
        """Lower corner [m, manip-base frame]."""
        return np.array(self.origin, dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """Upper corner [m, manip-base frame]."""
        return self.lower + self.cell_size * np.array(self.cells, dtype=float)

    @property
    def half_diagonal(self) -> float:
        """Half a voxel's space diagonal, √3/2 · cell_size [m]."""
        return 0.5 * math.sqrt(3.0) * self.cell_size

    @property
    def size(self) -> int:
        """Number of voxels."""
        return self.cells[0] * self.cells[1] * self.cells[2]

    def centres(self, axis: int) -> np.ndarray:
        """Voxel-centre coordinates along one axis [m]."""
        return self.origin[axis] + (np.arange(self.cells[axis]) + 0.5) * self.cell_size

    def centre(self, index: ArrayLike) -> np.ndarray:
        """Centre(s) [m, manip-base frame] of voxel index (or index rows) ``(i, j, k)``."""
        return self.lower + (np.asarray(index, dtype=float) + 0.5) * self.cell_size

    def voxel_of(self, points: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The voxel index holding each point (manip-base frame) and whether it is inside."""
        p = np.asarray(points, dtype=float)
        idx = np.floor((p - self.lower) / self.cell_size).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.array(self.cells)), axis=-1)
        return idx, inside

    def grid_spec(self) -> GridSpec:
        """The same cells as a :class:`~cbdsl.fields.grid.GridSpec` (for the lookup tables)."""
        return GridSpec(
            cells=self.cells, lower=tuple(self.lower.tolist()), upper=tuple(self.upper.tolist())
        )

    def empty(self) -> np.ndarray:
        """An all-false mask of this grid's shape."""
        return np.zeros(self.cells, dtype=np.bool_)


#: The voxel edge [m] of a voxel map sized from the arm's reach (the thesis's 10 mm).
AUTO_CELL_SIZE = 0.01

#: The most voxels of a map sized from the reach when the file gives no ``cell_size``:
#: the thesis cube's 96³. A longer arm gets larger voxels rather than more of them, so
#: the per-pose cost of mapping obstacles stays that of the thesis arm.
AUTO_VOXEL_BUDGET = 96**3


def fit_voxel_grid(
    lower: ArrayLike,
    upper: ArrayLike,
    cell_size: float | None = None,
    budget: int = AUTO_VOXEL_BUDGET,
) -> VoxelGrid:
    """The voxel box holding the points box ``[lower, upper]`` [m] with a voxel to spare.

    With ``cell_size`` [m] the voxels have that edge; without, :data:`AUTO_CELL_SIZE`
    grown (to a whole tenth of a millimetre) until the box has at most ``budget``
    voxels. The voxels lie on the lattice of the frame's origin (corners at whole
    multiples of the edge), so a fitted box cuts the thesis cube's voxels, never
    shifts them: where the two overlap they mark the same obstacles.
    """
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)

    def corners(h: float) -> tuple[np.ndarray, np.ndarray]:
        first = np.floor(lo / h).astype(np.int64) - 1
        last = np.maximum(np.ceil(hi / h).astype(np.int64) + 1, first + 2)
        return first, last - first

    h = float(cell_size) if cell_size is not None else AUTO_CELL_SIZE
    if cell_size is None:
        while math.prod(corners(h)[1].tolist()) > budget:
            grow = (math.prod(corners(h)[1].tolist()) / budget) ** (1.0 / 3.0)
            h = math.ceil(h * max(grow, 1.0001) * 1e4) / 1e4
    first, cells = corners(h)
    return VoxelGrid(
        cells=tuple(int(n) for n in cells),
        cell_size=h,
        origin=tuple(float(i * h) for i in first),
    )


class _Placement:
    """A voxel grid placed in the world: the affine map from index to world point."""

    def __init__(self, grid: VoxelGrid, base_pose: ArrayLike, mount: ArrayLike) -> None:
        self.grid = grid
        world_from_manip = manip_in_world(base_pose, mount)
        self.manip_from_world = invert(world_from_manip)
        R, t = world_from_manip[:3, :3], world_from_manip[:3, 3]
        h = grid.cell_size
        self.w0 = np.ascontiguousarray(R @ (grid.lower + 0.5 * h) + t)
        self.a = np.ascontiguousarray(R[:, 0] * h)
        self.b = np.ascontiguousarray(R[:, 1] * h)
        self.c = np.ascontiguousarray(R[:, 2] * h)
        self.corners = transform_points(world_from_manip, _box_corners(grid.lower, grid.upper))

    def window(
        self, lo: np.ndarray, hi: np.ndarray, threshold: float
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """Index range ``[i0, i1)`` of the voxels whose centre may lie within ``threshold``
        of the world box ``[lo, hi]``, or ``None`` when there are none."""
        pts = transform_points(self.manip_from_world, _box_corners(lo - threshold, hi + threshold))
        g = self.grid
        first = np.floor((pts.min(axis=0) - g.lower) / g.cell_size - 0.5).astype(np.int64)
        last = np.ceil((pts.max(axis=0) - g.lower) / g.cell_size - 0.5).astype(np.int64)
        i0 = np.clip(first, 0, np.array(g.cells))
        i1 = np.clip(last + 1, 0, np.array(g.cells))
        if np.any(i1 <= i0):
            return None
        return i0, i1

    def args(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.w0, self.a, self.b, self.c


def _box_corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 8 corners of the axis-aligned box ``[lo, hi]``, shape ``(8, 3)``."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    pick = np.array(list(itertools.product((0, 1), repeat=3)), dtype=bool)
    return np.where(pick, hi, lo)


def obstacle_voxels(
    world: World,
    base_pose: ArrayLike,
    mount: ArrayLike,
    voxel_grid: VoxelGrid | None = None,
    inflate: float = 0.0,
    *,
    bounds: bool = True,
) -> np.ndarray:
    """Voxels of ``voxel_grid`` that the world's obstacles occupy, seen from the arm.

    ``base_pose`` is ``(x [m], y [m], θ [rad])``, ``mount`` the 4 × 4
    ``T_base_manip`` (see :mod:`cbdsl.cspace.frames`), ``inflate`` [m] the link
    radius every obstacle grows by. Conservative: every voxel that the inflated
    obstacle reaches into is marked. With ``bounds`` the world's walls, floor and
    ceiling count as obstacles too (the arm may not reach out of the world).
    Returns a bool array of shape ``voxel_grid.cells``.
    """
    grid = voxel_grid or VoxelGrid()
    if not (math.isfinite(inflate) and inflate >= 0.0):
        raise ParameterError(f"inflate must be a finite distance ≥ 0 [m], not {inflate}")
    place = _Placement(grid, base_pose, mount)
    mask = grid.empty()
    threshold = inflate + grid.half_diagonal + ROUNDING_SLACK
    for ob in world.obstacles.values():
        x0, y0, x1, y1 = ob.footprint_bounds
        lo, hi = np.array([x0, y0, ob.z_min]), np.array([x1, y1, ob.z_max])
        win = place.window(lo, hi, threshold)
        if win is None:
            continue
        v = np.ascontiguousarray(ob.footprint)
        kernels.mark_prism(
            mask, *place.args(), *win, v[:, 0].copy(), v[:, 1].copy(), ob.z_min, ob.z_max, threshold
        )
    if bounds:
        _mark_walls(mask, place, world, threshold)
    return mask


def _mark_walls(mask: np.ndarray, place: _Placement, world: World, threshold: float) -> None:
    lo, hi = world.bounds.lower, world.bounds.upper
    # the whole grid deep inside the bounds (the usual case): nothing to mark
    if np.all(place.corners > lo + threshold) and np.all(place.corners < hi - threshold):
        return
    cells = np.array(place.grid.cells)
    kernels.mark_outside_box(mask, *place.args(), np.zeros(3, np.int64), cells, lo, hi, threshold)


def _target_tolerance(target: CartesianTarget, tolerance: float | None) -> float:
    tol = tolerance if tolerance is not None else (target.tolerance or 0.0)
    if not (math.isfinite(tol) and tol >= 0.0):
        raise ParameterError(f"tolerance must be a finite distance ≥ 0 [m], not {tol}")
    return tol


def goal_voxels(
    target: CartesianTarget,
    base_pose: ArrayLike,
    mount: ArrayLike,
    voxel_grid: VoxelGrid | None = None,
    tolerance: float | None = None,
) -> np.ndarray:
    """Voxels of ``voxel_grid`` that count as reaching ``target`` from ``base_pose``.

    A voxel is a goal when its centre lies within ``max(tolerance, half a voxel
    diagonal)`` [m] of the target (a ball round a point, a capsule round a line,
    the grown box or sphere), so every voxel the target passes through is
    marked. ``tolerance`` defaults to the target's own, else 0. The mask is empty
    when the target is out of the grid from this base pose.
    """
    if not isinstance(target, PointTarget | LineTarget | SphereTarget | BoxTarget):
        kind = getattr(target, "kind", type(target).__name__)
        raise BindingError(
            f"the arm's Cartesian goals are points, lines, boxes or spheres, not a {kind} target",
            expected=("a point, line, box or sphere target",),
        )
    grid = voxel_grid or VoxelGrid()
    threshold = max(_target_tolerance(target, tolerance), grid.half_diagonal) + ROUNDING_SLACK
    place = _Placement(grid, base_pose, mount)
    mask = grid.empty()
    if isinstance(target, PointTarget | LineTarget):
        a, b = target.bounds if isinstance(target, PointTarget) else (target.start, target.end)
        win = place.window(np.minimum(a, b), np.maximum(a, b), threshold)
        if win is not None:
            kernels.mark_segment(mask, *place.args(), *win, a, b, threshold)
    elif isinstance(target, SphereTarget):
        c, r = target.centre, target.radius
        win = place.window(c - r, c + r, threshold)
        if win is not None:
            kernels.mark_segment(mask, *place.args(), *win, c, c, r + threshold)
    else:
        lo, hi = target.bounds
        win = place.window(lo, hi, threshold)
        if win is not None:
            kernels.mark_box(mask, *place.args(), *win, lo, hi, threshold)
    return mask
