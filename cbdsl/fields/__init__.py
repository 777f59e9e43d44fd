"""Harmonic potential fields on configuration-space grids (the H controller's numerics).

Masks in (obstacle and goal cells on a :class:`GridSpec`), a complete relaxed
potential out: see :class:`HarmonicField` and ``docs/fields.md``.

:class:`GridSpec` is imported eagerly (robot files use it and ``cbdsl check``
reads robot files); everything else compiles numba kernels and loads on first
use (PEP 562), so that ``cbdsl check`` never pays for numba.
"""

from importlib import import_module
from typing import Any

from cbdsl.fields.grid import MAX_DIMENSIONS, GridSpec

__all__ = [
    "CandidateMove",
    "CellStatus",
    "CompletenessReport",
    "GridSpec",
    "HarmonicField",
    "MAX_DIMENSIONS",
    "Reachability",
    "RelaxReport",
    "RelaxSettings",
    "check_completeness",
    "clearance",
    "estimate_bytes",
    "optimal_omega",
    "safe_region",
]

_LAZY = {
    "CandidateMove": "cbdsl.fields.moves",
    "CellStatus": "cbdsl.fields.topology",
    "CompletenessReport": "cbdsl.fields.completeness",
    "check_completeness": "cbdsl.fields.completeness",
    "HarmonicField": "cbdsl.fields.field",
    "Reachability": "cbdsl.fields.field",
    "RelaxReport": "cbdsl.fields.field",
    "RelaxSettings": "cbdsl.fields.settings",
    "optimal_omega": "cbdsl.fields.settings",
    "clearance": "cbdsl.fields.safe",
    "safe_region": "cbdsl.fields.safe",
    "estimate_bytes": "cbdsl.fields.memory",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cbdsl.fields' has no attribute {name!r}")
    return getattr(import_module(module), name)
