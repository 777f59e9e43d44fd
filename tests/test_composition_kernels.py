"""The compiled restriction equals its NumPy reference on random small problems.

:func:`cbdsl.composition.kernels.restrict_step` is what every tick runs;
:func:`cbdsl.composition.constraints.project_to_feasible` (and its NNLS) is the
reference it must agree with, including the degenerate shapes: no equalities, no
inequalities, rank-deficient equalities, a null space of dimension zero, bounds of 0.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import nnls as scipy_nnls

from cbdsl.composition import kernels
from cbdsl.composition.constraints import nnls, project_to_feasible

seeds = st.integers(0, 2**32 - 1)


def problem(seed: int, n: int, e: int, g: int, rank_drop: bool):
    rng = np.random.default_rng(seed)
    u = rng.normal(size=n) * 2
    E = rng.normal(size=(e, n))
    if rank_drop and e >= 2:
        E[-1] = E[0] * 0.5  # a line projector's Jacobian: 3 rows of rank 2
    G = rng.normal(size=(g, n))
    h = np.where(rng.uniform(size=g) < 0.5, 0.0, rng.uniform(0, 1, size=g))
    return u, E, G, h


@given(
    seed=seeds,
    n=st.integers(1, 9),
    e=st.integers(0, 4),
    g=st.integers(0, 4),
    rank_drop=st.booleans(),
)
def test_restrict_step_equals_the_numpy_reference(seed, n, e, g, rank_drop) -> None:
    u, E, G, h = problem(seed, n, e, g, rank_drop)
    fast = kernels.restrict_step(u, E, G, h)
    ref = project_to_feasible(u, E, G, h)
    scale = 1.0 + float(np.linalg.norm(u))
    np.testing.assert_allclose(fast, ref, atol=1e-9 * scale, rtol=0)
    assert np.all(E @ fast <= 1e-9 * scale) and np.all(-(E @ fast) <= 1e-9 * scale)
    assert np.all(G @ fast <= h + 1e-9 * scale)


@given(seed=seeds, m=st.integers(1, 10), n=st.integers(1, 6))
def test_compiled_nnls_equals_the_reference_and_scipy(seed: int, m: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    A, b = rng.normal(size=(m, n)), rng.normal(size=m)
    fast = kernels.nnls(A, b)
    assert np.all(fast >= 0)
    np.testing.assert_allclose(fast, nnls(A, b), atol=1e-9)
    best = np.linalg.norm(A @ scipy_nnls(A, b)[0] - b)
    assert np.linalg.norm(A @ fast - b) <= best + 1e-9


def test_an_admissible_step_is_returned_unchanged_and_a_full_rank_equality_stops_it() -> None:
    u = np.array([1.0, -2.0, 0.5])
    G = np.array([[-1.0, 0.0, 0.0]])
    assert np.array_equal(kernels.restrict_step(u, np.zeros((0, 3)), G, np.zeros(1)), u)
    assert np.array_equal(
        kernels.restrict_step(u, np.eye(3), np.zeros((0, 3)), np.zeros(0)), np.zeros(3)
    )
