"""How fine the base's grid must be for a world: the robot's grid where it resolves the way.

A robot file gives the base grid's cells (the thesis's 49 × 49 over 10 m × 10 m,
cells of 0.204 m). That spacing is fine for open floors and too coarse for a
door: a passage ``2r + 0.28`` m wide leaves a free C-space corridor 0.28 m
wide, one or two cell centres at 0.2 m. A one-cell corridor has no interior:
its cells all touch obstacle cells, the field is steep across it and flat along
it, and the base weaves from side to side and meets the jambs.

:func:`choose_base_map` keeps the robot's grid where it *resolves the way* and
refines it where it does not. A grid resolves the way when the start's cell
reaches every base target's cell through **corridor cells**: free cells whose
four neighbours are all free, so the corridor along the way is at least three
cells wide (within one cell of the start and of the target any free cell
counts, since either may stand near a wall). The candidates multiply the
robot's cells per axis by :data:`SCALES`; the first that resolves every target
wins. When none does (a target walled in, or a passage narrower than the
finest grid resolves), the candidate that resolves the most targets wins,
the coarser on a tie, and each target's own reachability check says the rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cbdsl.cspace.base import BaseMap, connected_cells, map_base
from cbdsl.world.targets import BaseTarget
from cbdsl.world.world import World

__all__ = ["BaseResolution", "SCALES", "choose_base_map", "corridor_cells", "resolves"]

#: Multiples of the robot's base cells per axis tried, coarsest first.
SCALES = (1.0, 1.5, 2.0, 3.0)


def corridor_cells(free: np.ndarray) -> np.ndarray:
    """Free cells whose four axis neighbours are free too (the grid's edge counts as blocked)."""
    inner = free.copy()
    inner[0, :] = inner[-1, :] = inner[:, 0] = inner[:, -1] = False
    inner[1:-1, 1:-1] &= free[:-2, 1:-1] & free[2:, 1:-1] & free[1:-1, :-2] & free[1:-1, 2:]
    return inner


def _near(free: np.ndarray, cell: tuple[int, int]) -> np.ndarray:
    """The free cells within one cell (Chebyshev) of ``cell``."""
    out = np.zeros_like(free)
    i, j = cell
    out[max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2] = True
    return out & free


def resolves(bmap: BaseMap, start_xy: np.ndarray, goal_xy: np.ndarray) -> bool:
    """Whether ``bmap`` joins the start's cell to the goal's through corridor cells."""
    free = ~np.asarray(bmap.obstacles)
    start, goal = bmap.cell_of(start_xy), bmap.cell_of(goal_xy)
    if not (free[start] and free[goal]):
        return False
    wide = corridor_cells(free) | _near(free, start) | _near(free, goal)
    return bool(connected_cells(wide, start)[goal])


@dataclass(frozen=True)
class BaseResolution:
    """The chosen base map, the robot's own cells, and which targets which grid resolves."""

    bmap: BaseMap
    robot_cells: tuple[int, int]
    #: the base targets the chosen grid resolves, and those it does not
    resolved: tuple[str, ...]
    unresolved: tuple[str, ...]
    #: the base targets the robot's own grid does not resolve (why a finer one was chosen)
    coarse_unresolved: tuple[str, ...] = ()

    @property
    def refined(self) -> bool:
        """Whether the chosen grid is finer than the robot file's."""
        return tuple(self.bmap.grid.cells) != tuple(self.robot_cells)


def _scaled(cells: tuple[int, int], scale: float) -> tuple[int, int]:
    return tuple(max(2, math.ceil(n * scale - 1e-9)) for n in cells)  # type: ignore[return-value]


def choose_base_map(
    world: World,
    radius: float,
    base_height: float,
    cells: tuple[int, int],
) -> BaseResolution:
    """The coarsest of the robot's grid × :data:`SCALES` that resolves the way to every base
    target of ``world`` from its start (see the module docstring); ``radius`` [m] is the
    footprint radius and ``base_height`` [m] the base's height."""
    start = np.asarray(world.start.base, dtype=float)[:2]
    targets = {n: t for n, t in world.targets.items() if isinstance(t, BaseTarget)}
    best: BaseResolution | None = None
    coarse: tuple[str, ...] = ()
    for k, scale in enumerate(SCALES):
        bmap = map_base(world, radius, base_height, _scaled(cells, scale))
        ok = tuple(n for n, t in targets.items() if resolves(bmap, start, t.position))
        rest = tuple(n for n in targets if n not in ok)
        if k == 0:
            coarse = rest
        here = BaseResolution(bmap, tuple(cells), ok, rest, coarse)  # type: ignore[arg-type]
        if not rest:
            return here
        if best is None or len(ok) > len(best.resolved):
            best = here
    assert best is not None
    return best
