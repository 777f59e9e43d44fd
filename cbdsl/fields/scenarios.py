"""Standard obstacle maps: the cases the fields are tested, benchmarked and demonstrated on.

Each :class:`Scenario` is a grid with obstacle and goal masks and a start cell,
independent of any robot or world file:

* :func:`base_boxes` — the thesis's base grid (49 × 49 cells over 10 m × 10 m)
  with a few box obstacles, like the experiments' worlds.
* :func:`spiral_maze` — a square spiral of corridors one cell wide; the 49 × 49
  maze's corridor is 1,249 cells long, so the potential at its far end is about
  ``0.268^1248 ≈ 10⁻⁷¹³``.
* :func:`corridor` — a long straight corridor of a given width.
* :func:`serpentine` — a grid filled by one corridor that winds back and forth.
* :func:`arm_boxes` — the thesis's arm grid (32 × 16 × 16 × 16 × 8 over five
  joints of 0–180°) with a few box obstacles in joint space.
* :func:`tiago_boxes` — a 7-DoF arm grid at 10 cells per joint (10⁷ cells).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cbdsl.fields.grid import GridSpec

__all__ = [
    "SCENARIOS",
    "Scenario",
    "arm_boxes",
    "base_boxes",
    "corridor",
    "serpentine",
    "spiral_maze",
    "tiago_boxes",
]


@dataclass(frozen=True)
class Scenario:
    """A grid, its obstacle and goal masks, and a start cell far from the goal."""

    name: str
    grid: GridSpec
    obstacles: np.ndarray
    goals: np.ndarray
    start: tuple[int, ...]

    def shifted(self, axis: int, by: int = 1) -> Scenario:
        """The same scenario with obstacles and goals moved ``by`` cells along ``axis``.

        Emulates what a base move does to an arm's C-space; cells moved off the grid
        are dropped and the vacated ones are free.
        """
        return Scenario(
            name=f"{self.name} shifted",
            grid=self.grid,
            obstacles=_shift(self.obstacles, axis, by),
            goals=_shift(self.goals, axis, by),
            start=self.start,
        )


def _shift(mask: np.ndarray, axis: int, by: int) -> np.ndarray:
    out = np.zeros_like(mask)
    src = [slice(None)] * mask.ndim
    dst = [slice(None)] * mask.ndim
    if by >= 0:
        src[axis], dst[axis] = slice(0, mask.shape[axis] - by), slice(by, None)
    else:
        src[axis], dst[axis] = slice(-by, None), slice(0, mask.shape[axis] + by)
    out[tuple(dst)] = mask[tuple(src)]
    return out


def _grid(cells: tuple[int, ...], lower: float, upper: float) -> GridSpec:
    n = len(cells)
    return GridSpec(cells=cells, lower=(lower,) * n, upper=(upper,) * n)


def base_boxes() -> Scenario:
    """49 × 49 cells over 10 m × 10 m, four box obstacles, goal near a corner."""
    grid = _grid((49, 49), 0.0, 10.0)
    obst = np.zeros(grid.shape, bool)
    obst[10:20, 5:12] = True
    obst[30:38, 20:40] = True
    obst[5:15, 30:35] = True
    obst[22:26, 0:15] = True
    goal = np.zeros(grid.shape, bool)
    goal[44:46, 44:46] = True
    return Scenario("base boxes", grid, obst, goal, start=(2, 2))


def spiral_maze(n: int = 49) -> Scenario:
    """An ``n × n`` square spiral, corridors and walls one cell wide; goal at its centre."""
    free = np.zeros((n, n), bool)
    r = c = 0
    free[0, 0] = True
    path = [(0, 0)]
    dirs = ((0, 1), (1, 0), (0, -1), (-1, 0))
    d = 0
    turns = 0
    while turns < 2:
        dr, dc = dirs[d]
        a, b = r + dr, c + dc
        a2, b2 = r + 2 * dr, c + 2 * dc
        inside2 = 0 <= a2 < n and 0 <= b2 < n
        if 0 <= a < n and 0 <= b < n and not free[a, b] and not (inside2 and free[a2, b2]):
            r, c = a, b
            free[r, c] = True
            path.append((r, c))
            turns = 0
        else:
            d = (d + 1) % 4
            turns += 1
    goal = np.zeros((n, n), bool)
    goal[path[-1]] = True
    return Scenario(f"spiral maze {n}×{n}", _grid((n, n), 0.0, 10.0), ~free, goal, path[0])


def corridor(length: int = 400, width: int = 1) -> Scenario:
    """A straight corridor ``width`` cells wide and ``length`` long, walls on both sides."""
    grid = _grid((width + 2, length), 0.0, float(length))
    obst = np.zeros(grid.shape, bool)
    obst[0, :] = True
    obst[-1, :] = True
    goal = np.zeros(grid.shape, bool)
    goal[1 : width + 1, 0] = True
    return Scenario(f"corridor {width}×{length}", grid, obst, goal, (1, length - 1))


def serpentine(n: int = 49, width: int = 1) -> Scenario:
    """One corridor ``width`` cells wide winding across an ``n × n`` grid."""
    obst = np.zeros((n, n), bool)
    row = width
    k = 0
    while row < n - 1:
        obst[row, :] = True
        if k % 2 == 0:
            obst[row, n - width :] = False
        else:
            obst[row, :width] = False
        row += width + 1
        k += 1
    goal = np.zeros((n, n), bool)
    goal[0, 0] = True
    last = row - width - 1
    start_row = min(n - 1, last + 1)
    start = (start_row, n - 1 if k % 2 == 0 else 0)
    return Scenario(f"serpentine {n}×{n} w{width}", _grid((n, n), 0.0, 10.0), obst, goal, start)


def arm_boxes() -> Scenario:
    """The thesis arm grid (five joints over 0–180°) with three box obstacles."""
    cells = (32, 16, 16, 16, 8)
    grid = _grid(cells, 0.0, math.pi)
    obst = np.zeros(cells, bool)
    obst[10:14, 4:12, 0:16, 6:9, :] = True
    obst[20:24, 0:8, 5:10, 0:16, 2:6] = True
    obst[2:30, 12:14, 3:5, 3:13, 0:8] = True
    goal = np.zeros(cells, bool)
    goal[28, 3, 8, 8, 4] = True
    return Scenario("arm boxes", grid, obst, goal, start=(0, 15, 15, 0, 0))


def tiago_boxes() -> Scenario:
    """A 7-joint grid at 10 cells per joint over ±π with three box obstacles (10⁷ cells)."""
    cells = (10,) * 7
    grid = _grid(cells, -math.pi, math.pi)
    obst = np.zeros(cells, bool)
    obst[3:5, 2:8, :, 4:6, :, :, 3:7] = True
    obst[6:8, :, 2:5, :, 5:9, 1:4, :] = True
    obst[:, 7:9, 6:8, 1:3, :, 6:9, :] = True
    goal = np.zeros(cells, bool)
    goal[8, 1, 1, 8, 2, 8, 1] = True
    return Scenario("tiago boxes", grid, obst, goal, start=(0, 9, 9, 0, 9, 0, 9))


#: The scenarios by the name the CLI and the benchmarks use.
SCENARIOS = {
    "base": base_boxes,
    "maze": spiral_maze,
    "corridor": corridor,
    "serpentine": serpentine,
    "arm": arm_boxes,
    "tiago": tiago_boxes,
}
