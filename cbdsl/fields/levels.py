"""The wide-range path: symmetric SOR in goal-distance order, with per-cell exponents.

Used for fields whose values span more than float64 comfortably holds (long
narrow corridors, mazes), where the red-black sweep is also at its weakest.
Two reasons, both measured (``docs/fields.md``):

* **Range.** Values are stored as ``M·2^E`` (:mod:`cbdsl.fields.extended`), so a
  cell 1,200 corridor cells from the goal (``V ≈ 10⁻⁷⁰⁰``) keeps full relative
  precision.
* **Order.** In a corridor the *relative* error of a cell is almost entirely
  inherited from its neighbour nearer the goal (the inward neighbour carries
  ``1/(1 + ρ²) ≈ 93 %`` of the weight in a 2-D corridor one cell wide). A sweep
  that visits cells in order of their distance to the goal — outward, then back
  inward — carries that information along the whole corridor in one pass, where
  a red-black sweep moves it about one cell. Cells at the same distance are
  never neighbours (the grid graph is bipartite), so this is a multicolour
  ordering with one colour per distance: consistently ordered, like red-black.

The update is the same as on the fast path: drift-limited SOR with the
positivity floor, on ``V = 1 − U``. Loops are serial; the fields that need this
path are small.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from cbdsl.fields.redblack import sor_step

__all__ = ["distance_order", "sweep_loop"]


@nb.njit(cache=True)
def distance_order(dist: np.ndarray, relaxed: np.ndarray, dmax: int) -> np.ndarray:
    """The relaxed cells sorted by distance to the goal, by index within a distance."""
    counts = np.zeros(dmax + 2, np.int64)
    for c in range(dist.size):
        if relaxed[c]:
            counts[dist[c] + 1] += 1
    for d in range(1, dmax + 2):
        counts[d] += counts[d - 1]
    order = np.empty(counts[dmax + 1], np.int64)
    for c in range(dist.size):
        if relaxed[c]:
            d = dist[c]
            order[counts[d]] = c
            counts[d] += 1
    return order


@nb.njit(cache=True, error_model="numpy")
def _pass(M, E, bits, strides, order, cnt, start, stop, step, omega, tol, inv, neumann, limit):
    n = strides.size
    unsettled = 0
    t = start
    while t != stop:
        c = np.uint64(order[t])
        t += step
        ec = E[c]
        m = bits[c]
        s = 0.0
        mx = 0.0
        for k in range(n):
            st = np.uint64(strides[k])
            for side in range(2):
                if m & (1 << (2 * k + side)):
                    j = c + st if side else c - st
                    a = M[j]
                    if a != 0.0:
                        d = E[j] - ec
                        d = -1100 if d < -1100 else (1000 if d > 1000 else d)
                        a = math.ldexp(a, d)
                        s += a
                        mx = a if a > mx else mx
        gs = s / cnt[c] if neumann else s * inv
        new, r = sor_step(M[c], gs, s, mx, True, omega, limit)
        mant, ex = math.frexp(new)
        M[c] = mant
        E[c] = ec + ex
        if abs(r) > tol * gs:
            unsettled += 1
    return unsettled


@nb.njit(cache=True)
def _loop(M, E, bits, strides, order, cnt, omega, tol, inv, neumann, limit, max_sweeps):
    n = order.size
    for k in range(1, max_sweeps + 1):
        u = _pass(M, E, bits, strides, order, cnt, 0, n, 1, omega, tol, inv, neumann, limit)
        u += _pass(M, E, bits, strides, order, cnt, n - 1, -1, -1, omega, tol, inv, neumann, limit)
        if u == 0:
            return k, True
    return max_sweeps, False


def sweep_loop(
    M: np.ndarray,
    E: np.ndarray,
    bits: np.ndarray,
    strides: np.ndarray,
    order: np.ndarray,
    cnt: np.ndarray,
    omega: float,
    tol: float,
    inv: float,
    neumann: bool,
    limit: bool,
    max_sweeps: int,
) -> tuple[int, bool]:
    """Symmetric sweeps (outward, then inward) in place until settled; ``(sweeps, settled)``.

    ``M`` and ``E`` are the normalised mantissas and exponents in natural order;
    ``cnt`` is as in :func:`cbdsl.fields.redblack.relax_counts`.
    """
    if order.size == 0:
        return 0, True
    k, ok = _loop(M, E, bits, strides, order, cnt, omega, tol, inv, neumann, limit, max_sweeps)
    return int(k), bool(ok)
