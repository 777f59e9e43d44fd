"""Numba kernels of the arm's lookup tables: cell centres, reach per cell, link sweeps, goals.

:mod:`cbdsl.cspace.arm` builds and uses the tables; the kernels here do the
per-cell work over all 1,048,576 cells of the thesis grid. Cells are numbered in
C order of the grid's shape (the last joint varies fastest), as
``np.ravel_multi_index`` numbers them.

* :func:`cell_centres`: joint configurations at the centres of a run of cells,
  with :class:`~cbdsl.fields.grid.GridSpec`'s formula ``lower + (i + ½)·h``.
* :func:`store_table`: a batch of link points stored point-major as float32,
  widening the box that holds them all (the voxel map is fitted to it), and
  :func:`voxel_indices`: each configuration's end-effector voxel (flat index
  into the voxel grid, −1 outside it).
* :func:`cell_reach`: ``r_cell``, how far the end effector can move within half
  a cell, from the end effector at neighbouring cell centres (see
  :mod:`cbdsl.cspace.arm` for why that bound is exact).
* :func:`block_distances`, :func:`link_hits` and :func:`link_hits_parallel`:
  which cells have a link that passes an occupied voxel. Every link segment is
  clipped to the voxel cube and traversed exactly, voxel by voxel
  (Amanatides–Woo 3-D DDA, :func:`_segment_hits`), but only where an occupied
  voxel is near: a coarse chessboard distance field over blocks of 2³ voxels
  drops groups of cells whose link cannot reach any occupied block (a group
  shares one end of the link) and, by bisection, pieces of a segment that
  cannot.
* :func:`ee_distances` and :func:`ee_within`: distance from each cell's end
  effector to a target, and whether it is within ``tolerance + r_cell``.
* :func:`csr_by_voxel`: the thesis's table (voxel → cells) as CSR.

``cache=True`` throughout, ``nogil`` where the kernel runs per base pose. Only
the build's :func:`cell_reach`, :func:`voxel_indices` and :func:`link_hits_parallel` (for calls that
test more than :data:`~cbdsl.cspace.arm.PARALLEL_MIN` links) are ``parallel``:
on a shared two-core machine waking the second thread can cost more than most
of these calls take on one core. No
``fastmath``: the traversal's comparisons must be exact for its no-miss
guarantee.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

__all__ = [
    "BLOCK",
    "CHUNK_CELLS",
    "block_distances",
    "cell_centres",
    "cell_reach",
    "csr_by_voxel",
    "ee_distances",
    "ee_within",
    "link_hits",
    "link_hits_parallel",
    "store_table",
    "voxel_indices",
]

#: Groups of cells per unit of parallel work.
CHUNK_CELLS = 256


@njit(cache=True, nogil=True)
def cell_centres(start, lower, spacing, cells, out):  # pragma: no cover - numba
    """Write the centres of cells ``start, start + 1, …`` (flat, C order) into ``out`` (n, d)."""
    n_cfg, nd = out.shape
    for s in range(n_cfg):
        rem = start + s
        for d in range(nd - 1, -1, -1):
            i = rem % cells[d]
            rem //= cells[d]
            out[s, d] = lower[d] + (i + 0.5) * spacing[d]


@njit(cache=True, nogil=True)
def store_table(points, start, table, lo, hi):  # pragma: no cover - numba
    """Store a batch of link points point-major as float32, widening the box ``[lo, hi]``.

    ``points`` (n, n_points, 3) float64 for cells ``start … start + n − 1`` go to
    ``table[:, start:start + n]`` (n_points, N, 3); ``lo`` and ``hi`` (3,) grow to
    hold every stored (rounded) point.
    """
    n, n_points = points.shape[0], points.shape[1]
    for s in range(n):
        for m in range(n_points):
            for a in range(3):
                v = np.float32(points[s, m, a])
                table[m, start + s, a] = v
                if v < lo[a]:
                    lo[a] = v
                if v > hi[a]:
                    hi[a] = v


@njit(cache=True, parallel=True)
def voxel_indices(points, origin, size, cells, out):  # pragma: no cover - numba
    """The flat voxel index of each point (n, 3) [m], −1 outside the grid, into ``out``.

    As :meth:`~cbdsl.cspace.voxels.VoxelGrid.voxel_of` computes it (lower corner
    ``origin``, voxels of ``size`` [m], ``cells`` per axis).
    """
    for s in prange(points.shape[0]):
        flat = 0
        inside = True
        for a in range(3):
            i = math.floor((np.float64(points[s, a]) - origin[a]) / size)
            if i < 0 or i >= cells[a]:
                inside = False
            flat = flat * cells[a] + i
        out[s] = flat if inside else -1


@njit(cache=True, parallel=True)
def cell_reach(ee, cells, factor, out):  # pragma: no cover - numba
    """``r_cell`` [m] of every cell: Σ_k factor[k]·|EE(c ± e_k) − EE(c)|.

    ``ee`` (n, 3) is the end effector at each cell centre. The neighbour along
    axis k is the next cell, or the previous one at the grid's last cell.
    ``factor[k]`` turns the chord between neighbouring centres into the
    half-cell bound (``h/(4 sin(h/2))`` revolute, ``½`` prismatic).
    """
    n = ee.shape[0]
    nd = cells.shape[0]
    strides = np.empty(nd, np.int64)
    acc = 1
    for d in range(nd - 1, -1, -1):
        strides[d] = acc
        acc *= cells[d]
    for c in prange(n):
        r = 0.0
        for k in range(nd):
            ik = (c // strides[k]) % cells[k]
            nb = c + strides[k] if ik + 1 < cells[k] else c - strides[k]
            dx = np.float64(ee[nb, 0]) - np.float64(ee[c, 0])
            dy = np.float64(ee[nb, 1]) - np.float64(ee[c, 1])
            dz = np.float64(ee[nb, 2]) - np.float64(ee[c, 2])
            r += factor[k] * math.sqrt(dx * dx + dy * dy + dz * dz)
        out[c] = r


#: Edge of the coarse blocks of :func:`block_distances` [voxels].
BLOCK = 2

#: "Far": the block distance of a mask without occupied voxels.
_FAR_BLOCKS = 30000


@njit(cache=True, nogil=True)
def block_distances(mask, out):  # pragma: no cover - numba
    """Chessboard distance, in blocks of :data:`BLOCK`³ voxels, to the nearest occupied block.

    ``out[b]`` is 0 for a block holding an occupied voxel of ``mask``, else the
    least ``max(|Δi|, |Δj|, |Δk|)`` to such a block (int16, shape
    ``ceil(mask.shape / BLOCK)``). Two raster passes of the 26-neighbour
    chamfer, which is exact for the chessboard metric. Any point of block b and
    any point of an occupied voxel are at least ``(out[b] − 1)·BLOCK`` voxels
    apart along some axis.
    """
    n0, n1, n2 = mask.shape
    m0, m1, m2 = out.shape
    if m0 * BLOCK < n0 or m1 * BLOCK < n1 or m2 * BLOCK < n2:
        raise ValueError("block_distances: out is too small for the mask")
    out[:] = _FAR_BLOCKS
    for i in range(n0):
        for j in range(n1):
            for k in range(n2):
                if mask[i, j, k]:
                    out[i // BLOCK, j // BLOCK, k // BLOCK] = 0
    for i in range(m0):
        for j in range(m1):
            for k in range(m2):
                best = out[i, j, k]
                for di in range(-1, 1):
                    for dj in range(-1, 2):
                        for dk in range(-1, 2):
                            if di == 0 and (dj > 0 or (dj == 0 and dk >= 0)):
                                continue
                            a, b, c = i + di, j + dj, k + dk
                            if a >= 0 and 0 <= b < m1 and 0 <= c < m2:
                                best = min(best, out[a, b, c] + 1)
                out[i, j, k] = best
    for i in range(m0 - 1, -1, -1):
        for j in range(m1 - 1, -1, -1):
            for k in range(m2 - 1, -1, -1):
                best = out[i, j, k]
                for di in range(0, 2):
                    for dj in range(-1, 2):
                        for dk in range(-1, 2):
                            if di == 0 and (dj < 0 or (dj == 0 and dk <= 0)):
                                continue
                            a, b, c = i + di, j + dj, k + dk
                            if a < m0 and 0 <= b < m1 and 0 <= c < m2:
                                best = min(best, out[a, b, c] + 1)
                out[i, j, k] = best


@njit(cache=True, nogil=True, inline="always")
def _clip_axis(p, d, n, t0, t1):  # pragma: no cover - numba
    """Liang–Barsky: narrow ``[t0, t1]`` to where ``p + t·d`` lies in ``[0, n]``."""
    if d == 0.0:
        if p < 0.0 or p > n:
            return 1.0, 0.0
        return t0, t1
    ta = (0.0 - p) / d
    tb = (n - p) / d
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@njit(cache=True, nogil=True, inline="always")
def _floor_clamped(u, n):  # pragma: no cover - numba
    i = math.floor(u)
    if i < 0:
        return 0
    if i >= n:
        return n - 1
    return i


@njit(cache=True, nogil=True, inline="always")
def _axis_start(u, d, i, step):  # pragma: no cover - numba
    """Parameter of the first voxel boundary crossed along one axis, and the step per voxel."""
    if step > 0:
        return (i + 1 - u) / d, 1.0 / d
    if step < 0:
        return (u - i) / (-d), 1.0 / (-d)
    return np.inf, np.inf


@njit(cache=True, nogil=True)
def _segment_hits(mask, ax, ay, az, bx, by, bz):  # pragma: no cover - numba
    """Whether the segment a–b (voxel units, inside the grid) passes an occupied voxel.

    3-D DDA: from a's voxel, step into the neighbour whose face the segment
    crosses first, until b's voxel. The number of steps per axis is fixed in
    advance, so rounding can reorder two nearly simultaneous crossings (visiting
    a voxel the segment misses by ~1e-16 voxels instead of its neighbour) but
    never lose the end voxel or leave the grid.
    """
    n0, n1, n2 = mask.shape
    ix, iy, iz = _floor_clamped(ax, n0), _floor_clamped(ay, n1), _floor_clamped(az, n2)
    ex, ey, ez = _floor_clamped(bx, n0), _floor_clamped(by, n1), _floor_clamped(bz, n2)
    if mask[ix, iy, iz] or mask[ex, ey, ez]:
        return True
    sx = 1 if ex > ix else (-1 if ex < ix else 0)
    sy = 1 if ey > iy else (-1 if ey < iy else 0)
    sz = 1 if ez > iz else (-1 if ez < iz else 0)
    nx, ny, nz = abs(ex - ix), abs(ey - iy), abs(ez - iz)
    tx, dtx = _axis_start(ax, bx - ax, ix, sx)
    ty, dty = _axis_start(ay, by - ay, iy, sy)
    tz, dtz = _axis_start(az, bz - az, iz, sz)
    while nx + ny + nz > 1:
        if nx > 0 and (ny == 0 or tx <= ty) and (nz == 0 or tx <= tz):
            ix += sx
            nx -= 1
            tx += dtx
        elif ny > 0 and (nz == 0 or ty <= tz):
            iy += sy
            ny -= 1
            ty += dty
        else:
            iz += sz
            nz -= 1
            tz += dtz
        if mask[ix, iy, iz]:
            return True
    return False


#: Sub-segments spanning at most this many voxels along every axis are traversed
#: by DDA; longer ones near an obstacle are halved first.
_LEAF_VOXELS = 4.0

#: Depth of the bisection stack (a segment of 2**20 voxels would still fit).
_STACK = 24


@njit(cache=True, nogil=True)
def _segment_hits_culled(mask, D, ax, ay, az, dx, dy, dz, t_lo, t_hi):  # pragma: no cover
    """Whether the segment ``a + t·d``, t in [0, 1] (voxel units, inside the grid), passes
    an occupied voxel; pieces far from every occupied voxel are culled with ``D``.

    ``D`` is :func:`block_distances` of ``mask``. A piece lies within (Chebyshev)
    ``e`` = half its largest extent of its midpoint; when the midpoint's block is
    farther than that from every occupied block, the piece is dropped. Otherwise
    a short piece is traversed by DDA and a long one halved. The pieces' end
    points are computed once and shared, so the pieces cover the segment
    exactly. ``t_lo``, ``t_hi``: scratch for the stack of pieces.
    """
    m0, m1, m2 = D.shape
    t_lo[0], t_hi[0] = 0.0, 1.0
    top = 1
    while top > 0:
        top -= 1
        t0, t1 = t_lo[top], t_hi[top]
        x0, y0, z0 = ax + t0 * dx, ay + t0 * dy, az + t0 * dz
        x1, y1, z1 = ax + t1 * dx, ay + t1 * dy, az + t1 * dz
        e = 0.5 * max(abs(x1 - x0), abs(y1 - y0), abs(z1 - z0))
        bi = min(max(int(0.5 * (x0 + x1)) // BLOCK, 0), m0 - 1)
        bj = min(max(int(0.5 * (y0 + y1)) // BLOCK, 0), m1 - 1)
        bk = min(max(int(0.5 * (z0 + z1)) // BLOCK, 0), m2 - 1)
        if (D[bi, bj, bk] - 1) * BLOCK > e:
            continue
        if 2.0 * e > _LEAF_VOXELS and top + 2 <= _STACK:
            tm = 0.5 * (t0 + t1)
            t_lo[top], t_hi[top] = tm, t1
            t_lo[top + 1], t_hi[top + 1] = t0, tm
            top += 2
        elif _segment_hits(mask, x0, y0, z0, x1, y1, z1):
            return True
    return False


@njit(cache=True, nogil=True)
def _test_groups(
    points,
    pa,
    pb,
    anchor,
    reach,
    mask,
    D,
    origin,
    size,
    cell_stride,
    children,
    g_start,
    g_stop,
    skip,
    out,
    t_lo,
    t_hi,
):  # pragma: no cover - numba
    """:func:`link_hits` for the groups ``g_start … g_stop − 1`` (one thread's share)."""
    n0, n1, n2 = mask.shape
    m0, m1, m2 = D.shape
    inv = 1.0 / size
    for g in range(g_start, g_stop):
        if children > 1:
            # every child's link lies within `reach` of the group's anchor point
            c = g * children * cell_stride
            bi = min(max(int((points[anchor, c, 0] - origin[0]) * inv) // BLOCK, 0), m0 - 1)
            bj = min(max(int((points[anchor, c, 1] - origin[1]) * inv) // BLOCK, 0), m1 - 1)
            bk = min(max(int((points[anchor, c, 2] - origin[2]) * inv) // BLOCK, 0), m2 - 1)
            if (D[bi, bj, bk] - 1) * BLOCK > reach:
                continue
        for i in range(g * children, (g + 1) * children):
            if skip[i]:
                continue
            c = i * cell_stride
            ax = (np.float64(points[pa, c, 0]) - origin[0]) * inv
            ay = (np.float64(points[pa, c, 1]) - origin[1]) * inv
            az = (np.float64(points[pa, c, 2]) - origin[2]) * inv
            dx = (np.float64(points[pb, c, 0]) - origin[0]) * inv - ax
            dy = (np.float64(points[pb, c, 1]) - origin[1]) * inv - ay
            dz = (np.float64(points[pb, c, 2]) - origin[2]) * inv - az
            t0, t1 = _clip_axis(ax, dx, n0, 0.0, 1.0)
            t0, t1 = _clip_axis(ay, dy, n1, t0, t1)
            t0, t1 = _clip_axis(az, dz, n2, t0, t1)
            if t0 > t1:
                continue
            x0, y0, z0 = ax + t0 * dx, ay + t0 * dy, az + t0 * dz
            sx, sy, sz = (t1 - t0) * dx, (t1 - t0) * dy, (t1 - t0) * dz
            if _segment_hits_culled(mask, D, x0, y0, z0, sx, sy, sz, t_lo, t_hi):
                out[i] = True


@njit(cache=True, nogil=True)
def link_hits(
    points, pa, pb, anchor, reach, mask, D, origin, size, cell_stride, children, skip, out
):  # pragma: no cover - numba
    """``out[i]``: whether the link from point ``pa`` to ``pb`` of cell ``i·cell_stride``
    passes an occupied voxel of ``mask``.

    ``points`` (n_points, n, 3) float32 [m, manip-base frame]; ``mask`` uint8 of
    the voxel grid (lower corner ``origin``, voxels of ``size`` [m]); ``D`` its
    :func:`block_distances`. Entries with ``skip[i]`` are left alone. The link
    is clipped to the grid: parts outside it are not checked.

    Entries come in groups of ``children`` consecutive ones that share the
    position of point ``anchor`` (one of the link's ends), and every link of
    the group lies within ``reach`` voxels of it: a group whose anchor is
    farther than that from every occupied block is skipped whole.
    """
    t_lo = np.empty(_STACK)
    t_hi = np.empty(_STACK)
    n_groups = out.shape[0] // children
    _test_groups(
        points,
        pa,
        pb,
        anchor,
        reach,
        mask,
        D,
        origin,
        size,
        cell_stride,
        children,
        0,
        n_groups,
        skip,
        out,
        t_lo,
        t_hi,
    )


@njit(cache=True, parallel=True, nogil=True)
def link_hits_parallel(
    points,
    pa,
    pb,
    anchor,
    reach,
    mask,
    D,
    origin,
    size,
    cell_stride,
    children,
    stride,
    skip,
    out,
):  # pragma: no cover - numba
    """:func:`link_hits` on all cores.

    Groups are dealt in blocks of :data:`CHUNK_CELLS` in the order
    ``b = i·stride mod n_blocks`` (``stride`` coprime with the number of
    blocks), so each thread's share is spread over the whole grid and the
    cells near an obstacle are split between the threads.
    """
    n_groups = out.shape[0] // children
    n_blocks = (n_groups + CHUNK_CELLS - 1) // CHUNK_CELLS
    for ib in prange(n_blocks):
        block = (ib * stride) % n_blocks
        t_lo = np.empty(_STACK)
        t_hi = np.empty(_STACK)
        _test_groups(
            points,
            pa,
            pb,
            anchor,
            reach,
            mask,
            D,
            origin,
            size,
            cell_stride,
            children,
            block * CHUNK_CELLS,
            min(n_groups, (block + 1) * CHUNK_CELLS),
            skip,
            out,
            t_lo,
            t_hi,
        )


@njit(cache=True, nogil=True, inline="always")
def _target_dist2(ee, c, R, t, kind, a, b, lo, hi):  # pragma: no cover - numba
    """Squared distance [m²] from cell c's end effector (world frame) to the segment a–b
    (``kind`` 0) or the box ``[lo, hi]`` (``kind`` 1)."""
    px = np.float64(ee[c, 0])
    py = np.float64(ee[c, 1])
    pz = np.float64(ee[c, 2])
    wx = R[0, 0] * px + R[0, 1] * py + R[0, 2] * pz + t[0]
    wy = R[1, 0] * px + R[1, 1] * py + R[1, 2] * pz + t[1]
    wz = R[2, 0] * px + R[2, 1] * py + R[2, 2] * pz + t[2]
    if kind == 0:
        e0, e1, e2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        den = e0 * e0 + e1 * e1 + e2 * e2
        q0, q1, q2 = wx - a[0], wy - a[1], wz - a[2]
        s = 0.0
        if den > 0.0:
            s = min(max((q0 * e0 + q1 * e1 + q2 * e2) / den, 0.0), 1.0)
        d0, d1, d2 = q0 - s * e0, q1 - s * e1, q2 - s * e2
    else:
        d0 = max(lo[0] - wx, 0.0, wx - hi[0])
        d1 = max(lo[1] - wy, 0.0, wy - hi[1])
        d2 = max(lo[2] - wz, 0.0, wz - hi[2])
    return d0 * d0 + d1 * d1 + d2 * d2


@njit(cache=True, nogil=True)
def ee_distances(ee, R, t, kind, a, b, radius, lo, hi, out):  # pragma: no cover - numba
    """Distance [m] from each configuration's end effector (world frame) to a target.

    The end effector (``ee`` (n, 3), manip-base frame) is carried to the world by
    ``R``, ``t``. ``kind`` 0: the segment a–b (a point when a = b) grown by
    ``radius`` (a sphere: a = b, radius > 0), 0 inside; ``kind`` 1: the
    axis-aligned box ``[lo, hi]``, 0 inside.
    """
    for c in range(ee.shape[0]):
        d = math.sqrt(_target_dist2(ee, c, R, t, kind, a, b, lo, hi))
        out[c] = max(d - radius, 0.0)


@njit(cache=True, nogil=True)
def ee_within(ee, R, t, kind, a, b, radius, lo, hi, tol, reach, out):  # pragma: no cover
    """``out[c]``: the :func:`ee_distances` of cell c is at most ``tol + reach[c]`` [m]."""
    for c in range(ee.shape[0]):
        limit = tol + reach[c] + radius
        out[c] = _target_dist2(ee, c, R, t, kind, a, b, lo, hi) <= limit * limit


@njit(cache=True, nogil=True)
def csr_by_voxel(ee_voxel, n_voxels, indptr, cells):  # pragma: no cover - numba
    """Counting sort of cells by end-effector voxel: the thesis's Table 5.1 as CSR.

    Voxel ``v``'s cells are ``cells[indptr[v]:indptr[v + 1]]``, in increasing
    order; cells whose end effector is outside the grid (−1) are left out.
    """
    indptr[:] = 0
    for c in range(ee_voxel.shape[0]):
        v = ee_voxel[c]
        if v >= 0:
            indptr[v + 1] += 1
    for v in range(n_voxels):
        indptr[v + 1] += indptr[v]
    fill = indptr[:n_voxels].copy()
    for c in range(ee_voxel.shape[0]):
        v = ee_voxel[c]
        if v >= 0:
            cells[fill[v]] = c
            fill[v] += 1
