"""Subject-to restrictions: projection, search and null-space, as a theory.

The projections are the NumPy oracles of ``constraint_oracles.py`` (what the
compiled restriction is compared with); the search is the product's own.

Random quadratic potentials Φ_d(q) = ½ (q − c)ᵀ A (q − c) stand in for dominants.
"""

from __future__ import annotations

import numpy as np
from constraint_oracles import nnls, project_to_cone, project_to_nullspace, project_to_polyhedron
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import nnls as scipy_nnls

from cbdsl.composition.constraints import first_admissible

seeds = st.integers(0, 2**32 - 1)


def quadratic(rng: np.random.Generator, n: int):
    M = rng.normal(size=(n, n))
    A = M @ M.T + 0.1 * np.eye(n)
    c = rng.normal(size=n)
    return (lambda q: 0.5 * (q - c) @ A @ (q - c)), (lambda q: A @ (q - c))


@given(seed=seeds, m=st.integers(1, 8), n=st.integers(1, 6))
def test_nnls_matches_scipy(seed: int, m: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    A, b = rng.normal(size=(m, n)), rng.normal(size=m)
    ours, ref = nnls(A, b), scipy_nnls(A, b)[0]
    assert np.all(ours >= 0)
    assert np.linalg.norm(A @ ours - b) <= np.linalg.norm(A @ ref - b) + 1e-9


@given(seed=seeds, n=st.integers(1, 8), k=st.integers(1, 4))
def test_projection_never_counteracts_a_dominant_to_first_order(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=n)
    G = np.array([quadratic(rng, n)[1](q) for _ in range(k)])
    u = rng.normal(size=n)
    out = project_to_cone(u, G)
    scale = np.linalg.norm(G, axis=1) * np.linalg.norm(u)
    assert np.all(G @ out <= 1e-12 * scale + 1e-15)


@given(seed=seeds, n=st.integers(1, 6), k=st.integers(1, 3))
def test_projection_is_the_nearest_admissible_step(seed: int, n: int, k: int) -> None:
    """KKT: out = u − Gᵀλ with λ ≥ 0 and λ_i (g_i·out) = 0; no admissible sample is nearer."""
    rng = np.random.default_rng(seed)
    G, u = rng.normal(size=(k, n)), rng.normal(size=n)
    out = project_to_cone(u, G)
    for _ in range(200):
        v = rng.normal(size=n)
        v = project_to_cone(v, G) if np.any(G @ v > 0) else v
        assert np.linalg.norm(out - u) <= np.linalg.norm(v - u) + 1e-9
    assert np.linalg.norm(out) <= np.linalg.norm(u) + 1e-12


@given(seed=seeds, n=st.integers(1, 8))
def test_zero_gradient_dominant_leaves_the_subordinate_alone(seed: int, n: int) -> None:
    rng = np.random.default_rng(seed)
    u = rng.normal(size=n)
    assert np.array_equal(project_to_cone(u, np.zeros((2, n))), u)
    assert np.array_equal(project_to_cone(u, np.zeros((0, n))), u)
    assert np.allclose(project_to_nullspace(u, [np.zeros((3, n))]), u)
    assert np.array_equal(project_to_nullspace(u, []), u)


def test_admissible_step_is_unchanged() -> None:
    G = np.array([[1.0, 0.0], [0.0, 1.0]])
    u = np.array([-1.0, -2.0])
    assert np.array_equal(project_to_cone(u, G), u)
    assert np.allclose(project_to_cone(np.array([1.0, -2.0]), G), [0.0, -2.0])


@given(seed=seeds, n=st.integers(2, 8), k=st.integers(1, 3))
def test_nullspace_step_is_in_the_dominants_nullspace(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    Js = [rng.normal(size=(rng.integers(1, n), n)) for _ in range(k)]
    u = rng.normal(size=n)
    out = project_to_nullspace(u, Js)
    for J in Js:
        assert np.allclose(J @ out, 0.0, atol=1e-9 * np.linalg.norm(J) * np.linalg.norm(u))


@given(seed=seeds, n=st.integers(1, 6), k=st.integers(1, 3))
def test_search_never_increases_a_dominant_exactly(seed: int, n: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=n)
    dominants = [quadratic(rng, n)[0] for _ in range(k)]
    candidates = 0.2 * rng.normal(size=(3**n if n <= 3 else 60, n))
    changes = [lambda s, f=f: f(q + s) - f(q) for f in dominants]
    pick = first_admissible(candidates, changes)
    if pick is None:
        assert all(any(c(s) > 0 for c in changes) for s in candidates)
    else:
        assert all(c(candidates[pick]) <= 0 for c in changes)
        assert all(any(c(s) > 0 for c in changes) for s in candidates[:pick])


@given(seed=seeds, n=st.integers(1, 6), k=st.integers(1, 4))
def test_polyhedron_projection_is_feasible_nearest_and_a_cone_at_zero(seed, n, k) -> None:
    rng = np.random.default_rng(seed)
    A, u = rng.normal(size=(k, n)), rng.normal(size=n) * 2
    b = rng.uniform(0, 1, size=k)
    out = project_to_polyhedron(u, A, b)
    assert np.all(A @ out <= b + 1e-9)
    for _ in range(100):
        v = rng.normal(size=n) * 2
        if np.all(A @ v <= b):
            assert np.linalg.norm(out - u) <= np.linalg.norm(v - u) + 1e-9
    assert np.allclose(project_to_polyhedron(u, A, np.zeros(k)), project_to_cone(u, A), atol=1e-9)
