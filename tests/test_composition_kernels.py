"""The compiled restriction equals its NumPy reference on random small problems.

:func:`cbdsl.composition.kernels.restrict_step` is what every tick runs;
:func:`constraint_oracles.project_to_feasible` (and its NNLS, test oracles) is the
reference it must agree with, including the degenerate shapes: no equalities, no
inequalities, rank-deficient equalities, a null space of dimension zero, bounds of 0.
"""

from __future__ import annotations

import numpy as np
from constraint_oracles import nnls, project_to_feasible
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import nnls as scipy_nnls

from cbdsl.composition import kernels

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


def reference_rows(limits, q):
    """PositionLimits.rows as NumPy computes it (the formula the kernel replaces)."""
    n = len(q)
    hi = limits.upper - limits.margin - q
    lo = q - (limits.lower + limits.margin)
    reach = limits.band if limits.braking else np.zeros(n)
    at_hi = np.flatnonzero(hi <= reach)
    at_lo = np.flatnonzero(lo <= reach)
    A = np.zeros((len(at_hi) + len(at_lo), n))
    A[np.arange(len(at_hi)), at_hi] = 1.0
    A[len(at_hi) + np.arange(len(at_lo)), at_lo] = -1.0
    dist = np.concatenate([hi[at_hi], lo[at_lo]])
    b = np.maximum(dist, 0.0) / limits.braking if limits.braking else np.zeros(len(dist))
    return A, b


@given(
    seed=seeds,
    n=st.integers(1, 9),
    braking=st.sampled_from([None, 0.0, 0.4, 2.0]),
    per_coordinate=st.booleans(),
)
def test_limit_rows_equal_the_numpy_formula(seed, n, braking, per_coordinate) -> None:
    from cbdsl.composition.tree import PositionLimits

    rng = np.random.default_rng(seed)
    lower = rng.uniform(-2, 0, n)
    upper = lower + rng.uniform(0.1, 3, n)
    lower[rng.uniform(size=n) < 0.2] = -np.inf
    upper[rng.uniform(size=n) < 0.2] = np.inf
    margin = rng.uniform(0, 0.05, n) if per_coordinate else 1e-3
    band = rng.uniform(0, 0.6, n) if per_coordinate else 0.5
    limits = PositionLimits(lower, upper, margin=margin, braking=braking, band=band)
    for _ in range(5):
        q = rng.uniform(np.maximum(lower, -3) - 0.1, np.minimum(upper, 3) + 0.1)
        A, b = limits.rows(q)
        A_ref, b_ref = reference_rows(limits, q)
        np.testing.assert_array_equal(A, A_ref)
        np.testing.assert_array_equal(b, b_ref)
