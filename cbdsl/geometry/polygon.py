"""Planar polygons [m]: validity, orientation, containment, distances, convex pieces.

The one place each planar-polygon question is answered, for world obstacles, base
footprints, the base C-space and the simulator (its numba kernels are in
:mod:`cbdsl.geometry.kernels`). Polygons are simple: at least three distinct vertices, a
non-zero area, and no edge crossing or touching another except its two
neighbours at their shared vertices. :func:`polygon_problem` says in words what
is wrong with a vertex list (the world-file validator reports it at the key);
:func:`normalise` drops repeated vertices (including a closing copy of the first)
and orders the rest counter-clockwise.

The queries (:func:`contains`, :func:`boundary_distance`, :func:`distance`) are
vectorised over any number of query points, so that the base C-space mapping can
evaluate a whole grid window in one call. :func:`ccw`, :func:`contains_point`,
:func:`is_convex`, :func:`convex_pieces` and :func:`polygon_moment` take vertex
tuples, as the simulator's specs hold them (pymunk's ``Poly`` shapes must be convex,
and it would silently take the convex hull otherwise).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "AREA_EPSILON",
    "MAX_VERTICES",
    "Point",
    "boundary_distance",
    "ccw",
    "closest_on_segment",
    "contains",
    "contains_point",
    "convex_pieces",
    "distance",
    "is_convex",
    "normalise",
    "polygon_moment",
    "polygon_problem",
    "segment_distance",
    "segment_meets",
    "segments_touch",
    "signed_area",
]

Point = tuple[float, float]

#: Polygons with an area below this [m²] count as degenerate (zero area).
AREA_EPSILON = 1e-9
#: The most vertices a polygon may have (world obstacles, base footprints).
MAX_VERTICES = 10_000
#: Point × edge pairs evaluated per vectorised batch by the queries.
_QUERY_BATCH = 1 << 20


def _dedupe(vertices: ArrayLike) -> np.ndarray:
    """The vertices without consecutive repeats (cyclically, so a closing copy goes too)."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if len(v) == 0:
        return v
    keep = np.any(np.abs(v - np.roll(v, 1, axis=0)) > 1e-12, axis=1)
    if not keep.any():
        return v[:1]
    return v[keep]


