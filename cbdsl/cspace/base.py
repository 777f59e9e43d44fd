"""The base's 2-D C-space: the world's x-y plane as a grid of obstacle and goal cells.

The thesis treats the base as holonomic and plans for it on a 49 × 49 grid over
the 10 m × 10 m world (cells of 0.204 m, section 5.1.1.1). The robot becomes a
point; obstacles grow by the robot's footprint:

* **Which obstacles.** Those that stop the base, by geometry
  (:func:`~cbdsl.world.obstacles.affects_base`: they start below the top of the
  base). Overhanging shelves are left to the arm.
* **Footprint.** A radius [m]. A polygon footprint (vertices in the base frame)
  is replaced by its circumscribed radius about the base origin, the radius it
  sweeps while turning on the spot: the base turns freely, so the C-space
  cannot depend on heading.
* **Which cells.** By default a cell is an obstacle when its **centre** lies
  within the footprint radius of the obstacle (or inside it). That is exact for
  the point the planner steers (the field is sampled at cell centres) and keeps
  narrow passages open at 49 × 49: a 1 m door through a wall leaves 0.48 m free
  for a 0.26 m base, two or three cell centres. ``conservative=True`` instead
  marks every cell that *any part of* reaches within the radius, which is
  safe for coarse grids but can close a passage a cell or two wider than the
  robot.
* **Bounds.** The world's edges are walls, inflated like obstacles.

Grids index ``[i, j]`` along x then y, the same order as
:class:`~cbdsl.fields.grid.GridSpec`'s dimensions. The mapping evaluates each
obstacle only on the window of cells its inflated bounding box covers, with the
numba kernel of :mod:`cbdsl.cspace.cell_kernels`, so a
1000 × 1000 grid costs milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from cbdsl.cspace import cell_kernels
from cbdsl.errors import BindingError, ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.geometry import polygon
from cbdsl.source import Span
from cbdsl.world.obstacles import Obstacle
from cbdsl.world.targets import BaseTarget
from cbdsl.world.world import World

__all__ = [
    "BaseMap",
    "DEFAULT_BASE_CELLS",
    "base_grid",
    "base_obstacles",
    "carried_arm_obstacles",
    "connected_cells",
    "footprint_radius",
    "hold_cells",
    "map_base",
]

#: The thesis's base grid: 49 × 49 cells over the world's x-y bounds.
DEFAULT_BASE_CELLS = (49, 49)


def footprint_radius(footprint: float | ArrayLike) -> float:
    """The radius [m] a footprint sweeps turning on the spot.

    A number is the radius itself; a polygon (``(n, 2)`` vertices [m] in the base
    frame, origin at the centre of rotation) gives its circumscribed radius, the
    largest vertex distance from the origin.
    """
    f = np.asarray(footprint, dtype=float)
    if f.ndim == 0:
        radius = float(f)
    elif f.ndim == 2 and f.shape[1] == 2 and len(f) >= 3:
        problem = polygon.polygon_problem(f)
        if problem:
            raise ParameterError(f"footprint polygon: {problem}")
        radius = float(np.linalg.norm(f, axis=1).max())
    else:
        raise ParameterError(
            f"a footprint is a radius [m] or polygon vertices of shape (n, 2), got shape {f.shape}"
        )
    if not (math.isfinite(radius) and radius >= 0.0):
        raise ParameterError(
            f"the footprint radius must be a finite distance ≥ 0 [m], not {radius}"
        )
    return radius


def base_grid(world: World, cells: tuple[int, int] = DEFAULT_BASE_CELLS) -> GridSpec:
    """The base's grid: ``cells`` over the world's x-y bounds [m]."""
    b = world.bounds
    return GridSpec(cells=tuple(cells), lower=(b.x[0], b.y[0]), upper=(b.x[1], b.y[1]))


def _axis_window(grid: GridSpec, axis: int, lo: float, hi: float) -> slice:
    """Cells along ``axis`` whose extent may come within reach of ``[lo, hi]``."""
    h = float(grid.spacing[axis])
    start = math.floor((lo - grid.lower[axis]) / h) - 1
    stop = math.ceil((hi - grid.lower[axis]) / h) + 1
    n = grid.cells[axis]
    return slice(min(max(start, 0), n), min(max(stop, 0), n))


def _mark_obstacle(
    mask: np.ndarray, grid: GridSpec, ob: Obstacle, radius: float, conservative: bool
) -> None:
    x0, y0, x1, y1 = ob.footprint_bounds
    hx, hy = (float(h) for h in grid.spacing)
    reach = radius + (math.hypot(hx, hy) if conservative else 0.0)
    wx = _axis_window(grid, 0, x0 - reach, x1 + reach)
    wy = _axis_window(grid, 1, y0 - reach, y1 + reach)
    if wx.start >= wx.stop or wy.start >= wy.stop:
        return
    v = ob.footprint
    cell_kernels.mark_cells(
        mask,
        float(grid.lower[0]),
        hx,
        float(grid.lower[1]),
        hy,
        wx.start,
        wx.stop,
        wy.start,
        wy.stop,
        np.ascontiguousarray(v[:, 0]),
        np.ascontiguousarray(v[:, 1]),
        float(radius),
        bool(conservative),
    )


def _mark_walls(mask: np.ndarray, grid: GridSpec, radius: float, conservative: bool) -> None:
    for axis in (0, 1):
        h = float(grid.spacing[axis])
        c = grid.lower[axis] + (np.arange(grid.cells[axis]) + 0.5) * h
        slack = h / 2 if conservative else 0.0
        near = (c - slack - grid.lower[axis] <= radius) | (grid.upper[axis] - c - slack <= radius)
        if axis == 0:
            mask[near, :] = True
        else:
            mask[:, near] = True


def base_obstacles(
    world: World,
    grid: GridSpec,
    radius: float,
    base_height: float,
    *,
    conservative: bool = False,
    walls: bool = True,
) -> np.ndarray:
    """Obstacle cells of the base's ``grid`` (bool, shape ``grid.cells``).

    ``radius`` is the footprint radius [m] (see :func:`footprint_radius`),
    ``base_height`` [m] the top of the base, which decides the obstacles that
    count. ``conservative`` and ``walls`` as in the module docstring.
    """
    if grid.ndim != 2:
        raise ParameterError(f"the base grid is 2-D (x, y), not {grid.ndim}-D")
    if not (math.isfinite(radius) and radius >= 0.0):
        raise ParameterError(
            f"the footprint radius must be a finite distance ≥ 0 [m], not {radius}"
        )
    if not (math.isfinite(base_height) and base_height > 0.0):
        raise ParameterError(f"the base height must be a finite height > 0 [m], not {base_height}")
    mask = np.zeros(grid.cells, dtype=bool)
    for ob in world.base_obstacles(base_height).values():
        _mark_obstacle(mask, grid, ob, radius, conservative)
    if walls:
        _mark_walls(mask, grid, radius, conservative)
    return mask


def carried_arm_obstacles(
    world: World, grid: GridSpec, reach: float, z_range: tuple[float, float]
) -> np.ndarray:
    """Base cells where an arm held rigidly in one posture could hit an obstacle (bool mask).

    The arm's links reach ``reach`` [m] horizontally from the base origin (their
    radius included) and span heights ``z_range`` [m] above the floor. Turning
    the base swings them round, so every obstacle whose z range meets theirs is
    grown by ``reach``, whatever the heading: a base may not stand where its
    carried arm could sweep into one. Conservative, like the cells themselves.
    """
    lo, hi = z_range
    mask = np.zeros(grid.cells, dtype=bool)
    for ob in world.obstacles.values():
        if ob.z_min < hi and ob.z_max > lo:
            _mark_obstacle(mask, grid, ob, reach, conservative=False)
    return mask


def hold_cells(grid: GridSpec, profile, samples: np.ndarray, base_height: float) -> np.ndarray:
    """Base cells from whose centre the hand can be on a Cartesian target (bool mask).

    ``profile`` is the arm's rotation-invariant (ρ, z) workspace
    (:class:`~cbdsl.cspace.reach.WorkspaceProfile`), ``samples`` (n, 3) [m] points
    over the target and ``base_height`` [m] the height of the profile's origin. A
    cell holds when its centre puts at least one sample inside the profile: from
    there some arm configuration puts the hand on the target, whatever the heading.
    """
    index = np.stack(np.meshgrid(*(np.arange(n) for n in grid.cells), indexing="ij"), axis=-1)
    centres = grid.centre(index.reshape(-1, 2))
    pts = np.asarray(samples, dtype=float).reshape(-1, 3)
    out = np.zeros(len(centres), dtype=bool)
    z = pts[:, 2] - base_height
    for start in range(0, len(pts), 64):  # bounded memory: cells × 64 distances at a time
        chunk = pts[start : start + 64]
        d = np.linalg.norm(centres[:, None, :] - chunk[None, :, :2], axis=-1)
        zz = np.broadcast_to(z[start : start + 64][None, :], d.shape)
        out |= profile.contains(d, zz).any(axis=1)
    return out.reshape(grid.cells)


def connected_cells(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The cells of ``free`` (bool mask) 4-connected to ``start`` (empty if it is not free)."""
    seen = np.zeros_like(free, dtype=bool)
    if not free[start]:
        return seen
    seen[start] = True
    stack = [start]
    nx, ny = free.shape
    while stack:
        i, j = stack.pop()
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < nx and 0 <= b < ny and free[a, b] and not seen[a, b]:
                seen[a, b] = True
                stack.append((a, b))
    return seen


