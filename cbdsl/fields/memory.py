"""How much memory a field on a grid needs, and the refusal of grids over budget.

The estimate is the sum of the arrays a :class:`~cbdsl.fields.field.HarmonicField`
holds or allocates while relaxing, per cell (bytes): it is checked when the
field is made, before anything large is allocated.
"""

from __future__ import annotations

import math

from cbdsl.errors import ParameterError
from cbdsl.fields.grid import GridSpec
from cbdsl.fields.padded import padded_shape, suits
from cbdsl.fields.settings import RelaxSettings

__all__ = ["MIB", "check_budget", "estimate_bytes", "per_cell_bytes"]

MIB = 1024**2

# bytes per cell of the padded red-black layout's values and counts
_RB_SLOT = 9

#: Bytes per cell of what every field holds or allocates, by purpose.
_COMMON = {
    "status": 1,
    "distance to goal": 4,
    "neighbour mask": 2,
    "search queue (while classifying)": 8,
    "fixed values and initial guess (while relaxing)": 16,
    "relaxation counts": 2,
    "red-black layout: slot map (and masks)": 10,
    "completeness check (while checking)": 19,
}
#: Bytes per cell of one relaxed boundary problem (Dirichlet or Neumann).
_PER_PROBLEM = {
    "values": 8,
    "exponents (wide-range fields only)": 4,
    # held until the problem is settled: an anytime relaxation keeps them between chunks
    "red-black values and counts (while relaxing, per padded slot)": _RB_SLOT,
    # refine() keeps the last complete values while the refined ones are incomplete
    "last complete values (while refining)": 12,
}


def per_cell_bytes(settings: RelaxSettings) -> dict[str, int]:
    """The per-cell budget by purpose for ``settings`` (both problems when blending)."""
    problems = 2 if 0.0 < settings.boundary_k < 1.0 else 1
    out = dict(_COMMON)
    for name, b in _PER_PROBLEM.items():
        out[name] = b * problems
    if problems == 2:
        out["blended values"] = 12
    return out


def estimate_bytes(grid: GridSpec, settings: RelaxSettings) -> int:
    """Peak bytes of a field on ``grid`` with ``settings``.

    The padded red-black layout's ghost cells (:func:`~cbdsl.fields.padded.padded_shape`)
    cost its values and counts too, per boundary problem, where it is used.
    """
    ghosts = math.prod(padded_shape(grid.cells)) - grid.size if suits(grid.cells) else 0
    problems = 2 if 0.0 < settings.boundary_k < 1.0 else 1
    return grid.size * sum(per_cell_bytes(settings).values()) + ghosts * _RB_SLOT * problems


def check_budget(grid: GridSpec, settings: RelaxSettings) -> int:
    """The estimate, or a :class:`ParameterError` when it exceeds the budget."""
    need = estimate_bytes(grid, settings)
    if need > settings.memory_budget:
        cells = " × ".join(str(c) for c in grid.cells)
        raise ParameterError(
            f"a harmonic field on a {cells} grid ({grid.size:,} cells) needs about "
            f"{need / MIB:,.0f} MiB, over the memory budget of "
            f"{settings.memory_budget / MIB:,.0f} MiB",
            hint="use fewer cells per dimension, or raise memory_budget",
        )
    return need
