"""Both red-black layouts (padded and compact): a sweep on either is the textbook sweep."""

from __future__ import annotations

import numpy as np
import pytest
from field_grids import unit_grid

from cbdsl.fields import padded, redblack
from cbdsl.fields.relax import Geometry
from cbdsl.fields.topology import CellStatus

LAYOUTS = [padded, redblack]
SHAPES = [(7,), (12,), (5, 4), (6, 7), (3, 4, 5), (4, 4, 4), (2, 3, 2, 5), (3, 2, 2, 2, 4)]


def _case(shape: tuple[int, ...], seed: int, neumann: bool):
    """Random values, a random set of fixed cells, and the counts of the relaxed ones."""
    rng = np.random.default_rng(seed)
    size = int(np.prod(shape))
    values = rng.uniform(0.1, 1.0, size)
    status = np.where(rng.random(size) < 0.2, CellStatus.OBSTACLE, CellStatus.FREE).astype(np.uint8)
    values[status == CellStatus.OBSTACLE] = 0.0
    geom = Geometry(unit_grid(shape))
    relaxed = status == CellStatus.FREE
    counts = redblack.relax_counts(status, geom.bits, geom.strides, relaxed, neumann)
    return values, counts


def _reference_sweep(values, counts, shape, omega, neumann, limit):
    """Red cells then black cells, each from the other colour's values (numpy, natural order)."""
    v = values.reshape(shape).copy()
    cnt = counts.reshape(shape)
    parity = np.indices(shape).sum(axis=0) % 2
    for colour in (0, 1):
        ext = np.pad(v, 1)
        s = np.zeros(shape)
        mx = np.zeros(shape)
        for k in range(len(shape)):
            for side in (-1, 1):
                sl = [slice(1, -1)] * len(shape)
                sl[k] = slice(1 + side, ext.shape[k] - 1 + side)
                a = ext[tuple(sl)]
                s += a
                mx = np.maximum(mx, a)
        relaxed = (cnt != 0) & (parity == colour)
        gs = s / np.where(cnt == 0, 1, cnt) if neumann else s / (2 * len(shape))
        om = np.where(limit & (omega * mx > s), 1.0, omega)
        new = np.maximum(v + om * (gs - v), 0.5 * gs)
        v = np.where(relaxed, new, v)
    return v.ravel()


