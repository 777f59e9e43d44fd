"""Which cells are obstacles, goals, free or cut off, and how far each is from a goal.

Everything here works on the flat (C-order) index of a cell. The neighbours of a
cell are its ``2n`` axis neighbours; one that would lie outside the grid is the
*artificial boundary* of thesis section 5.1.1.1, held at the obstacle value. A
per-cell bit mask (:func:`neighbour_bits`) records which axis neighbours exist,
so that no kernel ever divides a flat index to find a coordinate.

:func:`classify` is a breadth-first search from the goal cells through the
non-obstacle cells. It marks free cells that no goal can be reached from as
:attr:`CellStatus.UNREACHABLE` (they keep the obstacle value and are never
relaxed) and returns each reachable cell's distance to the nearest goal in
axis steps, which seeds the initial guess and orders the wide-range relaxation.

:func:`anchored` finds, for the Neumann boundary condition, the free cells that
can reach the artificial boundary through free cells. The others — a region
walled in by obstacles, or a pocket whose only way out is through a goal — see
no cell held at the obstacle value in the Neumann problem, so their exact
Neumann potential is flat at the goal value.

Kernels index with unsigned integers: numba then emits no negative-index
wrap-around code, which otherwise blocks vectorisation and costs a factor of 4.
"""

from __future__ import annotations

from enum import IntEnum

import numba as nb
import numpy as np

__all__ = ["CellStatus", "advance", "anchored", "axis_bits", "classify", "neighbour_bits"]


class CellStatus(IntEnum):
    """What a cell is, as stored in a field's ``status`` array (``uint8``)."""

    OBSTACLE = 0
    GOAL = 1
    FREE = 2
    UNREACHABLE = 3


_OBSTACLE = np.uint8(CellStatus.OBSTACLE)
_GOAL = np.uint8(CellStatus.GOAL)
_FREE = np.uint8(CellStatus.FREE)
_UNREACHABLE = np.uint8(CellStatus.UNREACHABLE)


@nb.njit(cache=True, inline="always")
def advance(coord: np.ndarray, shape: np.ndarray, last: int) -> None:
    """Step ``coord`` to the next cell in row-major order over dimensions ``0 … last``."""
    k = last
    while k >= 0:
        coord[k] += 1
        if coord[k] < shape[k]:
            return
        coord[k] = 0
        k -= 1


@nb.njit(cache=True, inline="always")
def axis_bits(coord: np.ndarray, shape: np.ndarray, dims: int) -> int:
    """Bit ``2k`` if the cell at ``coord`` has a neighbour below along dimension ``k``,
    bit ``2k+1`` if one above, for ``k < dims``."""
    m = 0
    for k in range(dims):
        if coord[k] > 0:
            m |= 1 << (2 * k)
        if coord[k] < shape[k] - 1:
            m |= 1 << (2 * k + 1)
    return m


@nb.njit(cache=True)
def neighbour_bits(shape: np.ndarray) -> np.ndarray:
    """Per cell, bit ``2k`` set if the cell below along dimension ``k`` exists, ``2k+1`` above."""
    n = shape.size
    size = 1
    for s in shape:
        size *= s
    out = np.empty(size, np.uint16)
    coord = np.zeros(n, np.int64)
    for c in range(size):
        out[c] = axis_bits(coord, shape, n)
        advance(coord, shape, n - 1)
    return out


_REACHED = np.uint8(4)  # transient mark of a free cell the search has queued


@nb.njit(cache=True)
def _spread(status, bits, strides, queue, tail, dist) -> int:
    """Breadth-first from the cells ``queue[:tail]`` through FREE cells along the axes.

    Each free cell reached is marked REACHED and gets ``dist`` one more than the cell
    it was reached from; returns the largest distance reached (0 if none).
    """
    n = strides.size
    head = 0
    dmax = 0
    while head < tail:
        cell = np.uint64(queue[head])
        head += 1
        m = bits[cell]
        d = dist[cell] + 1
        for k in range(n):
            st = np.uint64(strides[k])
            for side in range(2):
                if m & (1 << (2 * k + side)):
                    j = cell + st if side else cell - st
                    if status[j] == _FREE:
                        status[j] = _REACHED
                        dist[j] = d
                        queue[tail] = j
                        tail += 1
                        dmax = d if d > dmax else dmax
    return dmax


@nb.njit(cache=True)
def _bfs(status: np.ndarray, bits: np.ndarray, strides: np.ndarray, dist: np.ndarray) -> int:
    """Multi-source BFS from the goals through free cells; returns the largest distance.

    ``status`` holds OBSTACLE, GOAL and FREE on entry; free cells the search does
    not reach become UNREACHABLE. ``dist`` gets the distance in axis steps (−1
    for obstacles and unreachable cells).
    """
    size = status.size
    queue = np.empty(size, np.int64)
    tail = 0
    for c in range(size):
        dist[c] = -1
        if status[c] == _GOAL:
            dist[c] = 0
            queue[tail] = c
            tail += 1
    dmax = _spread(status, bits, strides, queue, tail, dist)
    for c in range(size):
        s = status[c]
        if s == _REACHED:
            status[c] = _FREE
        elif s == _FREE:
            status[c] = _UNREACHABLE
    return dmax


@nb.njit(cache=True)
def _from_masks(obstacles: np.ndarray, goals: np.ndarray, status: np.ndarray) -> None:
    for c in range(status.size):
        status[c] = _OBSTACLE if obstacles[c] else (_GOAL if goals[c] else _FREE)


def classify(
    obstacles: np.ndarray, goals: np.ndarray, bits: np.ndarray, strides: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """``(status, dist, dmax)`` for flat boolean masks; an obstacle cell is never a goal."""
    status = np.empty(obstacles.size, np.uint8)
    _from_masks(obstacles, goals, status)
    dist = np.empty(obstacles.size, np.int32)
    dmax = _bfs(status, bits, strides, dist)
    return status, dist, int(dmax)


@nb.njit(cache=True)
def _anchored(status: np.ndarray, bits: np.ndarray, strides: np.ndarray) -> np.ndarray:
    full = np.uint16((1 << (2 * strides.size)) - 1)
    marks = status.copy()
    dist = np.zeros(status.size, np.int32)
    queue = np.empty(status.size, np.int64)
    tail = 0
    for c in range(status.size):
        if status[c] == _FREE and bits[c] != full:
            marks[c] = _REACHED
            queue[tail] = c
            tail += 1
    _spread(marks, bits, strides, queue, tail, dist)
    return marks == _REACHED


def anchored(status: np.ndarray, bits: np.ndarray, strides: np.ndarray) -> np.ndarray:
    """Free cells joined to a free cell on the grid's edge through free cells (flat mask).

    Goal cells do not join: a pocket whose only way to the edge is through a goal
    sees nothing but the goal value in the Neumann problem.
    """
    return _anchored(status, bits, strides)
