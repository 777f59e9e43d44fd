"""Numba kernels of the restriction: one compiled call per subordinate and tick.

:func:`restrict_step` is the step nearest ``u`` with ``E u = 0`` and ``G u ≤ h``
(``h ≥ 0``): the null space of ``E`` by a singular value decomposition, then
Lawson and Hanson's least-distance programming in it, by the active-set NNLS of
:func:`nnls`. The tests compare it on random problems with plain NumPy
references of the same algorithms (``tests/constraint_oracles.py``); compiled,
it avoids NumPy's per-call overhead, which dominates on the composition's
9-coordinate problems.

:func:`limit_rows` builds the position limits' rows ``A u ≤ b`` (what
:meth:`cbdsl.composition.tree.PositionLimits.rows` returns) in one call too.

``cache=True`` and ``nogil`` like every kernel of cbdsl; the arguments must be
contiguous float64 arrays (``E`` and ``G`` 2-D with ``len(u)`` columns).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["limit_rows", "nnls", "restrict_step"]

_EPS = float(np.finfo(np.float64).eps)
#: Singular values below this times max(σ_max, 1) count as zero (the null space's rank test).
_RANK_TOL = 1e-10
#: ``|r_last|`` below this means an infeasible least-distance problem (cannot happen, h ≥ 0).
_INFEASIBLE = 1e-14


@numba.njit(cache=True, nogil=True)
def nnls(A, b):  # pragma: no cover - compiled
    """``argmin_{x ≥ 0} ‖A x − b‖₂`` by the Lawson–Hanson active-set method."""
    m, n = A.shape
    x = np.zeros(n)
    passive = np.zeros(n, dtype=np.bool_)
    w = A.T @ (b - A @ x)
    norm1 = 0.0
    for j in range(n):
        col = 0.0
        for i in range(m):
            col += abs(A[i, j])
        norm1 = max(norm1, col)
    tol = 10.0 * _EPS * max(norm1, 1.0) * max(m, n)
    for _ in range(3 * n + 10):
        best, k = -np.inf, -1
        for j in range(n):
            if not passive[j] and w[j] > best:
                best, k = w[j], j
        if k < 0 or best <= tol:
            break
        passive[k] = True
        while True:
            idx = np.flatnonzero(passive)
            if idx.shape[0] == 0:  # rounding dropped every variable, the new one too
                break
            sub = np.ascontiguousarray(A[:, idx])
            sol = np.linalg.lstsq(sub, b, rcond=_EPS * max(m, idx.shape[0]))[0]
            z = np.zeros(n)
            z[idx] = sol
            if np.all(sol > tol):
                x = z
                break
            alpha = np.inf
            for j in idx:
                if z[j] <= tol:
                    # x[j] ≤ z[j] only where x[j] is already at 0 to rounding: no step
                    gap = x[j] - z[j]
                    alpha = min(alpha, x[j] / gap if gap > 0.0 else 0.0)
            x = x + alpha * (z - x)
            for j in range(n):
                if passive[j] and not x[j] > tol:
                    passive[j] = False
                if not passive[j]:
                    x[j] = 0.0
        w = A.T @ (b - A @ x)
    return x


@numba.njit(cache=True, nogil=True)
def _polyhedron(u, A, b):  # pragma: no cover - compiled
    """The point nearest ``u`` with ``A · step ≤ b`` (``b ≥ 0``), by least-distance programming."""
    n, k = u.shape[0], A.shape[0]
    Au = A @ u
    if k == 0 or np.all(Au <= b):
        return u.copy()
    E = np.empty((n + 1, k))
    for i in range(n):
        for j in range(k):
            E[i, j] = -A[j, i]
    for j in range(k):
        E[n, j] = Au[j] - b[j]
    f = np.zeros(n + 1)
    f[n] = 1.0
    r = E @ nnls(E, f) - f
    if abs(r[n]) < _INFEASIBLE:
        return np.zeros(n)
    return u - r[:n] / r[n]


@numba.njit(cache=True, nogil=True)
def _nullspace(E):  # pragma: no cover - compiled
    """An orthonormal basis (columns) of the null space of the rows of ``E``."""
    _, s, vt = np.linalg.svd(E)
    top = 0.0
    for v in s:
        top = max(top, v)
    cut = _RANK_TOL * max(top, 1.0)
    rank = 0
    for v in s:
        if v > cut:
            rank += 1
    return np.ascontiguousarray(vt[rank:].T)


@numba.njit(cache=True, nogil=True)
def restrict_step(u, E, G, h):  # pragma: no cover - compiled
    """The step nearest ``u`` with ``E u = 0`` and ``G u ≤ h``; see the module docstring."""
    if E.shape[0] == 0:
        return _polyhedron(u, G, h) if G.shape[0] else u.copy()
    N = _nullspace(E)
    if N.shape[1] == 0:
        return np.zeros_like(u)
    v = N.T @ u
    if G.shape[0] == 0:
        return N @ v
    return N @ _polyhedron(v, np.ascontiguousarray(G @ N), h)


@numba.njit(cache=True, nogil=True)
def limit_rows(q, lower, upper, margin, band, braking):  # pragma: no cover - compiled
    """Rows ``A u ≤ b`` of position limits at ``q``: upper limits first, then lower.

    ``margin`` and ``band`` per coordinate; ``braking`` [s], ``0`` for none (then only
    coordinates within the margin get a row, with ``b = 0``).
    """
    n = q.shape[0]
    hi = upper - margin - q
    lo = q - (lower + margin)
    at_hi = np.zeros(n, dtype=np.bool_)
    at_lo = np.zeros(n, dtype=np.bool_)
    k = 0
    for i in range(n):
        reach = band[i] if braking != 0.0 else 0.0
        at_hi[i] = hi[i] <= reach
        at_lo[i] = lo[i] <= reach
        k += int(at_hi[i]) + int(at_lo[i])
    A = np.zeros((k, n))
    b = np.zeros(k)
    r = 0
    for side in range(2):
        for i in range(n):
            if at_hi[i] if side == 0 else at_lo[i]:
                A[r, i] = 1.0 if side == 0 else -1.0
                if braking != 0.0:
                    b[r] = max(hi[i] if side == 0 else lo[i], 0.0) / braking
                r += 1
    return A, b
