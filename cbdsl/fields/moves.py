"""The ranked candidate moves around a cell, for the search-style "subject to".

Thesis 5.1.2: "The gradients around a point in the control space are computed
and then sorted in a descending order." A dominated controller tries them in
that order and takes the first one its dominant controller accepts. Each
candidate is a step to a neighbouring cell with the *exact* change of the
controller potential ``φ = −ln V`` it makes (cell values are exact at cell
centres, so no interpolation is involved), best (most negative slope) first.
Steps into obstacles, cut-off cells or off the grid are not candidates.

Any move with a negative change "represents a legal beginning of a correct path
that leads to the goal" (thesis 4.2.5): on a complete field, every reachable
cell has at least one.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from pydantic import BaseModel, ConfigDict

__all__ = ["CandidateMove", "candidate_moves", "steps"]


class CandidateMove(BaseModel):
    """A step to a neighbouring cell and what it does to the potential ``φ``."""

    model_config = ConfigDict(frozen=True)

    #: cell offsets per dimension, each −1, 0 or 1
    step: tuple[int, ...]
    #: the move in the grid's units, ``step · spacing`` ([m] or [rad])
    direction: tuple[float, ...]
    #: the neighbour cell
    cell: tuple[int, ...]
    #: exact ``φ(neighbour) − φ(cell)``; negative is downhill toward a goal
    delta: float
    #: ``delta / |direction|``: the potential's slope along the move [1/m or 1/rad]
    slope: float


def steps(ndim: int, diagonal: bool) -> list[tuple[int, ...]]:
    """The axis steps (``2n``), or all ``3ⁿ − 1`` steps with ``diagonal``."""
    if not diagonal:
        out = []
        for k in range(ndim):
            for s in (-1, 1):
                step = [0] * ndim
                step[k] = s
                out.append(tuple(step))
        return out
    return [s for s in itertools.product((-1, 0, 1), repeat=ndim) if any(s)]


def candidate_moves(
    cell: tuple[int, ...],
    deltas: dict[tuple[int, ...], float],
    spacing: np.ndarray,
) -> tuple[CandidateMove, ...]:
    """The moves from ``cell``, best first, given ``φ(cell + step) − φ(cell)`` per step.

    Steps whose change is not finite (into obstacles, cut-off cells, off the grid)
    are left out. Ties in slope are broken by the change, then the step, so the
    order is deterministic.
    """
    moves = []
    for step, delta in deltas.items():
        if not math.isfinite(delta):
            continue
        direction = tuple(float(s * h) for s, h in zip(step, spacing, strict=True))
        length = math.sqrt(sum(d * d for d in direction))
        moves.append(
            CandidateMove(
                step=step,
                direction=direction,
                cell=tuple(c + s for c, s in zip(cell, step, strict=True)),
                delta=delta,
                slope=delta / length,
            )
        )
    moves.sort(key=lambda mv: (mv.slope, mv.delta, mv.step))
    return tuple(moves)
