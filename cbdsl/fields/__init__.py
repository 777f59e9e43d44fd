"""Harmonic potential fields on configuration-space grids."""

from cbdsl.fields.grid import MAX_DIMENSIONS, GridSpec

__all__ = ["GridSpec", "MAX_DIMENSIONS"]
