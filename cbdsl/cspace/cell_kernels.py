"""The numba kernel that marks base-grid cells near a polygon.

:func:`mark_cells` marks the cells of a window of the base grid that come within a
radius of a polygon, by their centre or (``conservative``) by any part of the
cell; see :mod:`cbdsl.cspace.base` for why both exist. The distances are
:mod:`cbdsl.geometry.kernels`'; the NumPy functions of :mod:`cbdsl.geometry.polygon`
compute the same quantities more slowly, and the tests check one against the other.

``cache=True`` and ``nogil`` like every kernel here, not ``parallel`` (a call
takes well under a millisecond on the thesis grid).
"""

from __future__ import annotations

import numba

from cbdsl.geometry.kernels import polygon_dist2, square_segment_dist2

__all__ = ["mark_cells"]


@numba.njit(cache=True, nogil=True)
def mark_cells(mask, x0, hx, y0, hy, i0, i1, j0, j1, vx, vy, radius, conservative):
    """Mark cells ``[i0, i1) × [j0, j1)`` within ``radius`` of the polygon ``(vx, vy)``.

    Cell ``(i, j)`` has its centre at ``(x0 + (i + ½)·hx, y0 + (j + ½)·hy)``.
    By centre, or with ``conservative`` by the nearest point of the cell.
    """
    r2 = radius * radius
    n = vx.shape[0]
    for i in range(i0, i1):
        cx = x0 + (i + 0.5) * hx
        for j in range(j0, j1):
            if mask[i, j]:
                continue
            cy = y0 + (j + 0.5) * hy
            d2 = polygon_dist2(vx, vy, cx, cy)
            if conservative and d2 > 0.0:
                for e in range(n):
                    f = (e + 1) % n
                    d2 = min(
                        d2,
                        square_segment_dist2(cx, cy, hx / 2, hy / 2, vx[e], vy[e], vx[f], vy[f]),
                    )
            if d2 <= r2:
                mask[i, j] = True
