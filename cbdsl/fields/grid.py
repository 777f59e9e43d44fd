"""A regular grid over a bound resource's configuration space.

The thesis divides each C-space dimension into equal cells: the base's 10 m × 10 m
world into 49 × 49 cells of 0.204082 m, the arm's five joints (0–180°) into
32 × 16 × 16 × 16 × 8 cells of 5.625°, 11.25°, … (section 5.1.1.1). A cell's
value lives at its centre, ``lower + (i + ½)·h`` with ``h = (upper − lower)/n``.

Units are those of the dimension: metres for base position, radians for joints.

A grid that is empty or degenerate (no dimension, more than seven, fewer than two
cells in a dimension, an empty or non-finite range) is refused at construction
with a :class:`~cbdsl.errors.ParameterError`.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator

from cbdsl.fields.validated import ValidatedModel

__all__ = ["GridSpec", "MAX_DIMENSIONS"]

#: C-spaces of 1 to 7 dimensions are supported (a 7-DoF arm at most).
MAX_DIMENSIONS = 7


class GridSpec(ValidatedModel):
    """Cells per dimension and the range each dimension covers ([m] or [rad])."""

    cells: tuple[int, ...] = Field(min_length=1, max_length=MAX_DIMENSIONS)
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @model_validator(mode="after")
    def _consistent(self) -> GridSpec:
        n = len(self.cells)
        if len(self.lower) != n or len(self.upper) != n:
            raise ValueError(
                f"cells, lower and upper must have one entry per dimension; got "
                f"{n}, {len(self.lower)} and {len(self.upper)}"
            )
        for d, (c, lo, hi) in enumerate(zip(self.cells, self.lower, self.upper, strict=True)):
            if c < 2:
                raise ValueError(f"dimension {d} needs at least 2 cells, not {c}")
            if not (math.isfinite(lo) and math.isfinite(hi)) or not lo < hi:
                raise ValueError(f"dimension {d}: lower ({lo}) must be below upper ({hi})")
        return self

    @property
    def ndim(self) -> int:
        return len(self.cells)

    @property
    def size(self) -> int:
        """Number of cells."""
        return math.prod(self.cells)

    @property
    def shape(self) -> tuple[int, ...]:
        """The numpy shape of an array over the grid (``cells``)."""
        return tuple(self.cells)

    @property
    def strides(self) -> tuple[int, ...]:
        """Flat-index step of one cell along each dimension (C order)."""
        out = [1] * self.ndim
        for d in range(self.ndim - 2, -1, -1):
            out[d] = out[d + 1] * self.cells[d + 1]
        return tuple(out)

    @property
    def spacing(self) -> np.ndarray:
        """Cell size per dimension, ``(upper − lower)/cells`` [m] or [rad]."""
        return (np.array(self.upper) - np.array(self.lower)) / np.array(self.cells)

    def centre(self, index: tuple[int, ...] | np.ndarray) -> np.ndarray:
        """The configuration at the centre of cell ``index`` (or of each row of an index array)."""
        idx = np.asarray(index, dtype=float)
        return np.array(self.lower) + (idx + 0.5) * self.spacing

    def continuous_index(self, x: np.ndarray) -> np.ndarray:
        """``(x − lower)/h − ½``: cell centres sit at whole numbers (vectorised over rows)."""
        return (np.asarray(x, dtype=float) - np.array(self.lower)) / self.spacing - 0.5

    def cell_of(self, x: np.ndarray) -> tuple[int, ...]:
        """The cell holding configuration ``x``, clamped to the grid."""
        i = np.floor((np.asarray(x, dtype=float) - np.array(self.lower)) / self.spacing)
        i = np.clip(i, 0, np.array(self.cells) - 1).astype(int)
        return tuple(int(v) for v in i)

    def contains(self, x: np.ndarray) -> bool:
        """Whether ``x`` lies within the grid's ranges (edges included)."""
        x = np.asarray(x, dtype=float)
        return bool(np.all(x >= np.array(self.lower)) and np.all(x <= np.array(self.upper)))
