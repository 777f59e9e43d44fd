"""Planar polygons as the simulator's specs give them: checks, orientation, pieces, inertia.

Obstacle footprints and polygonal base footprints are lists of ``(x, y)``
vertices [m]. This module answers the questions asked once, when a spec is
validated or a world is built: is the polygon simple, which way does it wind,
is it convex, how is it cut into convex pieces (pymunk's ``Poly`` shapes must be
convex; it would silently take the convex hull otherwise), what is its moment of
inertia. It is plain Python: nothing here runs per physics step (the per-step
distance kernels are in :mod:`cbdsl.sim.geometry`).
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "Point",
    "WALL_THICKNESS",
    "bounds_walls",
    "ccw",
    "contains_point",
    "convex_pieces",
    "is_convex",
    "is_simple",
    "polygon_moment",
    "signed_area",
]

Point = tuple[float, float]

#: Thickness of the boxes that wall the world in [m]: far more than any step's motion.
WALL_THICKNESS = 1.0

#: Relative tolerance for collinearity (ear clipping, convexity) [m²] per unit area.
_EPS = 1e-12


def signed_area(poly: Sequence[Point]) -> float:
    """The shoelace area [m²]: positive when the vertices run counter-clockwise."""
    n = len(poly)
    total = 0.0
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        total += x0 * y1 - x1 * y0
    return 0.5 * total


def ccw(poly: Sequence[Point]) -> tuple[Point, ...]:
    """The same polygon with its vertices counter-clockwise."""
    pts = tuple((float(x), float(y)) for x, y in poly)
    return pts if signed_area(pts) >= 0 else pts[::-1]


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _on_segment(p: Point, a: Point, b: Point) -> bool:
    return min(a[0], b[0]) <= p[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= p[1] <= max(a[1], b[1])


def _segments_touch(a: Point, b: Point, c: Point, d: Point) -> bool:
    d1, d2 = _cross(c, d, a), _cross(c, d, b)
    d3, d4 = _cross(a, b, c), _cross(a, b, d)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and _on_segment(a, c, d))
        or (d2 == 0 and _on_segment(b, c, d))
        or (d3 == 0 and _on_segment(c, a, b))
        or (d4 == 0 and _on_segment(d, a, b))
    )


def is_simple(poly: Sequence[Point]) -> bool:
    """Whether the closed polygon has ≥ 3 distinct vertices, a non-zero area and no edge crossing.

    Edges that share a vertex may touch there; any other contact (including a
    repeated vertex) makes the polygon non-simple.
    """
    n = len(poly)
    if n < 3 or len(set(poly)) != n or abs(signed_area(poly)) <= _EPS:
        return False
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or j == (i + 1) % n:
                continue  # adjacent edges share a vertex
            if _segments_touch(a, b, poly[j], poly[(j + 1) % n]):
                return False
    return True


def is_convex(poly: Sequence[Point]) -> bool:
    """Whether the (simple) polygon is convex; collinear vertices are allowed."""
    n = len(poly)
    sign = 0.0
    for i in range(n):
        c = _cross(poly[i], poly[(i + 1) % n], poly[(i + 2) % n])
        if abs(c) <= _EPS:
            continue
        if sign == 0.0:
            sign = c
        elif (c > 0) != (sign > 0):
            return False
    return True


def contains_point(poly: Sequence[Point], x: float, y: float) -> bool:
    """Whether ``(x, y)`` lies inside the polygon or on its boundary (crossing rule)."""
    n = len(poly)
    inside = False
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        if _cross(a, b, (x, y)) == 0 and _on_segment((x, y), a, b):
            return True
        if (a[1] > y) != (b[1] > y):
            xc = a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x < xc:
                inside = not inside
    return inside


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
            if _cross(a, b, c) <= _EPS:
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
    return _cross(a, b, p) >= 0 and _cross(b, c, p) >= 0 and _cross(c, a, p) >= 0


def polygon_moment(mass: float, poly: Sequence[Point]) -> float:
    """Moment of inertia [kg·m²] of a uniform lamina about the origin of its vertices' frame."""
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


def bounds_walls(bounds: Sequence[float]) -> list[tuple[Point, ...]]:
    """Four boxes :data:`WALL_THICKNESS` thick just outside ``bounds`` (x0, y0, x1, y1) [m]."""
    x0, y0, x1, y1 = (float(v) for v in bounds)
    t = WALL_THICKNESS

    def box(a: float, b: float, c: float, d: float) -> tuple[Point, ...]:
        return ((a, b), (c, b), (c, d), (a, d))

    return [
        box(x0 - t, y0 - t, x0, y1 + t),
        box(x1, y0 - t, x1 + t, y1 + t),
        box(x0, y0 - t, x1, y0),
        box(x0, y1, x1, y1 + t),
    ]
