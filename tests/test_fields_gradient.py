"""Potential, gradient and candidate moves: interpolation, finite differences, ranking."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.fields import GridSpec, HarmonicField, RelaxSettings
from cbdsl.fields.scenarios import arm_boxes, base_boxes, spiral_maze


@pytest.fixture(scope="module", params=[1.0, 0.5], ids=["dirichlet", "blend"])
def base_field(request) -> HarmonicField:
    sc = base_boxes()
    field = HarmonicField(sc.grid, RelaxSettings(boundary_k=request.param))
    field.set_masks(sc.obstacles, sc.goals)
    assert field.relax().complete
    return field


def _centres(field: HarmonicField, cells: np.ndarray) -> np.ndarray:
    return field.grid.centre(cells)


def test_potential_at_cell_centres_is_the_cell_value(base_field, rng) -> None:
    cells = np.argwhere(np.asarray(base_field.status) == 2)
    pick = cells[rng.choice(len(cells), 50, replace=False)]
    phi = base_field.potential(_centres(base_field, pick))
    expected = np.asarray(base_field.phi_values)[tuple(pick.T)]
    assert np.allclose(phi, expected, rtol=1e-12, atol=1e-12)


def test_gradient_matches_finite_differences_of_the_potential(base_field, rng) -> None:
    h = base_field.grid.spacing
    checked = 0
    for _ in range(400):
        x = rng.uniform(0.3, 9.7, size=2)
        s = base_field.grid.continuous_index(x)
        frac = s - np.floor(s)
        if np.any(np.minimum(frac, 1 - frac) < 0.05):
            continue  # finite differences across a dual-cell face see the kink
        phi, grad = base_field.potential_and_gradient(x)
        if not math.isfinite(phi):
            continue
        eps = 1e-4 * h
        fd = np.array(
            [
                (base_field.potential(x + eps * e) - base_field.potential(x - eps * e)) / (2 * ek)
                for e, ek in zip(np.eye(2), eps, strict=True)
            ]
        )
        assert np.allclose(grad, fd, rtol=1e-5, atol=1e-8)
        checked += 1
    assert checked > 100


def test_descending_along_minus_gradient_lowers_the_potential(base_field, rng) -> None:
    for _ in range(200):
        x = rng.uniform(0.3, 9.7, size=2)
        phi, grad = base_field.potential_and_gradient(x)
        if not math.isfinite(phi) or phi == 0.0:
            continue
        step = -1e-4 * grad / np.linalg.norm(grad)
        assert base_field.potential(x + step) < phi


def test_vectorised_queries_equal_single_queries(base_field, rng) -> None:
    xs = rng.uniform(0.0, 10.0, size=(64, 2))
    phis, grads = base_field.potential_and_gradient(xs)
    for x, phi, grad in zip(xs, phis, grads, strict=True):
        one, g = base_field.potential_and_gradient(x)
        assert (one == phi) or (math.isinf(one) and math.isinf(phi))
        assert np.array_equal(g, grad)


def test_potential_is_infinite_in_obstacles_and_off_the_grid(base_field) -> None:
    assert math.isinf(base_field.potential(np.array([3.0, 1.8])))  # in the box at 10:20, 5:12
    assert math.isinf(base_field.potential(np.array([-0.1, 5.0])))
    assert np.all(base_field.gradient(np.array([-0.1, 5.0])) == 0)
    # rising toward the artificial boundary at the edge of the C-space
    edge = base_field.potential(np.array([8.3, 0.0]))
    inner = base_field.potential(np.array([8.3, 0.5]))
    assert edge > inner


def test_node_gradient_is_the_central_difference(base_field) -> None:
    phi = np.asarray(base_field.phi_values)
    h = base_field.grid.spacing
    cell = (30, 10)  # free, with free neighbours
    expected = np.array(
        [
            (phi[31, 10] - phi[29, 10]) / (2 * h[0]),
            (phi[30, 11] - phi[30, 9]) / (2 * h[1]),
        ]
    )
    assert np.allclose(base_field.node_gradient(cell), expected, rtol=1e-9)
    # one-sided next to the box at rows 10:20, columns 5:12
    left_of_box = (15, 4)
    g = base_field.node_gradient(left_of_box)
    assert np.isclose(g[1], -(phi[15, 4] - phi[15, 3]) / h[1] * -1, rtol=1e-9)


@given(st.integers(0, 48), st.integers(0, 48), st.booleans())
def test_candidate_moves_are_sorted_and_exact(row, col, diagonal) -> None:
    field = _shared_base()
    cell = (row, col)
    moves = field.candidate_moves(cell, diagonal=diagonal)
    if field.status[cell] != 2:
        return
    phi = np.asarray(field.phi_values)
    slopes = [m.slope for m in moves]
    assert slopes == sorted(slopes)
    for m in moves:
        assert m.cell == tuple(c + s for c, s in zip(cell, m.step, strict=True))
        assert np.isclose(m.delta, phi[m.cell] - phi[cell], rtol=1e-9, atol=1e-12)
        assert np.isclose(m.slope, m.delta / np.linalg.norm(m.direction))
        assert field.status[m.cell] in (1, 2)
    assert moves and moves[0].delta < 0  # a complete field always has a way down
    assert len(moves) <= (8 if diagonal else 4)


_BASE: list[HarmonicField] = []


def _shared_base() -> HarmonicField:
    if not _BASE:
        sc = base_boxes()
        field = HarmonicField(sc.grid)
        field.set_masks(sc.obstacles, sc.goals)
        field.relax()
        _BASE.append(field)
    return _BASE[0]


def test_gradient_is_exact_where_values_underflow_float64() -> None:
    sc = spiral_maze(49)
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    assert field.relax().extended
    x = sc.grid.centre(sc.start) + np.array([0.0, 0.3]) * sc.grid.spacing
    phi, grad = field.potential_and_gradient(x)
    assert phi > 1600 and math.isfinite(phi)  # V ≈ e^-1640, far below float64
    assert np.all(np.isfinite(grad)) and np.linalg.norm(grad) > 0.1
    assert np.asarray(field.values)[sc.start] == 0.0  # V itself underflows
    moves = field.candidate_moves(sc.start)
    assert moves[0].delta < 0


def test_queries_work_in_five_dimensions(rng) -> None:
    sc = arm_boxes()
    field = HarmonicField(sc.grid)
    field.set_masks(sc.obstacles, sc.goals)
    field.relax()
    x = rng.uniform(0.1, 3.0, size=(20, 5))
    phi, grad = field.potential_and_gradient(x)
    finite = np.isfinite(phi)
    assert finite.sum() > 10 and grad.shape == (20, 5)
    moves = field.candidate_moves(sc.start, diagonal=True)
    assert len(moves) <= 3**5 - 1 and moves[0].delta < 0


def test_one_dimensional_field() -> None:
    grid = GridSpec(cells=(50,), lower=(0.0,), upper=(5.0,))
    field = HarmonicField(grid)
    goals = np.zeros(50, bool)
    goals[10] = True
    field.set_masks(np.zeros(50, bool), goals)
    assert field.relax().complete
    phi = np.asarray(field.phi_values)
    assert np.all(np.diff(phi[10:]) > 0) and np.all(np.diff(phi[:11]) < 0)
    assert field.gradient(np.array([3.0]))[0] > 0


def test_one_point_queries_agree_with_the_vectorised_path() -> None:
    """The per-tick fast paths (one configuration) give what the array paths give."""
    from cbdsl.fields.grid import GridSpec

    rng = np.random.default_rng(7)
    grid = GridSpec(cells=(9, 7, 5), lower=(-1.0, 0.0, 2.0), upper=(1.0, 3.5, 4.0))
    pts = rng.uniform([-1.5, -0.5, 1.5], [1.5, 4.0, 4.5], size=(200, 3))
    for x in pts:
        i = np.floor((x - np.array(grid.lower)) / grid.spacing)
        expected = tuple(int(v) for v in np.clip(i, 0, np.array(grid.cells) - 1))
        assert grid.cell_of(x) == expected == grid.cell_of(list(x))
        inside = bool(np.all(x >= grid.lower) and np.all(x <= grid.upper))
        assert grid.contains(x) is inside
    assert grid.contains(np.array([np.nan, 1.0, 3.0])) is False
    assert not grid.spacing.flags.writeable and not grid.lower_array.flags.writeable
    assert grid == GridSpec(cells=(9, 7, 5), lower=(-1.0, 0.0, 2.0), upper=(1.0, 3.5, 4.0))