def signed_area(vertices: ArrayLike) -> float:
    """Shoelace area [m²]: positive for counter-clockwise vertices."""
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    x, y = v[:, 0], v[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def normalise(vertices: ArrayLike) -> np.ndarray:
    """The polygon's distinct vertices in counter-clockwise order, shape ``(n, 2)``."""
    v = _dedupe(vertices)
    return v[::-1].copy() if signed_area(v) < 0 else v


def _orient(a: Sequence[float], b: Sequence[float], c: Sequence[float]) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _orient_v(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Orientations of the triangles (a, b, c), each argument shape ``(k, 2)``."""
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def _on_segment_v(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    eps = 1e-12
    return (
        (np.minimum(a[:, 0], b[:, 0]) - eps <= p[:, 0])
        & (p[:, 0] <= np.maximum(a[:, 0], b[:, 0]) + eps)
        & (np.minimum(a[:, 1], b[:, 1]) - eps <= p[:, 1])
        & (p[:, 1] <= np.maximum(a[:, 1], b[:, 1]) + eps)
    )


def _touch_v(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Whether each pair of closed segments ab and cd (shapes ``(k, 2)``) shares a point."""
    eps = 1e-12
    o1, o2 = _orient_v(a, b, c), _orient_v(a, b, d)
    o3, o4 = _orient_v(c, d, a), _orient_v(c, d, b)
    proper = (((o1 > eps) & (o2 < -eps)) | ((o1 < -eps) & (o2 > eps))) & (
        ((o3 > eps) & (o4 < -eps)) | ((o3 < -eps) & (o4 > eps))
    )
    return (
        proper
        | ((np.abs(o1) <= eps) & _on_segment_v(a, b, c))
        | ((np.abs(o2) <= eps) & _on_segment_v(a, b, d))
        | ((np.abs(o3) <= eps) & _on_segment_v(c, d, a))
        | ((np.abs(o4) <= eps) & _on_segment_v(c, d, b))
    )


def _on_segment(a: tuple, b: tuple, p: tuple) -> bool:
    return (
        min(a[0], b[0]) - 1e-12 <= p[0] <= max(a[0], b[0]) + 1e-12
        and min(a[1], b[1]) - 1e-12 <= p[1] <= max(a[1], b[1]) + 1e-12
    )


def segments_touch(a: ArrayLike, b: ArrayLike, c: ArrayLike, d: ArrayLike) -> bool:
    """Whether closed segments ab and cd share at least one point (scalar, plain floats)."""
    a, b, c, d = (tuple(map(float, p)) for p in (a, b, c, d))  # type: ignore[arg-type]
    return _touch(a, b, c, d)


def _touch(a: tuple, b: tuple, c: tuple, d: tuple) -> bool:
    eps = 1e-12
    if (
        max(a[0], b[0]) + eps < min(c[0], d[0])
        or max(c[0], d[0]) + eps < min(a[0], b[0])
        or max(a[1], b[1]) + eps < min(c[1], d[1])
        or max(c[1], d[1]) + eps < min(a[1], b[1])
    ):
        return False
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if ((o1 > eps and o2 < -eps) or (o1 < -eps and o2 > eps)) and (
        (o3 > eps and o4 < -eps) or (o3 < -eps and o4 > eps)
    ):
        return True
    return (
        (abs(o1) <= eps and _on_segment(a, b, c))
        or (abs(o2) <= eps and _on_segment(a, b, d))
        or (abs(o3) <= eps and _on_segment(c, d, a))
        or (abs(o4) <= eps and _on_segment(c, d, b))
    )


def _crossing_sweep(v: np.ndarray) -> tuple[int, int] | None:
    """Two non-adjacent edges that share a point, or ``None``: a Shamos–Hoey sweep.

    Edges enter a status list ordered by height at the sweep's x when the sweep
    reaches their left end and leave it at their right end; only edges that
    become neighbours in that order are compared, O(n log n) comparisons in all.
    Vertices are distinct (:func:`polygon_problem` checks repeats first), so an
    event point belongs to the two edges that meet there and to no other.
    """
    n = len(v)
    xs, ys = v[:, 0].tolist(), v[:, 1].tolist()
    left: list[int] = []
    right: list[int] = []
    for i in range(n):
        j = (i + 1) % n
        if (xs[i], ys[i]) <= (xs[j], ys[j]):
            left.append(i)
            right.append(j)
        else:
            left.append(j)
            right.append(i)
    slope = []
    for i in range(n):
        dx = xs[right[i]] - xs[left[i]]
        dy = ys[right[i]] - ys[left[i]]
        slope.append(dy / dx if dx > 0 else math.inf)

    def y_at(e: int, x: float, y: float) -> float:
        a, b = left[e], right[e]
        dx = xs[b] - xs[a]
        if dx <= 0:
            return min(max(y, ys[a]), ys[b])
        return ys[a] + (x - xs[a]) * (ys[b] - ys[a]) / dx

    def adjacent(e: int, f: int) -> bool:
        d = abs(e - f)
        return d == 1 or d == n - 1

    pts = list(zip(xs, ys, strict=True))

    def touch(e: int, f: int) -> bool:
        return _touch(pts[e], pts[(e + 1) % n], pts[f], pts[(f + 1) % n])

    def neighbours(active: list[int], at: int, step: int, e: int) -> list[int]:
        out: list[int] = []
        k = at
        while 0 <= k < len(active) and len(out) < 2:
            if not adjacent(active[k], e) and active[k] != e:
                out.append(active[k])
            k += step
            if abs(k - at) > 3:
                break
        return out

    events = sorted(
        [(xs[left[e]], ys[left[e]], 1, e) for e in range(n)]
        + [(xs[right[e]], ys[right[e]], 0, e) for e in range(n)]
    )
    active: list[int] = []
    for x, y, kind, e in events:
        if kind == 1:
            lo, hi = 0, len(active)
            while lo < hi:
                mid = (lo + hi) // 2
                t = active[mid]
                yt = y_at(t, x, y)
                below = yt < y - 1e-12 or (abs(yt - y) <= 1e-12 and slope[t] < slope[e])
                if below:
                    lo = mid + 1
                else:
                    hi = mid
            active.insert(lo, e)
            for f in (*neighbours(active, lo - 1, -1, e), *neighbours(active, lo + 1, 1, e)):
                if touch(e, f):
                    return (min(e, f), max(e, f))
        else:
            at = active.index(e)
            del active[at]
            below = [active[k] for k in range(max(0, at - 2), at)]
            above = [active[k] for k in range(at, min(len(active), at + 2))]
            for f in below:
                for g in above:
                    if not adjacent(f, g) and touch(f, g):
                        return (min(f, g), max(f, g))
    return None


def _repeated_vertex(v: np.ndarray) -> tuple[int, int] | None:
    """Two vertices at the same place (a polygon touching itself there), or ``None``."""
    _, first, inverse = np.unique(np.round(v, 12), axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    repeats = np.flatnonzero(first[inverse] != np.arange(len(v)))
    if not len(repeats):
        return None
    j = int(repeats[0])
    return int(first[inverse[j]]), j


def polygon_problem(vertices: ArrayLike) -> str | None:
    """Why ``vertices`` is not a simple polygon, in words, or ``None`` when it is one.

    Checks, in order: at most :data:`MAX_VERTICES` vertices, at least three
    distinct ones, a non-zero area, no edge folding back over its neighbour, and
    no self-intersection (a repeated vertex, or two non-adjacent edges sharing a
    point). The last test is a sweep (:func:`_crossing_sweep`), O(n log n).
    """
    raw = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if len(raw) > MAX_VERTICES:
        return (
            f"a polygon has at most {MAX_VERTICES:,} vertices (the limit for world files), "
            f"this one has {len(raw):,}"
        )
    v = _dedupe(raw)
    distinct = len(np.unique(np.round(v, 12), axis=0)) if len(v) else 0
    if distinct < 3:
        return f"a polygon needs at least 3 distinct vertices, this one has {distinct}"
    spread = v - v[0]
    if np.linalg.matrix_rank(spread, tol=1e-9) < 2:
        return "the polygon has zero area: its vertices are collinear"
    n = len(v)
    a, b, c = v, np.roll(v, -1, axis=0), np.roll(v, -2, axis=0)
    folds = (np.abs(_orient_v(a, b, c)) <= 1e-12) & (np.einsum("ij,ij->i", b - a, c - b) < 0)
    if folds.any():
        i = int(np.flatnonzero(folds)[0])
        return f"the polygon folds back on itself at vertex {(i + 1) % n} {_fmt(b[i])}"
    repeat = _repeated_vertex(v)
    if repeat is not None:
        i, j = repeat
        return f"the polygon intersects itself: vertices {i} and {j} are both at {_fmt(v[i])}"
    crossing = _crossing_sweep(v)
    if crossing is not None:
        i, j = crossing
        return (
            f"the polygon intersects itself: edge {_fmt(a[i])}–{_fmt(b[i])} meets "
            f"edge {_fmt(a[j])}–{_fmt(b[j])}"
        )
    if abs(signed_area(v)) < AREA_EPSILON:
        return f"the polygon has zero area (below {AREA_EPSILON:g} m²)"
    return None


def _fmt(p: np.ndarray) -> str:
    return f"({p[0]:g}, {p[1]:g})"


def contains(vertices: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Whether each point (shape ``(..., 2)``) lies inside the polygon (crossing number).

    Points exactly on the boundary may fall either way; callers that need the
    boundary included test :func:`boundary_distance` as well. Vectorised over
    points and edges together, in batches.
    """
    p = np.asarray(points, dtype=float)
    shape = p.shape[:-1]
    flat = p.reshape(-1, 2)
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    a, b = v, np.roll(v, -1, axis=0)
    sloped = a[:, 1] != b[:, 1]
    a, b = a[sloped], b[sloped]
    inside = np.zeros(len(flat), dtype=bool)
    if len(a) == 0:
        return inside.reshape(shape)
    step = max(1, _QUERY_BATCH // len(a))
    for s in range(0, len(flat), step):
        x, y = flat[s : s + step, 0:1], flat[s : s + step, 1:2]
        crosses = (a[:, 1] > y) != (b[:, 1] > y)
        x_cross = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        inside[s : s + step] = (np.count_nonzero(crosses & (x < x_cross), axis=1) % 2) == 1
    return inside.reshape(shape)


def closest_on_segment(points: ArrayLike, a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """The point of segment ab closest to each point (shape ``(..., d)``, any dimension d)."""
    p = np.asarray(points, dtype=float)
    a = np.asarray(a, dtype=float)
    ab = np.asarray(b, dtype=float) - a
    denom = float(ab @ ab)
    if denom == 0.0:
        return np.broadcast_to(a, p.shape).copy()
    t = np.clip(((p - a) @ ab) / denom, 0.0, 1.0)
    return a + t[..., None] * ab


def segment_distance(points: ArrayLike, a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Euclidean distance [m] from each point (shape ``(..., d)``) to the segment ab."""
    p = np.asarray(points, dtype=float)
    return np.linalg.norm(p - closest_on_segment(p, a, b), axis=-1)


def boundary_distance(vertices: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Distance [m] from each point (shape ``(..., 2)``) to the polygon's boundary."""
    p = np.asarray(points, dtype=float)
    shape = p.shape[:-1]
    flat = p.reshape(-1, 2)
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    a = v
    ab = np.roll(v, -1, axis=0) - v
    denom = np.einsum("ij,ij->i", ab, ab)
    denom = np.where(denom == 0.0, 1.0, denom)
    out = np.empty(len(flat))
    step = max(1, _QUERY_BATCH // max(1, len(a)))
    for s in range(0, len(flat), step):
        ap = flat[s : s + step, None, :] - a[None, :, :]
        t = np.clip(np.einsum("pej,ej->pe", ap, ab) / denom, 0.0, 1.0)
        d = ap - t[..., None] * ab[None, :, :]
        out[s : s + step] = np.sqrt(np.einsum("pej,pej->pe", d, d).min(axis=1))
    return out.reshape(shape)


def distance(vertices: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Distance [m] from each point to the polygon as a filled region (0 inside)."""
    p = np.asarray(points, dtype=float)
    return np.where(contains(vertices, p), 0.0, boundary_distance(vertices, p))


def segment_meets(vertices: np.ndarray, a: ArrayLike, b: ArrayLike) -> bool:
    """Whether the 2-D segment ab meets the filled polygon (crosses, touches or lies inside)."""
    v = np.asarray(vertices, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if bool(contains(v, np.stack([a, b])).any()):
        return True
    k = len(v)
    return bool(_touch_v(np.tile(a, (k, 1)), np.tile(b, (k, 1)), v, np.roll(v, -1, axis=0)).any())


# ------------------------------------------------------------- vertex tuples (the simulator's)

#: Tolerance for collinearity (ear clipping, convexity) [m²].
_COLLINEAR = 1e-12


def ccw(poly: Sequence[Point]) -> tuple[Point, ...]:
    """The same polygon as float tuples, its vertices counter-clockwise."""
    pts = tuple((float(x), float(y)) for x, y in poly)
    return pts if signed_area(pts) >= 0 else pts[::-1]


def contains_point(poly: Sequence[Point], x: float, y: float) -> bool:
    """Whether ``(x, y)`` lies inside the polygon or on its boundary."""
    p = (float(x), float(y))
    n = len(poly)
    for i in range(n):
        a, b = tuple(map(float, poly[i])), tuple(map(float, poly[(i + 1) % n]))
        if abs(_orient(a, b, p)) <= 1e-12 and _on_segment(a, b, p):
            return True
    return bool(contains(np.asarray(poly, dtype=float), np.array([p]))[0])


def is_convex(poly: Sequence[Point]) -> bool:
    """Whether the (simple) polygon is convex; collinear vertices are allowed."""
    n = len(poly)
    sign = 0.0
    for i in range(n):
        c = _orient(poly[i], poly[(i + 1) % n], poly[(i + 2) % n])
        if abs(c) <= _COLLINEAR:
            continue
        if sign == 0.0:
            sign = c
        elif (c > 0) != (sign > 0):
            return False
    return True


def convex_pieces(poly: Sequence[Point]) -> list[tuple[Point, ...]]:
    """The polygon itself when convex, else its triangles by ear clipping (CCW each).

    Deterministic: the ears are clipped in vertex order, so a world builds the
    same pymunk shapes every run.
    """
    pts = list(ccw(poly))
    if is_convex(pts):
        return [tuple(pts)]
    triangles: list[tuple[Point, ...]] = []
    while len(pts) > 3:
        for i in range(len(pts)):
            a, b, c = pts[i - 1], pts[i], pts[(i + 1) % len(pts)]
            if _orient(a, b, c) <= _COLLINEAR:
                continue  # reflex or collinear: not an ear
            others = [p for p in pts if p not in (a, b, c)]
            if any(_in_triangle(p, a, b, c) for p in others):
                continue
            triangles.append((a, b, c))
            del pts[i]
            break
        else:  # numerically degenerate remainder: keep it whole rather than loop
            break
    triangles.append(tuple(pts))
    return triangles


def _in_triangle(p: Point, a: Point, b: Point, c: Point) -> bool:
    return _orient(a, b, p) >= 0 and _orient(b, c, p) >= 0 and _orient(c, a, p) >= 0


def polygon_moment(mass: float, poly: Sequence[Point]) -> float:
    """Moment of inertia [kg·m²] of a uniform lamina of ``mass`` [kg] about the origin of
    its vertices' frame."""
    pts = ccw(poly)
    n = len(pts)
    num = 0.0
    den = 0.0
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        c = x0 * y1 - x1 * y0
        num += c * (x0 * x0 + x0 * x1 + x1 * x1 + y0 * y0 + y0 * y1 + y1 * y1)
        den += c
    return mass * num / (6.0 * den)
