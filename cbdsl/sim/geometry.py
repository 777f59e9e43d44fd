"""The per-step distance tests: arm capsules against obstacle prisms, footprints against walls.

Two questions are asked every physics step, so they are numba kernels over
packed arrays (:class:`PackedPolygons`: all vertices in one ``(P, 2)`` array,
``offsets[i]:offsets[i + 1]`` the rows of polygon ``i``):

* **Arm links vs obstacles** (:class:`PrismSet`, :func:`arm_contacts`). A link is a capsule, a
  segment ``ab`` with a radius r; an obstacle is a right prism ``P × [z_min,
  z_max]`` over a simple (possibly non-convex) polygon P. They touch iff
  ``dist(ab, prism) ≤ r``. The distance is exact: for a point p,
  ``dist(p, prism)² = dist_xy(p, P)² + dist_z(p)²`` (a product of sets in
  orthogonal subspaces), with ``dist_xy = 0`` inside P. Along the segment this
  is the minimum of (a) ``dist_z(t)²`` over the parameter intervals where the
  segment's shadow lies inside P (found from its crossings with P's edges) and
  (b) for every edge e, ``d_e(t)² + dist_z(t)²``, the squared distance to the
  vertical rectangle ``e × [z_min, z_max]``. Each term in (b) is a convex,
  piecewise quadratic function of t whose pieces break where the projection on
  e leaves ``[0, 1]`` and where z crosses ``z_min`` or ``z_max``; on each piece
  three samples fix the quadratic and its minimum exactly.

* **Base footprint vs walls** (:class:`FootprintWorld`), for the kinematic
  backend's collide-and-slide and for checking a start pose: the signed
  clearance (negative when overlapping) of a circular or convex polygonal
  footprint from each polygon (obstacle pieces and the boxes walling the
  world in), with the normal from the polygon's nearest point.

All lengths are metres, angles radians; poses are ``(x, y, θ)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numba import njit

from cbdsl.geometry.kernels import inside, point_segment, segments_touch

__all__ = [
    "FootprintWorld",
    "PackedPolygons",
    "PrismSet",
    "arm_contacts",
    "footprint_clearances",
    "pack_polygons",
    "segment_prism_distance",
]


class PackedPolygons(NamedTuple):
    """Polygons flattened for the kernels: vertices, row offsets and x-y bounding boxes."""

    vertices: np.ndarray
    """All vertices, ``(P, 2)`` [m]."""
    offsets: np.ndarray
    """``(n + 1,)`` int64; polygon ``i`` is ``vertices[offsets[i]:offsets[i + 1]]``."""
    boxes: np.ndarray
    """``(n, 4)`` (x_min, y_min, x_max, y_max) [m]."""

    @property
    def size(self) -> int:
        """How many polygons."""
        return len(self.offsets) - 1


def pack_polygons(polygons: Sequence[Sequence[tuple[float, float]]]) -> PackedPolygons:
    """Pack polygons (each a sequence of ``(x, y)`` [m]) for the kernels."""
    offsets = np.zeros(len(polygons) + 1, dtype=np.int64)
    for i, poly in enumerate(polygons):
        offsets[i + 1] = offsets[i] + len(poly)
    vertices = np.zeros((int(offsets[-1]), 2), dtype=np.float64)
    boxes = np.zeros((len(polygons), 4), dtype=np.float64)
    for i, poly in enumerate(polygons):
        pts = np.asarray(poly, dtype=np.float64).reshape(-1, 2)
        vertices[offsets[i] : offsets[i + 1]] = pts
        boxes[i] = (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())
    return PackedPolygons(vertices, offsets, boxes)


# ---------------------------------------------------------------------------- capsule vs prism


@njit(cache=True, inline="always")
def _dz(z, zmin, zmax):
    if z < zmin:
        return zmin - z
    if z > zmax:
        return z - zmax
    return 0.0


@njit(cache=True)
def _edge_rect_dist2(a, b, cx, cy, ex, ey, zmin, zmax):
    """min over t ∈ [0, 1] of d_e(t)² + dz(t)²: segment ab to the rectangle (c→e) × [zmin, zmax]."""
    ux, uy = ex - cx, ey - cy
    uu = ux * ux + uy * uy
    vx, vy, vz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    # breakpoints: projection parameter s(t) = s0 + s1 t hits 0 or 1; z(t) hits zmin or zmax
    brk = np.empty(6)
    brk[0] = 0.0
    brk[1] = 1.0
    nb = 2
    if uu > 0.0:
        s0 = ((a[0] - cx) * ux + (a[1] - cy) * uy) / uu
        s1 = (vx * ux + vy * uy) / uu
        if s1 != 0.0:
            for target in (0.0, 1.0):
                t = (target - s0) / s1
                if 0.0 < t < 1.0:
                    brk[nb] = t
                    nb += 1
    if vz != 0.0:
        for target in (zmin, zmax):
            t = (target - a[2]) / vz
            if 0.0 < t < 1.0:
                brk[nb] = t
                nb += 1
    ts = np.sort(brk[:nb])
    best = math.inf
    for k in range(nb - 1):
        lo, hi = ts[k], ts[k + 1]
        mid = 0.5 * (lo + hi)
        g = np.empty(3)
        for i, t in enumerate((lo, mid, hi)):
            d2, _ = point_segment(a[0] + t * vx, a[1] + t * vy, cx, cy, ex, ey)
            dz = _dz(a[2] + t * vz, zmin, zmax)
            g[i] = d2 + dz * dz
        best = min(best, g[0], g[2])
        h = 0.5 * (hi - lo)
        if h < 1e-12:
            continue  # the ends, already taken, are as good as the interior
        curv = (g[0] + g[2] - 2.0 * g[1]) / (2.0 * h * h)
        slope = (g[2] - g[0]) / (2.0 * h)
        if curv > 0.0:
            tv = -slope / (2.0 * curv)
            if -h < tv < h:
                best = min(best, g[1] - slope * slope / (4.0 * curv))
    return max(best, 0.0)


@njit(cache=True)
def _segment_prism_dist2(a, b, verts, start, end, zmin, zmax):
    n = end - start
    vx, vy, vz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    shadow2 = vx * vx + vy * vy
    best = math.inf
    # (a) where the shadow of ab is inside the polygon, only the height counts
    ts = np.empty(n + 2)
    ts[0] = 0.0
    nt = 1
    if shadow2 > 0.0:
        for k in range(n):
            cx, cy = verts[start + k, 0], verts[start + k, 1]
            ex, ey = verts[start + (k + 1) % n, 0], verts[start + (k + 1) % n, 1]
            ux, uy = ex - cx, ey - cy
            den = vx * uy - vy * ux
            if den == 0.0:
                continue
            t = ((cx - a[0]) * uy - (cy - a[1]) * ux) / den
            s = ((cx - a[0]) * vy - (cy - a[1]) * vx) / den
            if 0.0 < t < 1.0 and 0.0 <= s <= 1.0:
                ts[nt] = t
                nt += 1
    ts[nt] = 1.0
    nt += 1
    ts = np.sort(ts[:nt])
    for k in range(nt - 1):
        lo, hi = ts[k], ts[k + 1]
        mid = 0.5 * (lo + hi)
        if not inside(a[0] + mid * vx, a[1] + mid * vy, verts, start, end):
            continue
        z_lo, z_hi = a[2] + lo * vz, a[2] + hi * vz
        if min(z_lo, z_hi) <= zmax and max(z_lo, z_hi) >= zmin:
            return 0.0
        d = min(_dz(z_lo, zmin, zmax), _dz(z_hi, zmin, zmax))
        best = min(best, d * d)
    # (b) the vertical side walls
    for k in range(n):
        cx, cy = verts[start + k, 0], verts[start + k, 1]
        ex, ey = verts[start + (k + 1) % n, 0], verts[start + (k + 1) % n, 1]
        best = min(best, _edge_rect_dist2(a, b, cx, cy, ex, ey, zmin, zmax))
    return best


@njit(cache=True)
def _segment_prism_distance(a, b, verts, start, end, zmin, zmax):
    return math.sqrt(_segment_prism_dist2(a, b, verts, start, end, zmin, zmax))


def segment_prism_distance(
    a: np.ndarray, b: np.ndarray, polygon: np.ndarray, z_min: float, z_max: float
) -> float:
    """Exact distance [m] from segment ``ab`` (3-D points) to the prism polygon × [z_min, z_max].

    Zero when they intersect. ``polygon`` is ``(m, 2)`` [m], simple, either winding.
    """
    verts = np.ascontiguousarray(polygon, dtype=np.float64)
    return float(
        _segment_prism_distance(
            np.asarray(a, dtype=np.float64),
            np.asarray(b, dtype=np.float64),
            verts,
            0,
            len(verts),
            float(z_min),
            float(z_max),
        )
    )


@njit(cache=True)
def _arm_contacts(segments, radii, x, y, th, verts, offsets, extent, out, prev):
    """Fill ``out[link, prism]`` with contact flags; return how many differ from ``prev``."""
    c, s = math.cos(th), math.sin(th)
    changed = 0
    n_links = segments.shape[0]
    n_obs = offsets.shape[0] - 1
    a = np.empty(3)
    b = np.empty(3)
    for i in range(n_links):
        px, py, pz = segments[i, 0, 0], segments[i, 0, 1], segments[i, 0, 2]
        a[0], a[1], a[2] = x + c * px - s * py, y + s * px + c * py, pz
        px, py, pz = segments[i, 1, 0], segments[i, 1, 1], segments[i, 1, 2]
        b[0], b[1], b[2] = x + c * px - s * py, y + s * px + c * py, pz
        r = radii[i]
        for j in range(n_obs):
            hit = False
            if (
                min(a[0], b[0]) - r > extent[j, 2]
                or max(a[0], b[0]) + r < extent[j, 0]
                or min(a[1], b[1]) - r > extent[j, 3]
                or max(a[1], b[1]) + r < extent[j, 1]
                or min(a[2], b[2]) - r > extent[j, 5]
                or max(a[2], b[2]) + r < extent[j, 4]
            ):
                hit = False
            else:
                start, end = offsets[j], offsets[j + 1]
                zmin, zmax = extent[j, 4], extent[j, 5]
                hit = _segment_prism_dist2(a, b, verts, start, end, zmin, zmax) <= r * r
            out[i, j] = hit
            if hit != prev[i, j]:
                changed += 1
    return changed


@njit(cache=True)
def _nearest_box(x, y, extent):
    """Distance from (x, y) to the nearest prism's x-y bounding box (0 inside one)."""
    nearest = math.inf
    for j in range(extent.shape[0]):
        dx = max(extent[j, 0] - x, 0.0, x - extent[j, 2])
        dy = max(extent[j, 1] - y, 0.0, y - extent[j, 3])
        nearest = min(nearest, math.hypot(dx, dy))
    return nearest