@pytest.mark.parametrize("rb", LAYOUTS, ids=["padded", "compact"])
@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
@pytest.mark.parametrize("neumann", [False, True], ids=["dirichlet", "neumann"])
def test_a_layout_sweep_is_the_textbook_red_black_sweep(rb, shape, neumann) -> None:
    values, counts = _case(shape, seed=len(shape) * 31 + sum(shape), neumann=neumann)
    layout = rb.build_layout(shape)
    vals, cnt = rb.pack(layout, values, counts)
    expected = values.copy()
    for _ in range(3):
        expected = _reference_sweep(expected, counts, shape, 1.7, neumann, limit=True)
        rb.sweep(layout, vals, cnt, 1.7, 1e-9, 1.0 / (2 * len(shape)), neumann, True, 1)
    out = np.empty_like(values)
    rb.unpack(layout, vals, out)
    np.testing.assert_allclose(out, expected, rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("rb", LAYOUTS, ids=["padded", "compact"])
@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
def test_parallel_chunks_and_the_serial_loop_agree_exactly(rb, shape) -> None:
    values, counts = _case(shape, seed=7, neumann=False)
    layout = rb.build_layout(shape)
    a, cnt = rb.pack(layout, values, counts)
    b = a.copy()
    ua = sum(
        rb.sweep(layout, a, cnt, 1.5, 1e-9, 0.5 / len(shape), False, True, 5) for _ in range(4)
    )
    sweeps, _ = rb.sweep_loop(layout, b, cnt, 1.5, 1e-9, 0.5 / len(shape), False, True, 4)
    assert sweeps == 4 and ua > 0
    assert np.array_equal(a, b)


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
def test_padding_holds_zeros_and_every_cell_has_its_own_slot(shape) -> None:
    layout = padded.build_layout(shape)
    assert all(p % 2 == 1 and p > s for p, s in zip(layout.padded[1:], shape[1:], strict=True))
    assert layout.padded[0] == shape[0] + 1
    size = int(np.prod(shape))
    values = np.arange(1.0, size + 1.0)
    vals, cnt = padded.pack(layout, values, np.ones(size, np.uint8))
    assert np.count_nonzero(vals) == size and np.count_nonzero(cnt) == size
    assert np.unique(layout.where).size == size
    out = np.zeros(size)
    padded.unpack(layout, vals, out)
    assert np.array_equal(out, values)
    # colour = parity of the coordinate sum
    coords = np.indices(shape).reshape(len(shape), -1).sum(axis=0) % 2
    assert np.array_equal(layout.where % 2, coords)


@pytest.mark.parametrize("scenario", ["base", "arm"])
@pytest.mark.parametrize("k", [1.0, 0.5], ids=["dirichlet", "blend"])
def test_the_packed_residual_is_the_natural_order_residual(scenario, k) -> None:
    import dataclasses

    from cbdsl.fields import HarmonicField, RelaxSettings
    from cbdsl.fields.relax import max_relative_residual
    from cbdsl.fields.scenarios import SCENARIOS

    sc = SCENARIOS[scenario]()
    field = HarmonicField(sc.grid, RelaxSettings(boundary_k=k, tol=1e-6))
    field.set_masks(sc.obstacles, sc.goals)
    field.relax(warm=False)
    for neumann, sol in field._solutions.items():
        assert sol.residual is not None and 0.0 < sol.residual <= 1e-6
        natural = max_relative_residual(
            field._geom, field._cls, dataclasses.replace(sol, residual=None), neumann
        )
        assert sol.residual == pytest.approx(natural, rel=1e-9)


def test_the_padded_layout_is_chosen_where_its_ghosts_are_few() -> None:
    from cbdsl.fields.scenarios import arm_boxes, base_boxes, tiago_boxes

    for sc, expected in ((arm_boxes(), True), (base_boxes(), True), (tiago_boxes(), False)):
        ratio = np.prod(padded.padded_shape(sc.grid.cells)) / sc.grid.size
        assert padded.suits(sc.grid.cells) is expected
        assert bool(ratio <= padded.MAX_GROWTH) is expected


class _FakeSweeps:
    """Sweeps that settle after ``settle_at`` calls and cost ``cost[parallel?]`` fake seconds."""

    def __init__(self, settle_at: int, cost: dict[bool, float]) -> None:
        self.settle_at, self.cost, self.now, self.modes = settle_at, cost, 0.0, []

    def clock(self) -> float:
        return self.now

    def __call__(self, chunks: int) -> int:
        parallel = chunks > 1
        self.modes.append(parallel)
        self.now += self.cost[parallel]
        return 0 if len(self.modes) >= self.settle_at else 5


@pytest.mark.parametrize(("parallel_cost", "expected"), [(1.0, True), (3.0, False)])
def test_adaptive_sweeps_run_in_the_faster_mode_and_probe_the_other(
    parallel_cost, expected
) -> None:
    from cbdsl.fields.relax import sweep_adaptively

    fake = _FakeSweeps(settle_at=60, cost={True: parallel_cost, False: 2.0})
    sweeps, settled = sweep_adaptively(fake, 64, 100, probe_every=24, clock=fake.clock)
    assert (sweeps, settled) == (60, True) and len(fake.modes) == 60
    other = [k for k, mode in enumerate(fake.modes, start=1) if mode is not expected]
    assert other == ([2, 26, 50] if expected else [1, 26, 50])


def test_adaptive_sweeps_stop_at_the_budget_unsettled() -> None:
    from cbdsl.fields.relax import sweep_adaptively

    fake = _FakeSweeps(settle_at=10**9, cost={True: 1.0, False: 1.0})
    assert sweep_adaptively(fake, 8, 30, clock=fake.clock) == (30, False)
