"""Harmonic potential fields on configuration-space grids (the H controller's numerics).

Masks in (obstacle and goal cells on a :class:`GridSpec`), a complete relaxed
potential out: see :class:`HarmonicField` and ``docs/fields.md``.
"""

from cbdsl.fields.completeness import CompletenessReport, check_completeness
from cbdsl.fields.field import HarmonicField, Reachability, RelaxReport
from cbdsl.fields.grid import MAX_DIMENSIONS, GridSpec
from cbdsl.fields.memory import estimate_bytes
from cbdsl.fields.moves import CandidateMove
from cbdsl.fields.safe import clearance, safe_region
from cbdsl.fields.settings import RelaxSettings, optimal_omega
from cbdsl.fields.topology import CellStatus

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
