"""Numba kernels for planar polygons: distances, and marking base-grid cells near one.

:func:`polygon_dist2` (squared distance from a point to a filled polygon) is
shared with the voxel kernels. :func:`mark_cells` marks the cells of a window of
the base grid that come within a radius of a polygon, by their centre or
(``conservative``) by any part of the cell; see :mod:`cbdsl.cspace.base` for why
both exist. The NumPy functions of :mod:`cbdsl.world.polygon` compute the same
quantities more slowly; the tests check one against the other.

``cache=True`` and ``nogil`` like every kernel here, not ``parallel`` (a call
takes well under a millisecond on the thesis grid).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["mark_cells", "polygon_dist2", "square_segment_dist2"]


@numba.njit(cache=True, nogil=True)
def polygon_dist2(vx, vy, px, py):
    """Squared distance from (px, py) to the filled polygon ``(vx, vy)`` (0 inside)."""
    n = vx.shape[0]
    inside = False
    best = np.inf
    for e in range(n):
        ax, ay = vx[e], vy[e]
        bx, by = vx[(e + 1) % n], vy[(e + 1) % n]
        if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
            inside = not inside
        ex, ey = bx - ax, by - ay
        qx, qy = px - ax, py - ay
        den = ex * ex + ey * ey
        t = 0.0
        if den > 0.0:
            t = min(max((qx * ex + qy * ey) / den, 0.0), 1.0)
        dx, dy = qx - t * ex, qy - t * ey
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
    return 0.0 if inside else best


@numba.njit(cache=True, nogil=True)
def _point_segment_dist2(px, py, ax, ay, bx, by):
    ex, ey = bx - ax, by - ay
    qx, qy = px - ax, py - ay
    den = ex * ex + ey * ey
    t = 0.0
    if den > 0.0:
        t = min(max((qx * ex + qy * ey) / den, 0.0), 1.0)
    dx, dy = qx - t * ex, qy - t * ey
    return dx * dx + dy * dy


@numba.njit(cache=True, nogil=True)
def square_segment_dist2(cx, cy, hx, hy, ax, ay, bx, by):
    """Squared distance between the box ``[cx ± hx] × [cy ± hy]`` and the segment ab."""
    # Liang–Barsky: does the segment pass through the box?
    t_lo, t_hi = 0.0, 1.0
    hit = True
    for p, d, lo, hi in ((ax, bx - ax, cx - hx, cx + hx), (ay, by - ay, cy - hy, cy + hy)):
        if d == 0.0:
            if p < lo or p > hi:
                hit = False
        else:
            t1, t2 = (lo - p) / d, (hi - p) / d
            if t1 > t2:
                t1, t2 = t2, t1
            t_lo, t_hi = max(t_lo, t1), min(t_hi, t2)
    if hit and t_lo <= t_hi:
        return 0.0
    # disjoint convex sets: the distance is reached at a vertex of one of them
    best = np.inf
    for px, py in ((ax, ay), (bx, by)):
        dx = max(abs(px - cx) - hx, 0.0)
        dy = max(abs(py - cy) - hy, 0.0)
        best = min(best, dx * dx + dy * dy)
    for sx in (-hx, hx):
        for sy in (-hy, hy):
            best = min(best, _point_segment_dist2(cx + sx, cy + sy, ax, ay, bx, by))
    return best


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