@njit(cache=True)
def _clear_radius(segments, radii, x, y, extent):
    """How far the base origin can move (turning as it likes) before a capsule could meet a box."""
    reach = 0.0
    for i in range(segments.shape[0]):
        for e in range(2):
            r = math.hypot(segments[i, e, 0], segments[i, e, 1]) + radii[i]
            reach = max(reach, r)
    return _nearest_box(x, y, extent) - reach


class PrismSet:
    """Obstacle prisms packed for the arm test; :meth:`capsule_contacts` runs every step."""

    def __init__(
        self,
        polygons: Sequence[Sequence[tuple[float, float]]],
        z_min: Sequence[float],
        z_max: Sequence[float],
    ) -> None:
        self.packed = pack_polygons(polygons)
        self.z_min = np.asarray(z_min, dtype=np.float64).reshape(-1)
        self.z_max = np.asarray(z_max, dtype=np.float64).reshape(-1)
        # x-y box and height range of every prism, one row each, for the kernel
        self.extent = np.ascontiguousarray(
            np.column_stack([self.packed.boxes, self.z_min, self.z_max]).reshape(-1, 6)
        )

    @property
    def count(self) -> int:
        return self.packed.size

    def capsule_contacts(
        self,
        segments: np.ndarray,
        radii: np.ndarray,
        pose: Sequence[float],
        out: np.ndarray,
        previous: np.ndarray,
    ) -> int:
        """Fill ``out`` ``(n_links, n_prisms)`` with which capsule touches which prism.

        ``segments`` are the links in the *base* frame, ``(n_links, 2, 3)`` [m],
        moved to ``pose`` (x, y, θ) here; a capsule touches a prism when the
        segment's exact distance to it is at most the link's radius. Returns
        how many entries differ from ``previous``.
        """
        p = self.packed
        return _arm_contacts(
            segments,
            radii,
            pose[0],
            pose[1],
            pose[2],
            p.vertices,
            p.offsets,
            self.extent,
            out,
            previous,
        )

    def clear_radius(self, segments: np.ndarray, radii: np.ndarray, x: float, y: float) -> float:
        """How far [m] the base at (x, y) can move, turning freely, with its arm as it is
        (``segments`` in the base frame), before any capsule could reach a prism's x-y box.

        Negative when one might already. A conservative bound: every link point stays
        within its reach of the base origin however the base turns.
        """
        return _clear_radius(segments, radii, x, y, self.extent)

    def nearest_box(self, x: float, y: float) -> float:
        """Distance [m] from (x, y) to the nearest prism's x-y bounding box (0 inside one)."""
        return _nearest_box(x, y, self.extent)


