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
    """Per point: ``V(x) = v·2^top`` and ``∇V(x) = g·2^top``; ``v = 0`` off the grid."""
    q, n = X.shape
    val = np.zeros(q)
    top_out = np.zeros(q, np.int64)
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
            continue
        v = 0.0
        for b in range(ncorner):
            if cm[b] == 0.0:
                continue
            corner = math.ldexp(cm[b], max(ce[b] - top, -1100))
            w = 1.0
            for k in range(n):
                w *= t[k] if (b >> k) & 1 else 1.0 - t[k]
            v += w * corner
            for k in range(n):
                dw = 1.0
                for j in range(n):
                    if j == k:
                        dw *= 1.0 if (b >> j) & 1 else -1.0
                    else:
                        dw *= t[j] if (b >> j) & 1 else 1.0 - t[j]
                grad[p, k] += dw * corner / spacing[k]
        val[p] = v
        top_out[p] = top
    return val, top_out, grad


_NO_EXPONENTS = np.zeros(1, np.int32)


def potential_and_gradient(
    parts: list[tuple[float, np.ndarray, np.ndarray | None]],
    shape: np.ndarray,
    strides: np.ndarray,
    lower: np.ndarray,
    spacing: np.ndarray,
    x: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``φ(x)`` and ``∇φ(x)`` for rows of ``x``; ``(inf, 0)`` where ``V(x) = 0`` or off the grid.

    ``parts`` is the field as ``[(weight, M, E or None), …]``: the interpolated ``V``
    is ``Σ weight·V_part(x)``, combined at a common binary scale.
    """
    pts = np.ascontiguousarray(x, dtype=np.float64)
    if len(parts) == 1 and parts[0][2] is None:  # the fast path: one part, no exponents
        weight, m, _ = parts[0]
        v, _, g = _interp(m, _NO_EXPONENTS, False, shape, strides, lower, spacing, pts)
        if len(v) == 1:  # one point (every tick): no masked array arithmetic
            v0 = float(v[0])
            if v0 > 0:
                return np.array([-math.log(weight * v0)]), g / -v0
            return np.array([np.inf]), np.zeros_like(g)
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.where(v > 0, -np.log(weight * v), np.inf)
            grad = np.where(v[:, None] > 0, -g / v[:, None], 0.0)
        return phi, grad
    pieces = []
    for weight, m, e in parts:
        E = e if e is not None else np.zeros(1, np.int32)
        v, top, g = _interp(m, E, e is not None, shape, strides, lower, spacing, pts)
        pieces.append((weight, v, top, g))
    low = np.iinfo(np.int64).min
    top = np.full(pts.shape[0], low)
    for _, v, t, _ in pieces:
        top = np.maximum(top, np.where(v > 0, t, low))
    top = np.where(top == low, 0, top)
    value = np.zeros(pts.shape[0])
    grad = np.zeros(pts.shape)
    for weight, v, t, g in pieces:
        scale = np.ldexp(weight, np.clip(t - top, -1100, 0))
        value += scale * v
        grad += scale[:, None] * g
    with np.errstate(divide="ignore", invalid="ignore"):
        phi = np.where(value > 0, -(np.log(value) + top * _LN2), np.inf)
        grad = np.where(value[:, None] > 0, -grad / value[:, None], 0.0)
    return phi, grad


def node_gradient(deltas: dict[tuple[int, ...], float], spacing: np.ndarray) -> np.ndarray:
    """Thesis 4.2.5 at a cell centre: ``(φ(i+1) − φ(i−1)) / 2h`` per dimension.

    ``deltas`` maps each axis step (``±1`` along one dimension) to the exact
    ``φ(neighbour) − φ(cell)`` (``+inf`` into an obstacle or off the grid). Next to
    an obstacle or the boundary the one-sided difference toward the free side is
    used; with obstacles on both sides the component is 0 (no way along it).
    """
    n = len(spacing)
    out = np.zeros(n)
    for k in range(n):
        up = deltas[tuple(1 if j == k else 0 for j in range(n))]
        down = deltas[tuple(-1 if j == k else 0 for j in range(n))]
        if math.isfinite(up) and math.isfinite(down):
            out[k] = (up - down) / (2 * spacing[k])
        elif math.isfinite(up):
            out[k] = up / spacing[k]
        elif math.isfinite(down):
            out[k] = -down / spacing[k]
    return out
