"""The relaxed field is the solution of its discrete system: a direct sparse solve agrees.

The reference system is built here from the masks alone (not from cbdsl's
classification), for the Dirichlet, Neumann and blended boundary conditions of
thesis 3.1.5.1 with the artificial boundary at the obstacle value:

* Dirichlet: ``2n·Vᵢ = Σ_{axis neighbours j} Vⱼ`` (obstacles, boundary: 0);
* Neumann: ``Nᵢ·Vᵢ = Σ_{non-obstacle j} Vⱼ`` with ``Nᵢ = 2n − #obstacle neighbours``
  (the boundary still counts, at 0); free cells that cannot reach the grid's edge
  through free cells (walled in, or only through a goal) are exactly 1.

Goals are 1 and cells cut off from every goal 0. The solve is equilibrated
(rows and columns scaled by the relaxed values), so the reference keeps full
relative accuracy in small values; the comparison is relative, to 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from cbdsl.fields import GridSpec, HarmonicField, RelaxSettings


def _neighbours(shape: tuple[int, ...]):
    """``(i, j)`` flat index pairs of axis neighbours, and per cell the number of ghosts."""
    idx = np.arange(int(np.prod(shape))).reshape(shape)
    pairs = []
    for axis in range(len(shape)):
        a = np.take(idx, range(shape[axis] - 1), axis=axis).ravel()
        b = np.take(idx, range(1, shape[axis]), axis=axis).ravel()
        pairs.append(np.stack([a, b], axis=1))
    return np.concatenate(pairs)


def reference(obstacles: np.ndarray, goals: np.ndarray, k: float, scale: np.ndarray):
    """The exact blended ``V`` on every cell, by scipy's direct solver."""
    shape = obstacles.shape
    n = len(shape)
    size = obstacles.size
    obst = obstacles.ravel()
    goal = goals.ravel() & ~obst
    free = ~obst & ~goal
    pairs = _neighbours(shape)
    open_pairs = pairs[~obst[pairs[:, 0]] & ~obst[pairs[:, 1]]]
    graph = sp.coo_matrix(
        (np.ones(len(open_pairs)), (open_pairs[:, 0], open_pairs[:, 1])), shape=(size, size)
    )
    _, label = csgraph.connected_components(graph, directed=False)
    goal_labels = np.unique(label[goal])
    reachable = free & np.isin(label, goal_labels)
    # Neumann anchors: free cells joined through free cells to a free cell on the grid's
    # edge (one with fewer than 2n neighbours); goals do not join
    free_pairs = pairs[free[pairs[:, 0]] & free[pairs[:, 1]]]
    free_graph = sp.coo_matrix(
        (np.ones(len(free_pairs)), (free_pairs[:, 0], free_pairs[:, 1])), shape=(size, size)
    )
    _, free_label = csgraph.connected_components(free_graph, directed=False)
    degree_all = np.bincount(pairs.ravel(), minlength=size)
    edge_labels = np.unique(free_label[free & (degree_all < 2 * n)])
    anchored = free & np.isin(free_label, edge_labels)
    obstacle_nbrs = np.bincount(
        np.concatenate([pairs[obst[pairs[:, 1]], 0], pairs[obst[pairs[:, 0]], 1]]),
        minlength=size,
    )

    def solve(neumann: bool) -> np.ndarray:
        v = np.where(goal, 1.0, 0.0)
        unknown = reachable & (anchored if neumann else True)
        if neumann:
            v[reachable & ~anchored] = 1.0
        cells = np.flatnonzero(unknown)
        pos = np.full(size, -1)
        pos[cells] = np.arange(cells.size)
        diag = (2 * n - obstacle_nbrs[cells]) if neumann else np.full(cells.size, 2 * n)
        rows, cols = [], []
        rhs = np.zeros(cells.size)
        for a, b in ((0, 1), (1, 0)):
            i, j = open_pairs[:, a], open_pairs[:, b]
            sel = unknown[i]
            i, j = i[sel], j[sel]
            inner = unknown[j]
            rows.append(pos[i[inner]])
            cols.append(pos[j[inner]])
            np.add.at(rhs, pos[i[~inner]], v[j[~inner]])
        r, c = np.concatenate(rows), np.concatenate(cols)
        a_mat = sp.csr_matrix((-np.ones(r.size), (r, c)), shape=(cells.size,) * 2)
        a_mat = a_mat + sp.diags(diag.astype(float))
        d = sp.diags(scale[cells])  # equilibrate: unknowns w = v / scale
        w = spla.spsolve((d @ a_mat @ d).tocsc(), scale[cells] * rhs)
        v[cells] = w * scale[cells]
        return v

    if k == 1.0:
        return solve(False)
    if k == 0.0:
        return solve(True)
    return k * solve(False) + (1.0 - k) * solve(True)


def _random_map(rng: np.random.Generator, shape: tuple[int, ...], density: float):
    obstacles = rng.random(shape) < density
    goals = np.zeros(shape, bool)
    for _ in range(2):
        cell = tuple(int(rng.integers(0, s)) for s in shape)
        goals[cell] = True
        obstacles[cell] = False
    return obstacles, goals


CASES = [((24, 20), 0.25), ((30, 31), 0.15), ((8, 9, 7), 0.2), ((6, 6, 6), 0.3)]


@pytest.mark.parametrize("k", [1.0, 0.0, 0.5], ids=["dirichlet", "neumann", "blend"])
@pytest.mark.parametrize("shape,density", CASES, ids=[str(c[0]) for c in CASES])
def test_field_matches_a_direct_sparse_solve(rng, shape, density, k) -> None:
    obstacles, goals = _random_map(rng, shape, density)
    grid = GridSpec(cells=shape, lower=(0.0,) * len(shape), upper=(1.0,) * len(shape))
    field = HarmonicField(grid, RelaxSettings(tol=1e-11, boundary_k=k))
    field.set_masks(obstacles, goals)
    report = field.relax()
    assert report.converged, report.reason
    mine = np.asarray(field.values).ravel()
    ref = reference(obstacles, goals, k, scale=np.where(mine > 0, mine, 1.0))
    positive = ref > 0
    assert np.array_equal(positive, mine > 0)
    rel = np.abs(mine[positive] - ref[positive]) / ref[positive]
    assert rel.max() < 1e-8
    # and in the thesis's representation, absolutely
    assert np.max(np.abs((1 - mine) - (1 - ref))) < 1e-8


def test_default_tolerance_is_accurate_to_a_few_times_tol(rng) -> None:
    obstacles, goals = _random_map(rng, (40, 40), 0.2)
    grid = GridSpec(cells=(40, 40), lower=(0.0, 0.0), upper=(1.0, 1.0))
    field = HarmonicField(grid)
    field.set_masks(obstacles, goals)
    field.relax()
    mine = np.asarray(field.values).ravel()
    ref = reference(obstacles, goals, 1.0, scale=np.where(mine > 0, mine, 1.0))
    positive = ref > 0
    rel = np.abs(mine[positive] - ref[positive]) / ref[positive]
    assert rel.max() < 20 * field.settings.tol