def arm_contacts(
    segments: np.ndarray, radii: np.ndarray, pose: Sequence[float], prisms: PrismSet
) -> np.ndarray:
    """Which arm capsule touches which prism, ``(n_links, n_prisms)`` bool (:class:`PrismSet`)."""
    out = np.zeros((len(radii), prisms.count), dtype=np.bool_)
    if prisms.count:
        segs = np.ascontiguousarray(segments, dtype=np.float64)
        rad = np.asarray(radii, dtype=np.float64)
        pose_f = (float(pose[0]), float(pose[1]), float(pose[2]))
        prisms.capsule_contacts(segs, rad, pose_f, out, np.zeros_like(out))
    return out


# ---------------------------------------------------------------------------- footprints


@njit(cache=True)
def _footprint_clearances(x, y, th, radius, foot, verts, offsets, out):
    """Row i: polygon i's clearance from the footprint and the normal. Returns the least."""
    c, s = math.cos(th), math.sin(th)
    k = foot.shape[0]
    world = np.empty((k, 2))
    for v in range(k):
        world[v, 0] = x + c * foot[v, 0] - s * foot[v, 1]
        world[v, 1] = y + s * foot[v, 0] + c * foot[v, 1]
    least = math.inf
    for j in range(offsets.shape[0] - 1):
        start, end = offsets[j], offsets[j + 1]
        n = end - start
        nx, ny = 0.0, 0.0
        if k == 0:  # circle
            best2, qx, qy = math.inf, 0.0, 0.0
            for e in range(n):
                ax, ay = verts[start + e, 0], verts[start + e, 1]
                bx, by = verts[start + (e + 1) % n, 0], verts[start + (e + 1) % n, 1]
                d2, t = point_segment(x, y, ax, ay, bx, by)
                if d2 < best2:
                    best2, qx, qy = d2, ax + t * (bx - ax), ay + t * (by - ay)
            d = math.sqrt(best2)
            within = inside(x, y, verts, start, end)
            if d > 0.0:
                nx, ny = (x - qx) / d, (y - qy) / d
                if within:
                    nx, ny = -nx, -ny
            out[j, 0] = -d - radius if within else d - radius
            out[j, 1], out[j, 2] = nx, ny
            least = min(least, out[j, 0])
            continue
        # convex polygon footprint
        overlap = False
        for e in range(n):
            ax, ay = verts[start + e, 0], verts[start + e, 1]
            bx, by = verts[start + (e + 1) % n, 0], verts[start + (e + 1) % n, 1]
            for f in range(k):
                cx, cy = world[f, 0], world[f, 1]
                dx, dy = world[(f + 1) % k, 0], world[(f + 1) % k, 1]
                if segments_touch(ax, ay, bx, by, cx, cy, dx, dy):
                    overlap = True
                    break
            if overlap:
                break
        if not overlap:
            overlap = inside(world[0, 0], world[0, 1], verts, start, end) or inside(
                verts[start, 0], verts[start, 1], world, 0, k
            )
        if overlap:
            depth = 1e-12  # how deep the deepest footprint vertex is inside the polygon
            for f in range(k):
                if inside(world[f, 0], world[f, 1], verts, start, end):
                    to_edge = math.inf
                    for e in range(n):
                        ax, ay = verts[start + e, 0], verts[start + e, 1]
                        bx, by = verts[start + (e + 1) % n, 0], verts[start + (e + 1) % n, 1]
                        d2, _ = point_segment(world[f, 0], world[f, 1], ax, ay, bx, by)
                        to_edge = min(to_edge, d2)
                    depth = max(depth, math.sqrt(to_edge))
            out[j, 0], out[j, 1], out[j, 2] = -depth, 0.0, 0.0
            least = min(least, -depth)
            continue
        best2 = math.inf
        for e in range(n):
            ax, ay = verts[start + e, 0], verts[start + e, 1]
            bx, by = verts[start + (e + 1) % n, 0], verts[start + (e + 1) % n, 1]
            for f in range(k):  # footprint vertex to obstacle edge
                d2, t = point_segment(world[f, 0], world[f, 1], ax, ay, bx, by)
                if d2 < best2:
                    best2 = d2
                    nx, ny = world[f, 0] - ax - t * (bx - ax), world[f, 1] - ay - t * (by - ay)
            for f in range(k):  # obstacle vertex to footprint edge
                cx, cy = world[f, 0], world[f, 1]
                dx, dy = world[(f + 1) % k, 0], world[(f + 1) % k, 1]
                d2, t = point_segment(ax, ay, cx, cy, dx, dy)
                if d2 < best2:
                    best2 = d2
                    nx, ny = cx + t * (dx - cx) - ax, cy + t * (dy - cy) - ay
        d = math.sqrt(best2)
        if d > 0.0:
            nx, ny = nx / d, ny / d
        out[j, 0], out[j, 1], out[j, 2] = d, nx, ny
        least = min(least, d)
    return least


