"""The stuck-cell check on the packed arrays equals the natural-order one and a brute force."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.fields import CellStatus, GridSpec
from cbdsl.fields.completeness import neighbourhood, pack_parts, stuck_cells
from cbdsl.fields.padded import build_layout, pack
from cbdsl.fields.padded import stuck_cells as packed_stuck_cells
from cbdsl.fields.relax import Geometry


@st.composite
def valued_maps(draw):
    """Random statuses and values with many ties, so saddles and stuck cells occur."""
    ndim = draw(st.integers(1, 4))
    shape = tuple(draw(st.integers(2, 7)) for _ in range(ndim))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    status = rng.choice(
        [CellStatus.OBSTACLE, CellStatus.GOAL, CellStatus.FREE, CellStatus.UNREACHABLE],
        p=[0.2, 0.05, 0.7, 0.05],
        size=shape,
    ).astype(np.uint8)
    levels = draw(st.sampled_from([2, 4, 50]))
    values = rng.integers(1, levels + 1, size=shape) / levels
    values[(status == CellStatus.OBSTACLE) | (status == CellStatus.UNREACHABLE)] = 0.0
    values[status == CellStatus.GOAL] = 1.0
    return status.ravel(), values.ravel(), shape


def _brute_force(status, values, shape) -> tuple[int, int]:
    v = values.reshape(shape)
    saddles = stuck = 0
    for cell in itertools.product(*(range(s) for s in shape)):
        if status.reshape(shape)[cell] != CellStatus.FREE:
            continue
        axis = any_larger = False
        for step in itertools.product((-1, 0, 1), repeat=len(shape)):
            nb = tuple(c + d for c, d in zip(cell, step, strict=True))
            if not any(step) or not all(0 <= x < s for x, s in zip(nb, shape, strict=True)):
                continue
            if v[nb] > v[cell]:
                any_larger = True
                axis |= sum(map(abs, step)) == 1
        saddles += any_larger and not axis
        stuck += not any_larger
    return saddles, stuck


@settings(max_examples=150)
@given(valued_maps())
def test_the_packed_and_natural_stuck_checks_equal_a_brute_force(case) -> None:
    status, values, shape = case
    grid = GridSpec(cells=shape, lower=(0.0,) * len(shape), upper=(1.0,) * len(shape))
    geom = Geometry(grid)
    expected = _brute_force(status, values, shape)
    natural = stuck_cells(
        pack_parts([(1.0, values, None)]), status, geom.bits, geom.shape, geom.strides
    )
    assert natural == expected
    # the Dirichlet problem relaxes exactly the reachable cells
    counts = np.where(status == CellStatus.FREE, 2 * len(shape), 0).astype(np.uint8)
    layout = build_layout(shape)
    vals, cnt = pack(layout, values, counts)
    steps, _ = neighbourhood(len(shape), grid.strides)
    assert packed_stuck_cells(layout, vals, cnt, steps) == expected


def test_the_packed_check_on_a_large_grid_runs_in_parallel_chunks() -> None:
    rng = np.random.default_rng(7)
    shape = (40, 30, 30)  # above PARALLEL_MIN_CELLS
    status = np.where(rng.random(shape) < 0.1, CellStatus.OBSTACLE, CellStatus.FREE)
    status = status.astype(np.uint8).ravel()
    values = np.where(status == CellStatus.FREE, rng.integers(1, 6, status.size) / 5, 0.0)
    grid = GridSpec(cells=shape, lower=(0.0,) * 3, upper=(1.0,) * 3)
    geom = Geometry(grid)
    natural = stuck_cells(
        pack_parts([(1.0, values, None)]), status, geom.bits, geom.shape, geom.strides
    )
    assert natural[0] > 0 and natural[1] > 0
    counts = np.where(status == CellStatus.FREE, 6, 0).astype(np.uint8)
    layout = build_layout(shape)
    steps, _ = neighbourhood(3, grid.strides)
    assert packed_stuck_cells(layout, *pack(layout, values, counts), steps) == natural
