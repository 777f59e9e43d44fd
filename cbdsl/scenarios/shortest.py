"""The shortest collision-free path of a disc-shaped base on a fine grid.

The base turns freely, so its C-space is the plane minus every base obstacle
(``affects_base``) grown by the footprint's swing radius, and minus a band of
that radius along the world's bounds. :func:`clearance_grid` evaluates the
clearance (distance to the nearest obstacle or bound [m], exact up to :data:`CAP`) at the centre
of every cell of a fine grid (2 cm by default); a cell is free when its
clearance exceeds the radius.

:func:`shortest_path` runs Dijkstra over the free cells with a 16-neighbourhood
(the 8 king moves and the 8 knight moves, a knight move only when both cells it
passes are free), then shortens the cell path by string pulling (a vertex is
skipped when every cell the straight segment past it crosses is free). The
result is a collision-free polyline up to the grid's resolution, so its length
is an upper bound of the true shortest length: a 16-neighbourhood overestimates
a straight run by at most 2.7 %, string pulling removes most of that. The
denominator of the suite's path ratio is this length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cbdsl.geometry.polygon import distance
from cbdsl.world import World, affects_base

__all__ = ["ClearanceGrid", "ShortestPath", "clearance_grid", "shortest_path"]

#: Fine-grid cell size [m].
DEFAULT_CELL = 0.02
#: Clearances are exact up to this [m] (far more than any footprint radius).
CAP = 1.0

_MOVES = np.array(
    [
        *((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)),
        *((1, 2), (2, 1), (-1, 2), (-2, 1), (1, -2), (2, -1), (-1, -2), (-2, -1)),
    ],
    dtype=np.int64,
)


@dataclass(frozen=True)
class ClearanceGrid:
    """Clearance [m] at cell centres ``lower + (i + ½)·cell`` (i along x, j along y)."""

    clearance: np.ndarray
    lower: tuple[float, float]
    cell: float

    def centre(self, i: int, j: int) -> np.ndarray:
        """The world position [m] of cell (i, j)'s centre."""
        x0, y0 = self.lower
        return np.array([x0 + (i + 0.5) * self.cell, y0 + (j + 0.5) * self.cell])

    def index(self, p) -> tuple[int, int]:
        """The cell holding world position ``p`` [m], clipped to the grid."""
        nx, ny = self.clearance.shape
        i = int(np.clip(np.floor((p[0] - self.lower[0]) / self.cell), 0, nx - 1))
        j = int(np.clip(np.floor((p[1] - self.lower[1]) / self.cell), 0, ny - 1))
        return i, j

    def at(self, points: np.ndarray) -> np.ndarray:
        """The clearance of the cells holding ``points`` (n, 2) [m]."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        nx, ny = self.clearance.shape
        i = np.clip(np.floor((p[:, 0] - self.lower[0]) / self.cell).astype(np.int64), 0, nx - 1)
        j = np.clip(np.floor((p[:, 1] - self.lower[1]) / self.cell).astype(np.int64), 0, ny - 1)
        return self.clearance[i, j]


def clearance_grid(
    world: World, base_height: float, cell: float = DEFAULT_CELL, cap: float = CAP
) -> ClearanceGrid:
    """Clearance [m] of every fine cell centre from the base obstacles and the bounds.

    Exact up to ``cap`` [m]; a cell farther than that from every obstacle holds
    ``cap`` or its distance to the bounds, whichever is smaller (each obstacle
    is evaluated only in its bounding box grown by ``cap``).
    """
    (x0, x1), (y0, y1) = world.bounds.x, world.bounds.y
    nx, ny = int(np.ceil((x1 - x0) / cell)), int(np.ceil((y1 - y0) / cell))
    xs = x0 + (np.arange(nx) + 0.5) * cell
    ys = y0 + (np.arange(ny) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    clear = np.minimum.reduce([gx - x0, x1 - gx, gy - y0, y1 - gy, np.full_like(gx, cap)])
    for ob in world.obstacles.values():
        if not affects_base(ob, base_height):
            continue
        bx0, by0, bx1, by1 = ob.footprint_bounds
        i = slice(*np.searchsorted(xs, [bx0 - cap, bx1 + cap]))
        j = slice(*np.searchsorted(ys, [by0 - cap, by1 + cap]))
        pts = np.stack([gx[i, j], gy[i, j]], axis=-1)
        if pts.size:
            np.minimum(clear[i, j], distance(ob.footprint, pts), out=clear[i, j])
    return ClearanceGrid(clear, (x0, y0), cell)


@numba.njit(cache=True, nogil=True)
def _dijkstra(free, start, goal, moves):  # pragma: no cover - compiled
    nx, ny = free.shape
    dist = np.full((nx, ny), np.inf)
    prev = np.full((nx, ny), -1, dtype=np.int64)
    dist[start[0], start[1]] = 0.0
    heap = [(0.0, start[0] * ny + start[1])]
    lengths = np.sqrt((moves[:, 0] ** 2 + moves[:, 1] ** 2).astype(np.float64))
    while heap:
        d, k = _heap_pop(heap)
        i, j = k // ny, k % ny
        if d > dist[i, j]:
            continue
        if i == goal[0] and j == goal[1]:
            break
        for m in range(moves.shape[0]):
            di, dj = moves[m, 0], moves[m, 1]
            a, b = i + di, j + dj
            if a < 0 or a >= nx or b < 0 or b >= ny or not free[a, b]:
                continue
            if abs(di) + abs(dj) == 3:  # a knight move passes two more cells
                si, sj = (di // 2, 0) if abs(di) == 2 else (0, dj // 2)
                if not free[i + si, j + sj] or not free[i + di - si, j + dj - sj]:
                    continue
            elif abs(di) + abs(dj) == 2 and not (free[i + di, j] and free[i, j + dj]):
                continue
            nd = d + lengths[m]
            if nd < dist[a, b]:
                dist[a, b] = nd
                prev[a, b] = k
                _heap_push(heap, (nd, a * ny + b))
    return dist, prev


@numba.njit(cache=True)
def _heap_push(heap, item):  # pragma: no cover - compiled
    heap.append(item)
    pos = len(heap) - 1
    while pos > 0:
        parent = (pos - 1) >> 1
        if heap[parent][0] <= item[0]:
            break
        heap[pos] = heap[parent]
        pos = parent
    heap[pos] = item


@numba.njit(cache=True)
def _heap_pop(heap):  # pragma: no cover - compiled
    last = heap.pop()
    if not heap:
        return last
    top = heap[0]
    n = len(heap)
    pos = 0
    while True:
        child = 2 * pos + 1
        if child >= n:
            break
        if child + 1 < n and heap[child + 1][0] < heap[child][0]:
            child += 1
        if heap[child][0] >= last[0]:
            break
        heap[pos] = heap[child]
        pos = child
    heap[pos] = last
    return top


@dataclass(frozen=True)
class ShortestPath:
    """A collision-free polyline from start to goal [m] and its length [m] (None: no path)."""

    length: float | None
    points: np.ndarray
    grid_length: float | None


def _visible(grid: ClearanceGrid, radius: float, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every cell segment ab passes through is free (a conservative supercover).

    Samples closer than a cell move each index by at most one; where both change
    between two samples the segment crossed one of the two side cells (or their
    shared corner), so both must be free.
    """
    n = max(2, int(np.ceil(np.linalg.norm(b - a) / (0.25 * grid.cell))) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    nx, ny = grid.clearance.shape
    i = np.clip(np.floor((pts[:, 0] - grid.lower[0]) / grid.cell).astype(np.int64), 0, nx - 1)
    j = np.clip(np.floor((pts[:, 1] - grid.lower[1]) / grid.cell).astype(np.int64), 0, ny - 1)
    free = grid.clearance > radius
    if not free[i, j].all():
        return False
    corner = (i[1:] != i[:-1]) & (j[1:] != j[:-1])
    return bool(
        free[i[1:][corner], j[:-1][corner]].all() and free[i[:-1][corner], j[1:][corner]].all()
    )


def _pull(grid: ClearanceGrid, radius: float, pts: np.ndarray) -> np.ndarray:
    """Greedy string pulling: from each kept vertex, jump to the farthest visible one."""
    out = [pts[0]]
    k = 0
    while k < len(pts) - 1:
        lo, hi = k + 1, len(pts) - 1
        while (
            lo < hi
        ):  # binary search for the farthest visible vertex (visibility is near-monotone)
            mid = (lo + hi + 1) // 2
            if _visible(grid, radius, pts[k], pts[mid]):
                lo = mid
            else:
                hi = mid - 1
        while lo > k + 1 and not _visible(grid, radius, pts[k], pts[lo]):
            lo -= 1
        out.append(pts[lo])
        k = lo
    return np.array(out)


def shortest_path(grid: ClearanceGrid, radius: float, start, goal) -> ShortestPath:
    """The shortest collision-free path [m] of a disc of ``radius`` [m] from ``start`` to ``goal``.

    The start and goal are the exact points; the path runs through fine-cell
    centres between them. No path (either end not free, or no connection):
    ``length`` None.
    """
    free = grid.clearance > radius
    s, g = grid.index(start), grid.index(goal)
    empty = np.zeros((0, 2))
    if not (free[s] and free[g]):
        return ShortestPath(None, empty, None)
    dist, prev = _dijkstra(free, np.array(s), np.array(g), _MOVES)
    if not np.isfinite(dist[g]):
        return ShortestPath(None, empty, None)
    ny = free.shape[1]
    cells = [g[0] * ny + g[1]]
    while prev[cells[-1] // ny, cells[-1] % ny] >= 0:
        cells.append(int(prev[cells[-1] // ny, cells[-1] % ny]))
    centres = np.array([grid.centre(k // ny, k % ny) for k in reversed(cells)])
    ends = np.asarray(start, float)[None, :2], np.asarray(goal, float)[None, :2]
    pts = np.vstack([ends[0], centres, ends[1]])
    grid_len = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    pulled = _pull(grid, radius, pts)
    length = float(np.linalg.norm(np.diff(pulled, axis=0), axis=1).sum())
    return ShortestPath(min(length, grid_len), pulled if length <= grid_len else pts, grid_len)