class FootprintWorld:
    """A base footprint among polygons: the walls around the world and the obstacles.

    A circular footprint has ``radius > 0`` and no vertices; a polygonal one
    its convex vertices in the base frame [m]. :meth:`clearances` fills
    :attr:`table`, one row per polygon: the signed clearance [m] (negative
    when overlapping) and the unit normal pointing from the polygon's nearest
    point towards the footprint. Give non-convex obstacles as convex pieces
    when the normals matter (a concave corner has two), as the kinematic
    backend does.
    """

    def __init__(
        self,
        radius: float,
        footprint: np.ndarray,
        polygons: Sequence[Sequence[tuple[float, float]]],
    ) -> None:
        self.radius = float(radius)
        self.footprint = np.ascontiguousarray(footprint, dtype=np.float64).reshape(-1, 2)
        self.packed = pack_polygons(polygons)
        self.table = np.zeros((self.packed.size, 3))

    @classmethod
    def of(cls, base: object, polygons: Sequence[Sequence[tuple[float, float]]]) -> FootprintWorld:
        """The world of a :data:`~cbdsl.sim.spec.BaseSpec`'s footprint among ``polygons``."""
        poly = getattr(base, "footprint_polygon", None)
        if poly is not None:
            return cls(0.0, np.asarray(poly, dtype=np.float64), polygons)
        return cls(float(getattr(base, "footprint_radius", 0.0)), np.zeros((0, 2)), polygons)

    def clearances(self, pose: Sequence[float]) -> float:
        """Fill :attr:`table` for the footprint at ``pose`` (x, y, θ); return the least value."""
        if not self.packed.size:
            return math.inf
        p = self.packed
        return _footprint_clearances(
            pose[0],
            pose[1],
            pose[2],
            self.radius,
            self.footprint,
            p.vertices,
            p.offsets,
            self.table,
        )


def footprint_clearances(
    pose: Sequence[float], base: object, polygons: Sequence[Sequence[tuple[float, float]]]
) -> np.ndarray:
    """Signed clearance [m] of ``base``'s footprint at ``pose`` from each polygon.

    ``base`` is a :data:`~cbdsl.sim.spec.BaseSpec`; negative means overlapping.
    """
    world = FootprintWorld.of(base, polygons)
    world.clearances((float(pose[0]), float(pose[1]), float(pose[2])))
    return world.table[:, 0].copy()
