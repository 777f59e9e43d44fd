"""Numba kernels for planar geometry [m]: the per-cell and per-step forms of one idea each.

Scalar arguments, no allocation, ``cache=True`` and ``nogil``: the base C-space
marks grid cells with them (:mod:`cbdsl.cspace.cell_kernels`), the voxel maps
measure with them (:mod:`cbdsl.cspace.voxel_kernels`), and the simulator tests
capsules and footprints every physics step (:mod:`cbdsl.sim.geometry`). The NumPy
functions of :mod:`cbdsl.geometry.polygon` answer the same questions, vectorised;
the tests check one against the other.

A polygon is either two coordinate arrays ``(vx, vy)`` or the rows
``verts[start:end]`` of a packed ``(P, 2)`` array.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "cross",
    "inside",
    "point_segment",
    "point_segment_dist2",
    "polygon_dist2",
    "segments_touch",
    "square_segment_dist2",
]


@numba.njit(cache=True, nogil=True, inline="always")
def cross(ox, oy, ax, ay, bx, by):
    """The orientation ``(a − o) × (b − o)``: positive when o, a, b turn counter-clockwise."""
    return (ax - ox) * (by - oy) - (ay - oy) * (bx - ox)


@numba.njit(cache=True, nogil=True, inline="always")
def point_segment(px, py, ax, ay, bx, by):
    """Squared distance [m²] from p to segment ab, and the closest point's parameter on ab."""
    ux, uy = bx - ax, by - ay
    uu = ux * ux + uy * uy
    s = 0.0
    if uu > 0.0:
        s = min(max(((px - ax) * ux + (py - ay) * uy) / uu, 0.0), 1.0)
    dx, dy = ax + s * ux - px, ay + s * uy - py
    return dx * dx + dy * dy, s


@numba.njit(cache=True, nogil=True, inline="always")
def point_segment_dist2(px, py, ax, ay, bx, by):
    """Squared distance [m²] from p to segment ab."""
    return point_segment(px, py, ax, ay, bx, by)[0]


@numba.njit(cache=True, nogil=True)
def inside(px, py, verts, start, end):
    """Crossing-number test: whether p lies inside the polygon ``verts[start:end]``."""
    result = False
    n = end - start
    for k in range(n):
        ax, ay = verts[start + k, 0], verts[start + k, 1]
        bx, by = verts[start + (k + 1) % n, 0], verts[start + (k + 1) % n, 1]
        if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
            result = not result
    return result


@numba.njit(cache=True, nogil=True)
def segments_touch(ax, ay, bx, by, cx, cy, dx, dy):
    """Whether the closed segments ab and cd share a point."""
    d1 = cross(cx, cy, dx, dy, ax, ay)
    d2 = cross(cx, cy, dx, dy, bx, by)
    d3 = cross(ax, ay, bx, by, cx, cy)
    d4 = cross(ax, ay, bx, by, dx, dy)
    if ((d1 > 0.0 > d2) or (d1 < 0.0 < d2)) and ((d3 > 0.0 > d4) or (d3 < 0.0 < d4)):
        return True
    if d1 == 0.0 and point_segment_dist2(ax, ay, cx, cy, dx, dy) == 0.0:
        return True
    if d2 == 0.0 and point_segment_dist2(bx, by, cx, cy, dx, dy) == 0.0:
        return True
    if d3 == 0.0 and point_segment_dist2(cx, cy, ax, ay, bx, by) == 0.0:
        return True
    return d4 == 0.0 and point_segment_dist2(dx, dy, ax, ay, bx, by) == 0.0


@numba.njit(cache=True, nogil=True)
def polygon_dist2(vx, vy, px, py):
    """Squared distance [m²] from (px, py) to the filled polygon ``(vx, vy)`` (0 inside)."""
    n = vx.shape[0]
    within = False
    best = np.inf
    for e in range(n):
        ax, ay = vx[e], vy[e]
        bx, by = vx[(e + 1) % n], vy[(e + 1) % n]
        if (ay > py) != (by > py) and px < ax + (py - ay) * (bx - ax) / (by - ay):
            within = not within
        best = min(best, point_segment_dist2(px, py, ax, ay, bx, by))
    return 0.0 if within else best


@numba.njit(cache=True, nogil=True)
def square_segment_dist2(cx, cy, hx, hy, ax, ay, bx, by):
    """Squared distance [m²] between the box ``[cx ± hx] × [cy ± hy]`` and the segment ab."""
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
            best = min(best, point_segment_dist2(cx + sx, cy + sy, ax, ay, bx, by))
    return best
