"""Numba kernels that mark voxels near a world-frame shape.

Each kernel walks a window of voxel columns ``[lo[0], hi[0]) × [lo[1], hi[1])``;
voxel centres lie in the world frame at ``w0 + i·a + j·b + k·c`` (the voxel
grid's origin and axes carried through ``T_world_manip``). Along one column
(fixed ``i, j``) the centre moves on a straight line in ``k``, so the voxels that
can lie within ``threshold`` of the shape's axis-aligned bounding box form one
interval of ``k``, found in closed form (:func:`_slab`). Only those are tested
exactly; the test sets ``mask[i, j, k]`` when the centre lies within
``threshold`` [m] of the shape. Callers choose the threshold (inflation plus
half a voxel diagonal for conservative obstacles, see
:mod:`cbdsl.cspace.voxels`) and the column window.

All kernels are ``cache=True`` (compiled once per machine) and ``nogil`` (a
simulator thread can voxelise while another steps physics). They are not
``parallel``: a call takes well under a millisecond, and on a shared two-core
machine waking a second thread costs more than it saves. No ``fastmath``: the
exact tests must compare exactly for the conservativeness guarantees the tests
check; the interval is widened by a voxel on each side so rounding cannot drop a
voxel from it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cbdsl.geometry.kernels import polygon_dist2

__all__ = ["mark_box", "mark_outside_box", "mark_prism", "mark_segment"]


@numba.njit(cache=True, nogil=True)
def _slab(p, c, lo, hi, k_lo, k_hi):
    """Narrow ``[k_lo, k_hi]`` to the k with ``lo <= p + k·c <= hi`` (one axis)."""
    if c == 0.0:
        if p < lo or p > hi:
            return 1.0, 0.0
        return k_lo, k_hi
    t1 = (lo - p) / c
    t2 = (hi - p) / c
    if t1 > t2:
        t1, t2 = t2, t1
    return max(k_lo, t1), min(k_hi, t2)


@numba.njit(cache=True, nogil=True)
def _column_range(w0, a, b, c, i, j, bmin, bmax, pad, k0, k1):
    """Integer ``[start, stop)`` of the k in ``[k0, k1)`` whose centre may lie in the
    box ``[bmin − pad, bmax + pad]``; also the column's base point."""
    px = w0[0] + i * a[0] + j * b[0]
    py = w0[1] + i * a[1] + j * b[1]
    pz = w0[2] + i * a[2] + j * b[2]
    k_lo, k_hi = -np.inf, np.inf
    k_lo, k_hi = _slab(px, c[0], bmin[0] - pad, bmax[0] + pad, k_lo, k_hi)
    k_lo, k_hi = _slab(py, c[1], bmin[1] - pad, bmax[1] + pad, k_lo, k_hi)
    k_lo, k_hi = _slab(pz, c[2], bmin[2] - pad, bmax[2] + pad, k_lo, k_hi)
    if k_lo > k_hi:
        return 0, 0, px, py, pz
    start = k0 if k_lo < k0 else max(k0, math.floor(k_lo) - 1)
    stop = k1 if k_hi > k1 else min(k1, math.ceil(k_hi) + 2)
    return start, stop, px, py, pz


@numba.njit(cache=True, nogil=True)
def mark_prism(mask, w0, a, b, c, lo, hi, vx, vy, z0, z1, threshold):
    """Voxels within ``threshold`` of the prism ``polygon(vx, vy) × [z0, z1]``."""
    t2 = threshold * threshold
    bmin = np.array([vx.min(), vy.min(), z0])
    bmax = np.array([vx.max(), vy.max(), z1])
    for i in range(lo[0], hi[0]):
        for j in range(lo[1], hi[1]):
            start, stop, px, py, pz = _column_range(
                w0, a, b, c, i, j, bmin, bmax, threshold, lo[2], hi[2]
            )
            for k in range(start, stop):
                if mask[i, j, k]:
                    continue
                x, y, z = px + k * c[0], py + k * c[1], pz + k * c[2]
                dz = 0.0
                if z < z0:
                    dz = z0 - z
                elif z > z1:
                    dz = z - z1
                if dz > threshold:
                    continue
                if polygon_dist2(vx, vy, x, y) + dz * dz <= t2:
                    mask[i, j, k] = True


