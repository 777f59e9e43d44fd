"""The safe region: the goal set of a harmonic controller that has no goal of its own.

Thesis 5.2.6: "The manipulator harmonic controller has only goals and
obstacles. This makes it neutral to any joint angle configuration except if it
is an obstacle." (``H^<Manip>φ`` with no target in Experiment 2 keeps the arm
away from obstacles while the base moves.) We give such a controller the goal
set *safe region*: the free cells whose clearance is at least ``k`` cells. Its
potential is then 0 (flat, neutral) everywhere in the safe region and rises
harmonically toward obstacles and the limits of the C-space, with no local
minimum outside the safe region; descent from anywhere near an obstacle leads
back into it. If no cell has clearance ``k`` the cells of largest clearance are
the safe region.

Clearance is the Chebyshev distance in cells to the nearest obstacle cell or
to the artificial boundary just outside the grid: a free cell touching an
obstacle (diagonally included) or on the grid's edge has clearance 1.
"""

from __future__ import annotations

import numpy as np

from cbdsl.errors import ParameterError

__all__ = ["clearance", "safe_region"]


def _erode(mask: np.ndarray) -> np.ndarray:
    """Erosion by the 3ⁿ cube, with everything outside the grid counted as obstacle."""
    out = mask.copy()
    for axis in range(mask.ndim):
        cur = out
        nxt = np.zeros_like(cur)
        lo = [slice(None)] * mask.ndim
        mid = [slice(None)] * mask.ndim
        hi = [slice(None)] * mask.ndim
        lo[axis] = slice(0, -2)
        mid[axis] = slice(1, -1)
        hi[axis] = slice(2, None)
        nxt[tuple(mid)] = cur[tuple(lo)] & cur[tuple(mid)] & cur[tuple(hi)]
        out = nxt
    return out


def clearance(obstacles: np.ndarray) -> np.ndarray:
    """Clearance in cells of every free cell (0 at obstacles), as ``int32``."""
    free = ~np.asarray(obstacles, dtype=bool)
    out = np.zeros(free.shape, np.int32)
    current = free
    level = 0
    while current.any():
        level += 1
        out[current] = level
        current = _erode(current)
    return out


def safe_region(obstacles: np.ndarray, min_clearance_cells: int) -> np.ndarray:
    """Free cells with clearance ≥ ``min_clearance_cells`` (else those of largest clearance)."""
    if min_clearance_cells < 1:
        raise ParameterError(f"min_clearance_cells must be at least 1, not {min_clearance_cells}")
    c = clearance(obstacles)
    best = int(c.max())
    if best == 0:
        return np.zeros(c.shape, bool)
    return c >= min(min_clearance_cells, best)
