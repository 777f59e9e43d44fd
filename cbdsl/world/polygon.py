"""Planar polygon geometry for obstacle footprints (x-y plane of the world, [m]).

Obstacle footprints are simple polygons: at least three distinct vertices, a
non-zero area, and no edge crossing or touching another except its two
neighbours at their shared vertices. :func:`polygon_problem` says in words what
is wrong with a vertex list (the world-file validator reports it at the key);
:func:`normalise` drops repeated vertices (including a closing copy of the first)
and orders the rest counter-clockwise.

The queries (:func:`contains`, :func:`boundary_distance`, :func:`distance`) are
vectorised over any number of query points, so that the base C-space mapping can
evaluate a whole grid window in one call.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "AREA_EPSILON",
    "boundary_distance",
    "contains",
    "distance",
    "normalise",
    "polygon_problem",
    "segment_distance",
    "segment_meets",
    "signed_area",
]

#: Polygons with an area below this [m²] count as degenerate (zero area).
AREA_EPSILON = 1e-9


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


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> bool:
    return bool(
        min(a[0], b[0]) - 1e-12 <= p[0] <= max(a[0], b[0]) + 1e-12
        and min(a[1], b[1]) - 1e-12 <= p[1] <= max(a[1], b[1]) + 1e-12
    )


def _segments_touch(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """Whether closed segments ab and cd share at least one point."""
    eps = 1e-12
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


def polygon_problem(vertices: ArrayLike) -> str | None:
    """Why ``vertices`` is not a simple polygon, in words, or ``None`` when it is one.

    Checks, in order: at least three distinct vertices, a non-zero area, and no
    self-intersection (two non-adjacent edges sharing a point, or an edge folding
    back over its neighbour).
    """
    v = _dedupe(vertices)
    distinct = len(np.unique(np.round(v, 12), axis=0)) if len(v) else 0
    if distinct < 3:
        return f"a polygon needs at least 3 distinct vertices, this one has {distinct}"
    spread = v - v[0]
    if np.linalg.matrix_rank(spread, tol=1e-9) < 2:
        return "the polygon has zero area: its vertices are collinear"
    n = len(v)
    for i in range(n):
        a, b = v[i], v[(i + 1) % n]
        # an edge folding back over the next one: collinear and pointing back
        c = v[(i + 2) % n]
        if abs(_orient(a, b, c)) <= 1e-12 and float(np.dot(b - a, c - b)) < 0:
            return f"the polygon folds back on itself at vertex {(i + 1) % n} {_fmt(b)}"
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # edges n-1 and 0 are neighbours
            c, d = v[j], v[(j + 1) % n]
            if _segments_touch(a, b, c, d):
                return (
                    f"the polygon intersects itself: edge {_fmt(a)}–{_fmt(b)} meets "
                    f"edge {_fmt(c)}–{_fmt(d)}"
                )
    if abs(signed_area(v)) < AREA_EPSILON:
        return f"the polygon has zero area (below {AREA_EPSILON:g} m²)"
    return None


def _fmt(p: np.ndarray) -> str:
    return f"({p[0]:g}, {p[1]:g})"


def contains(vertices: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Whether each point (shape ``(..., 2)``) lies inside the polygon (crossing number).

    Points exactly on the boundary may fall either way; callers that need the
    boundary included test :func:`boundary_distance` as well.
    """
    p = np.asarray(points, dtype=float)
    x, y = p[..., 0], p[..., 1]
    inside = np.zeros(x.shape, dtype=bool)
    v = np.asarray(vertices, dtype=float)
    for (ax, ay), (bx, by) in zip(v, np.roll(v, -1, axis=0), strict=True):
        if ay == by:
            continue
        crosses = (ay > y) != (by > y)
        x_cross = ax + (y - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (x < x_cross)
    return inside


def segment_distance(points: ArrayLike, a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Euclidean distance [m] from each point (shape ``(..., d)``) to the segment ab."""
    p = np.asarray(points, dtype=float)
    a = np.asarray(a, dtype=float)
    ab = np.asarray(b, dtype=float) - a
    denom = float(np.dot(ab, ab))
    ap = p - a
    t = np.zeros(p.shape[:-1]) if denom == 0.0 else np.clip((ap @ ab) / denom, 0.0, 1.0)
    return np.linalg.norm(ap - t[..., None] * ab, axis=-1)


def boundary_distance(vertices: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Distance [m] from each point (shape ``(..., 2)``) to the polygon's boundary."""
    p = np.asarray(points, dtype=float)
    v = np.asarray(vertices, dtype=float)
    out = np.full(p.shape[:-1], np.inf)
    for a, b in zip(v, np.roll(v, -1, axis=0), strict=True):
        np.minimum(out, segment_distance(p, a, b), out=out)
    return out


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
    return any(_segments_touch(a, b, c, d) for c, d in zip(v, np.roll(v, -1, axis=0), strict=True))