@dataclass(frozen=True)
class BaseMap:
    """A world mapped into a base's C-space: the grid, its obstacle cells, and goals.

    Build it with :func:`map_base`. ``obstacles`` is read-only.
    """

    world: World
    grid: GridSpec
    obstacles: np.ndarray = field(repr=False)
    radius: float
    base_height: float
    conservative: bool = False

    def cell_of(self, xy: ArrayLike) -> tuple[int, int]:
        """The cell holding the position ``(x, y)`` [m] (clamped to the grid)."""
        i, j = self.grid.cell_of(np.asarray(xy, dtype=float))
        return i, j

    def is_free(self, xy: ArrayLike) -> bool:
        """Whether the cell holding ``(x, y)`` is free (and ``(x, y)`` lies in the grid)."""
        p = np.asarray(xy, dtype=float)
        return self.grid.contains(p) and not bool(self.obstacles[self.cell_of(p)])

    def goal_mask(
        self,
        target: str | BaseTarget | ArrayLike,
        tolerance: float | None = None,
        *,
        span: Span | None = None,
    ) -> np.ndarray:
        """Goal cells for a base target (by name, as a model, or a position ``(x, y)``).

        The cell holding the target, plus every free cell whose centre lies within
        ``tolerance`` [m] of it (default: the target's own tolerance, else none).
        Raises :class:`~cbdsl.errors.BindingError` naming the target when its own
        cell is an obstacle cell.
        """
        name, point, tol = self._resolve(target, tolerance, span)
        if not self.grid.contains(point):
            raise ParameterError(
                f"base goal {name} at ({point[0]:g}, {point[1]:g}) lies outside the grid "
                f"x [{self.grid.lower[0]:g}, {self.grid.upper[0]:g}], "
                f"y [{self.grid.lower[1]:g}, {self.grid.upper[1]:g}]"
            )
        cell = self.cell_of(point)
        if self.obstacles[cell]:
            raise BindingError(
                f"base target {name} at ({point[0]:g}, {point[1]:g}) is unreachable: its cell "
                f"{cell} is an obstacle cell once {self._blame(point)} grows by the "
                f"footprint radius {self.radius:g} m",
                span=span if span is not None else self._span(target),
                hint="move the target, or give the robot room around it",
            )
        mask = np.zeros(self.grid.cells, dtype=bool)
        if tol > 0.0:
            cx = self.grid.lower[0] + (np.arange(self.grid.cells[0]) + 0.5) * self.grid.spacing[0]
            cy = self.grid.lower[1] + (np.arange(self.grid.cells[1]) + 0.5) * self.grid.spacing[1]
            near = np.hypot(cx[:, None] - point[0], cy[None, :] - point[1]) <= tol
            mask |= near & ~self.obstacles
        mask[cell] = True
        return mask

    def _resolve(
        self, target: str | BaseTarget | ArrayLike, tolerance: float | None, span: Span | None
    ) -> tuple[str, np.ndarray, float]:
        if isinstance(target, str):
            model = self.world.base_target(target, span)
            name = repr(target)
        elif isinstance(target, BaseTarget):
            found = self._name_of(target)
            model, name = target, repr(found) if found else "(unnamed)"
        else:
            model, name = None, "(point)"
        if model is not None:
            point = model.position
            tol = tolerance if tolerance is not None else (model.tolerance or 0.0)
        else:
            point = np.asarray(target, dtype=float).reshape(2)
            tol = tolerance or 0.0
        if not (math.isfinite(tol) and tol >= 0.0):
            raise ParameterError(f"tolerance must be a finite distance ≥ 0 [m], not {tol}")
        return name, point, tol

    def _name_of(self, target: BaseTarget) -> str | None:
        """The world's name for a target model (the same object, else an equal one)."""
        for name, t in self.world.targets.items():
            if t is target:
                return name
        return next((n for n, t in self.world.targets.items() if t == target), None)

    def _span(self, target: object) -> Span | None:
        if isinstance(target, BaseTarget):
            target = self._name_of(target)
        if isinstance(target, str):
            return self.world.span_of("targets", target, "base")
        return None

    def _blame(self, point: np.ndarray) -> str:
        """The base obstacle (or the world's edge) nearest to ``point``, in words."""
        best, what = np.inf, "the world's edge"
        b = self.world.bounds
        edge = min(point[0] - b.x[0], b.x[1] - point[0], point[1] - b.y[0], b.y[1] - point[1])
        best = edge
        for name, ob in self.world.base_obstacles(self.base_height).items():
            d = float(polygon.distance(ob.footprint, point))
            if d < best:
                best, what = d, f"obstacle {name!r}"
        return what


def map_base(
    world: World,
    footprint: float | ArrayLike,
    base_height: float,
    cells: tuple[int, int] = DEFAULT_BASE_CELLS,
    *,
    conservative: bool = False,
) -> BaseMap:
    """Map ``world`` into the C-space of a base with this footprint and height [m]."""
    radius = footprint_radius(footprint)
    grid = base_grid(world, cells)
    obstacles = base_obstacles(world, grid, radius, base_height, conservative=conservative)
    obstacles.flags.writeable = False
    return BaseMap(world, grid, obstacles, radius, base_height, conservative)
