"""NumPy references of the subject-to restriction: test oracles, not part of cbdsl.

Composition runs the compiled :func:`cbdsl.composition.kernels.restrict_step`
and :func:`cbdsl.composition.kernels.nnls`; the tests compare them with these
plain NumPy versions (and these with scipy) on random problems.

- :func:`project_to_cone`: the Euclidean projection of ``u`` onto the cone
  ``{u : G u ≤ 0}`` whose rows are the dominants' gradients. By Moreau's
  decomposition that is ``u − Gᵀλ`` with ``λ = argmin_{λ ≥ 0} ‖Gᵀλ − u‖``, a
  non-negative least squares problem on the dual, solved exactly by :func:`nnls`.
- :func:`project_to_polyhedron`, :func:`project_to_feasible`: least-distance
  programming with inequalities, then with equalities eliminated first.
- :func:`project_to_nullspace`: strict null-space control, ``u ← (I − J⁺J) u``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "nnls",
    "nullspace_basis",
    "project_to_cone",
    "project_to_feasible",
    "project_to_nullspace",
    "project_to_polyhedron",
]

#: Gradients shorter than this impose no constraint (a dominant at rest).
GRADIENT_FLOOR = 1e-12


def nnls(A: np.ndarray, b: np.ndarray, max_iter: int | None = None) -> np.ndarray:
    """``argmin_{x ≥ 0} ‖A x − b‖₂`` by the Lawson–Hanson active-set method.

    Meant for the small problems of composition (a column per dominant). Exact
    up to floating point: it terminates when the KKT conditions hold.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    m, n = A.shape
    x = np.zeros(n)
    passive = np.zeros(n, dtype=bool)
    w = A.T @ (b - A @ x)
    tol = 10.0 * np.finfo(float).eps * max(np.linalg.norm(A, 1), 1.0) * max(m, n)
    limit = max_iter if max_iter is not None else 3 * n + 10
    for _ in range(limit):
        if passive.all() or np.max(np.where(passive, -np.inf, w)) <= tol:
            break
        passive[int(np.argmax(np.where(passive, -np.inf, w)))] = True
        while True:
            z = np.zeros(n)
            z[passive] = np.linalg.lstsq(A[:, passive], b, rcond=None)[0]
            if np.all(z[passive] > tol):
                x = z
                break
            neg = passive & (z <= tol)
            alpha = np.min(x[neg] / (x[neg] - z[neg]))
            x = x + alpha * (z - x)
            passive &= x > tol
            x[~passive] = 0.0
        w = A.T @ (b - A @ x)
    return x


def project_to_cone(u: np.ndarray, gradients: np.ndarray) -> np.ndarray:
    """The step nearest ``u`` with ``g · step ≤ 0`` for every row ``g`` of ``gradients``.

    Rows shorter than :data:`GRADIENT_FLOOR` are ignored. With no active row
    the step is ``u`` itself. The result satisfies the constraints up to
    rounding (``g · step ≤ ~1e-15 ‖g‖ ‖u‖``).
    """
    u = np.asarray(u, dtype=float)
    G = np.atleast_2d(np.asarray(gradients, dtype=float))
    if G.size == 0:
        return u.copy()
    G = G[np.linalg.norm(G, axis=1) > GRADIENT_FLOOR]
    if len(G) == 0 or np.all(G @ u <= 0.0):
        return u.copy()
    return u - G.T @ nnls(G.T, u)


def project_to_polyhedron(u: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The step nearest ``u`` with ``A · step ≤ b``, for ``b ≥ 0`` (the zero step is allowed).

    Lawson and Hanson's least-distance programming: with ``x = step − u`` the
    problem is ``min ‖x‖`` subject to ``−A x ≥ A u − b``, solved exactly by one
    NNLS on ``E = [−Aᵀ; (A u − b)ᵀ]`` against ``e_{n+1}``. With ``b = 0`` it is
    :func:`project_to_cone`.
    """
    u = np.asarray(u, dtype=float)
    A = np.atleast_2d(np.asarray(A, dtype=float))
    b = np.asarray(b, dtype=float).reshape(-1)
    if A.size == 0 or np.all(A @ u <= b):
        return u.copy()
    h = A @ u - b
    E = np.vstack([-A.T, h[None, :]])
    f = np.zeros(len(u) + 1)
    f[-1] = 1.0
    lam = nnls(E, f)
    r = E @ lam - f
    if abs(r[-1]) < 1e-14:  # infeasible: cannot happen with b ≥ 0, kept as a guard
        return np.zeros_like(u)
    return u - r[:-1] / r[-1]


def nullspace_basis(equalities: np.ndarray) -> np.ndarray:
    """An orthonormal basis (columns) of the null space of the rows of ``equalities``."""
    _, s, vt = np.linalg.svd(np.atleast_2d(equalities))
    rank = int(np.sum(s > 1e-10 * max(s.max(initial=0.0), 1.0)))
    return vt[rank:].T


def project_to_feasible(
    u: np.ndarray, equalities: np.ndarray, inequalities: np.ndarray, bounds: np.ndarray
) -> np.ndarray:
    """The step nearest ``u`` with ``E u = 0`` and ``G u ≤ h`` (``h ≥ 0``).

    The equalities (a holding dominant's task, a base's no-sideslip row) are
    eliminated by the null space ``N`` of ``E``; the inequalities (dominants'
    half-spaces, position limits) are then met by :func:`project_to_polyhedron`
    of ``Nᵀu`` against ``G N``. The reference of the compiled
    :func:`cbdsl.composition.kernels.restrict_step`, which composition uses.
    """
    if len(equalities):
        N = nullspace_basis(equalities)
        if N.shape[1] == 0:
            return np.zeros_like(u)
        if len(inequalities) == 0:
            return N @ (N.T @ u)
        return N @ project_to_polyhedron(N.T @ u, inequalities @ N, bounds)
    return project_to_polyhedron(u, inequalities, bounds) if len(inequalities) else u.copy()


def project_to_nullspace(u: np.ndarray, jacobians: Sequence[np.ndarray]) -> np.ndarray:
    """``(I − J⁺J) u`` for ``J`` the stacked ``jacobians`` (each k×n); ``u`` when there are none."""
    u = np.asarray(u, dtype=float)
    rows = [np.atleast_2d(J) for J in jacobians if np.size(J)]
    if not rows:
        return u.copy()
    J = np.vstack(rows)
    return u - np.linalg.pinv(J) @ (J @ u)
