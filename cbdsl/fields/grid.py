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
from functools import lru_cache
from typing import NamedTuple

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
    def _derived(self) -> _Derived:
        return _derive(self.cells, self.lower, self.upper)

    @property
    def lower_array(self) -> np.ndarray:
        """``lower`` as a read-only array [m] or [rad]."""
        return self._derived.lower

    @property
    def spacing(self) -> np.ndarray:
        """Cell size per dimension, ``(upper − lower)/cells`` [m] or [rad] (read-only)."""
        return self._derived.spacing

    def centre(self, index: tuple[int, ...] | np.ndarray) -> np.ndarray:
        """The configuration at the centre of cell ``index`` (or of each row of an index array)."""
        idx = np.asarray(index, dtype=float)
        return self._derived.lower + (idx + 0.5) * self._derived.spacing

    def continuous_index(self, x: np.ndarray) -> np.ndarray:
        """``(x − lower)/h − ½``: cell centres sit at whole numbers (vectorised over rows)."""
        return (np.asarray(x, dtype=float) - self._derived.lower) / self._derived.spacing - 0.5

    def cell_of(self, x: np.ndarray) -> tuple[int, ...]:
        """The cell holding configuration ``x``, clamped to the grid."""
        values = _one_point(x, self.ndim)
        if values is not None:
            out = []
            for v, (lo, _, h, n) in zip(values, self._derived.scalars, strict=True):
                i = math.floor((v - lo) / h)
                out.append(0 if i < 0 else n - 1 if i > n - 1 else i)
            return tuple(out)
        i = np.floor((np.asarray(x, dtype=float) - self._derived.lower) / self._derived.spacing)
        i = np.clip(i, 0, np.array(self.cells) - 1).astype(int)
        return tuple(int(v) for v in i)

    def contains(self, x: np.ndarray) -> bool:
        """Whether ``x`` lies within the grid's ranges (edges included)."""
        values = _one_point(x, self.ndim)
        if values is not None:
            return all(
                lo <= v <= hi
                for v, (lo, hi, _, _) in zip(values, self._derived.scalars, strict=True)
            )
        x = np.asarray(x, dtype=float)
        return bool(np.all(x >= np.array(self.lower)) and np.all(x <= np.array(self.upper)))


class _Derived(NamedTuple):
    """What every query needs of a grid, computed once per distinct grid (not stored on it,
    so that equality, hashing and copies of the frozen model see only its fields)."""

    lower: np.ndarray
    spacing: np.ndarray
    scalars: tuple[tuple[float, float, float, int], ...]
    """``(lower, upper, h, cells)`` per dimension as Python numbers: one point's fast path."""


@lru_cache(maxsize=256)
def _derive(cells: tuple[int, ...], lower: tuple[float, ...], upper: tuple[float, ...]) -> _Derived:
    lo = np.array(lower, dtype=float)
    h = (np.array(upper, dtype=float) - lo) / np.array(cells)
    lo.setflags(write=False)
    h.setflags(write=False)
    scalars = tuple(
        (float(a), float(b), float(c), int(n))
        for a, b, c, n in zip(lower, upper, h, cells, strict=True)
    )
    return _Derived(lo, h, scalars)


def _one_point(x: np.ndarray, ndim: int) -> list[float] | None:
    """``x`` as Python floats when it is one finite point of ``ndim`` coordinates, else None.

    Per-tick queries ask about one configuration; Python arithmetic on a handful of
    floats is several times cheaper than NumPy's per-call overhead.
    """
    if isinstance(x, np.ndarray) and x.ndim == 1 and x.shape[0] == ndim:
        values = x.tolist()
    elif isinstance(x, (tuple, list)) and len(x) == ndim:
        values = [float(v) for v in x]
    else:
        return None
    return values if all(math.isfinite(v) for v in values) else None