@numba.njit(cache=True, nogil=True)
def mark_segment(mask, w0, a, b, c, lo, hi, p0, p1, threshold):
    """Voxels within ``threshold`` of the segment p0–p1 (a point when p0 = p1)."""
    t2 = threshold * threshold
    e0, e1, e2 = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    den = e0 * e0 + e1 * e1 + e2 * e2
    bmin = np.minimum(p0, p1)
    bmax = np.maximum(p0, p1)
    for i in range(lo[0], hi[0]):
        for j in range(lo[1], hi[1]):
            start, stop, px, py, pz = _column_range(
                w0, a, b, c, i, j, bmin, bmax, threshold, lo[2], hi[2]
            )
            for k in range(start, stop):
                q0 = px + k * c[0] - p0[0]
                q1 = py + k * c[1] - p0[1]
                q2 = pz + k * c[2] - p0[2]
                t = 0.0
                if den > 0.0:
                    t = min(max((q0 * e0 + q1 * e1 + q2 * e2) / den, 0.0), 1.0)
                d0, d1, d2 = q0 - t * e0, q1 - t * e1, q2 - t * e2
                if d0 * d0 + d1 * d1 + d2 * d2 <= t2:
                    mask[i, j, k] = True


@numba.njit(cache=True, nogil=True)
def mark_box(mask, w0, a, b, c, lo, hi, bmin, bmax, threshold):
    """Voxels within ``threshold`` of the axis-aligned box ``[bmin, bmax]`` (world frame)."""
    t2 = threshold * threshold
    for i in range(lo[0], hi[0]):
        for j in range(lo[1], hi[1]):
            start, stop, px, py, pz = _column_range(
                w0, a, b, c, i, j, bmin, bmax, threshold, lo[2], hi[2]
            )
            for k in range(start, stop):
                x, y, z = px + k * c[0], py + k * c[1], pz + k * c[2]
                d0 = max(bmin[0] - x, 0.0, x - bmax[0])
                d1 = max(bmin[1] - y, 0.0, y - bmax[1])
                d2 = max(bmin[2] - z, 0.0, z - bmax[2])
                if d0 * d0 + d1 * d1 + d2 * d2 <= t2:
                    mask[i, j, k] = True


@numba.njit(cache=True, nogil=True)
def _near_outside(x, y, z, bmin, bmax, threshold):
    return (
        x <= bmin[0] + threshold
        or x >= bmax[0] - threshold
        or y <= bmin[1] + threshold
        or y >= bmax[1] - threshold
        or z <= bmin[2] + threshold
        or z >= bmax[2] - threshold
    )


@numba.njit(cache=True, nogil=True)
def _test_outside(mask, i, j, k_start, k_stop, px, py, pz, c, bmin, bmax, threshold):
    for k in range(k_start, k_stop):
        if _near_outside(px + k * c[0], py + k * c[1], pz + k * c[2], bmin, bmax, threshold):
            mask[i, j, k] = True


@numba.njit(cache=True, nogil=True)
def mark_outside_box(mask, w0, a, b, c, lo, hi, bmin, bmax, threshold):
    """Voxels within ``threshold`` of the *outside* of the box ``[bmin, bmax]`` (the walls).

    Along each column, the voxels that may lie inside the box shrunk by
    ``threshold`` form an interval ``[start, stop)``, padded by a voxel or two.
    Voxels outside it are marked without a test, voxels three in from its ends
    are inside by at least a voxel's length and skipped, and only the few near
    its ends are tested exactly.
    """
    inner_min = bmin + threshold
    inner_max = bmax - threshold
    for i in range(lo[0], hi[0]):
        for j in range(lo[1], hi[1]):
            start, stop, px, py, pz = _column_range(
                w0, a, b, c, i, j, inner_min, inner_max, 0.0, lo[2], hi[2]
            )
            if start >= stop:
                mask[i, j, lo[2] : hi[2]] = True
                continue
            mask[i, j, lo[2] : start] = True
            mask[i, j, stop : hi[2]] = True
            head = min(start + 3, stop)
            tail = max(stop - 3, head)
            _test_outside(mask, i, j, start, head, px, py, pz, c, bmin, bmax, threshold)
            _test_outside(mask, i, j, tail, stop, px, py, pz, c, bmin, bmax, threshold)
