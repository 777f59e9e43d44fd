"""The potential and its gradient at continuous configurations.

Cell values live at cell centres. A configuration ``x`` lies in the *dual cell*
spanned by the ``2ⁿ`` centres around it; ``V(x)`` is their multilinear
interpolation (thesis 4.2.5: "linearly interpolating from the potentials of its
surrounding nodes"). Centres outside the grid are the artificial boundary, at
the obstacle value ``V = 0``, so the potential rises toward the limits of the
C-space.

The controller potential is ``φ(x) = −ln V(x)``: 0 at goals, ``+∞`` at
obstacles, a strictly increasing function of the thesis's ``U = 1 − V`` (so
the same descent directions and critical points, no new minima), with
scale-free gradients ``∇φ = −∇V / V`` that do not vanish far from the goal.
:func:`potential_and_gradient` returns ``φ`` and the exact gradient of this
interpolant (so finite differences of ``φ`` agree with it inside a dual cell).
On a face between dual cells the upper cell's formula is used; at a cell
centre the average of the two one-sided derivatives is the thesis's central
difference, which :func:`node_gradient` computes directly, one-sided next to
obstacles and the boundary.

Fields with per-cell exponents interpolate after scaling the corners by their
largest exponent, so ``φ`` stays exact where ``V`` itself would underflow.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["node_gradient", "potential_and_gradient"]

_LN2 = math.log(2.0)


@nb.njit(cache=True)
def _interp(M, E, ext, shape, strides, lower, spacing, X):
    q, n = X.shape
    phi = np.empty(q)
    grad = np.zeros((q, n))
    i0 = np.empty(n, np.int64)
    t = np.empty(n)
    ncorner = 1 << n
    cm = np.empty(ncorner)
    ce = np.empty(ncorner, np.int64)
    for p in range(q):
        inside = True
        for k in range(n):
            s = (X[p, k] - lower[k]) / spacing[k] - 0.5
            if not (-0.5 <= s <= shape[k] - 0.5):
                inside = False
                break
            f = math.floor(s)
            i0[k] = np.int64(f)
            t[k] = s - f
        if not inside:
            phi[p] = math.inf
            continue
        top = -(1 << 62)
        for b in range(ncorner):
            c = 0
            valid = True
            for k in range(n):
                i = i0[k] + ((b >> k) & 1)
                if i < 0 or i >= shape[k]:
                    valid = False
                    break
                c += i * strides[k]
            if valid and M[c] != 0.0:
                cm[b] = M[c]
                ce[b] = E[c] if ext else 0
                if ce[b] > top:
                    top = ce[b]
            else:
                cm[b] = 0.0
                ce[b] = 0
        if top == -(1 << 62):
            phi[p] = math.inf
            continue
        v = 0.0
        for b in range(ncorner):
            if cm[b] == 0.0:
                continue
            val = math.ldexp(cm[b], max(ce[b] - top, -1100))
            w = 1.0
            for k in range(n):
                w *= t[k] if (b >> k) & 1 else 1.0 - t[k]
            v += w * val
            for k in range(n):
                dw = 1.0
                for j in range(n):
                    if j == k:
                        dw *= 1.0 if (b >> j) & 1 else -1.0
                    else:
                        dw *= t[j] if (b >> j) & 1 else 1.0 - t[j]
                grad[p, k] += dw * val / spacing[k]
        if v <= 0.0:
            phi[p] = math.inf
            for k in range(n):
                grad[p, k] = 0.0
            continue
        phi[p] = -(math.log(v) + top * _LN2)
        for k in range(n):
            grad[p, k] = -grad[p, k] / v
    return phi, grad


def potential_and_gradient(
    m: np.ndarray,
    e: np.ndarray | None,
    shape: np.ndarray,
    strides: np.ndarray,
    lower: np.ndarray,
    spacing: np.ndarray,
    x: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``φ(x)`` and ``∇φ(x)`` for rows of ``x``; ``(inf, 0)`` where ``V(x) = 0`` or off the grid."""
    E = e if e is not None else np.zeros(1, np.int32)
    return _interp(m, E, e is not None, shape, strides, lower, spacing, np.ascontiguousarray(x))


def node_gradient(phi_nodes: np.ndarray, cell: tuple[int, ...], spacing: np.ndarray) -> np.ndarray:
    """Thesis 4.2.5 at a cell centre: ``(φ(i+1) − φ(i−1)) / 2h`` per dimension.

    ``phi_nodes`` is the field's ``φ`` per cell (``+inf`` at obstacles). Next to an
    obstacle or the boundary the one-sided difference toward the free side is
    used; with obstacles on both sides the component is 0 (no way along it).
    """
    n = phi_nodes.ndim
    here = phi_nodes[cell]
    out = np.zeros(n)
    if not math.isfinite(here):
        return out
    for k in range(n):
        lo = list(cell)
        hi = list(cell)
        lo[k] -= 1
        hi[k] += 1
        f_lo = phi_nodes[tuple(lo)] if lo[k] >= 0 else math.inf
        f_hi = phi_nodes[tuple(hi)] if hi[k] < phi_nodes.shape[k] else math.inf
        if math.isfinite(f_lo) and math.isfinite(f_hi):
            out[k] = (f_hi - f_lo) / (2 * spacing[k])
        elif math.isfinite(f_hi):
            out[k] = (f_hi - here) / spacing[k]
        elif math.isfinite(f_lo):
            out[k] = (here - f_lo) / spacing[k]
    return out
