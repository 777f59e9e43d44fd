"""The unit grid the field tests relax on."""

from __future__ import annotations

from cbdsl.fields import GridSpec


def unit_grid(shape: tuple[int, ...]) -> GridSpec:
    """``shape`` cells over the unit cube (each axis [0, 1])."""
    n = len(shape)
    return GridSpec(cells=shape, lower=(0.0,) * n, upper=(1.0,) * n)
