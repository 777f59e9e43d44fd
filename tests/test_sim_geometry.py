"""The simulator's geometry: exact capsule-vs-prism distances, footprint clearances, polygons."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.geometry.polygon import (
    ccw,
    contains_point,
    convex_pieces,
    is_convex,
    polygon_moment,
    polygon_problem,
    signed_area,
)
from cbdsl.sim.geometry import FootprintWorld, PrismSet, arm_contacts, segment_prism_distance
from cbdsl.sim.spec import bounds_walls

L_SHAPE = ((0.0, 0.0), (1.0, 0.0), (1.0, 0.2), (0.2, 0.2), (0.2, 1.0), (0.0, 1.0))
SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))


def brute_point_prism(points: np.ndarray, poly: np.ndarray, z_min: float, z_max: float):
    """Distance of each 3-D point to the prism, by the definition (vectorised)."""
    px, py, pz = points[:, 0:1], points[:, 1:2], points[:, 2]
    a, b = poly, np.roll(poly, -1, axis=0)
    u = b - a
    s = ((px - a[:, 0]) * u[:, 0] + (py - a[:, 1]) * u[:, 1]) / (u**2).sum(axis=1)
    s = np.clip(s, 0.0, 1.0)
    d2 = (a[:, 0] + s * u[:, 0] - px) ** 2 + (a[:, 1] + s * u[:, 1] - py) ** 2
    dxy2 = d2.min(axis=1)
    crosses = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = a[:, 0] + (py - a[:, 1]) * u[:, 0] / u[:, 1]
    inside = (crosses & (px < xc)).sum(axis=1) % 2 == 1
    dxy2 = np.where(inside, 0.0, dxy2)
    dz = np.maximum(np.maximum(z_min - pz, pz - z_max), 0.0)
    return np.sqrt(dxy2 + dz**2)


def star(n: int, r_out: float, r_in: float, cx: float, cy: float, turn: float):
    """A simple, non-convex star polygon."""
    pts = []
    for k in range(2 * n):
        r = r_out if k % 2 == 0 else r_in
        a = turn + math.pi * k / n
        pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return tuple(pts)


polygons = st.one_of(
    st.builds(
        star,
        st.integers(3, 6),
        st.floats(0.3, 1.0),
        st.floats(0.1, 0.29),
        st.floats(-0.5, 0.5),
        st.floats(-0.5, 0.5),
        st.floats(0, math.pi),
    ),
    st.builds(
        lambda n, r, turn: tuple(
            (r * math.cos(turn + 2 * math.pi * k / n), r * math.sin(turn + 2 * math.pi * k / n))
            for k in range(n)
        ),
        st.integers(3, 9),
        st.floats(0.2, 1.0),
        st.floats(0, math.pi),
    ),
    st.just(L_SHAPE),
)
coords = st.floats(-1.5, 1.5)
heights = st.floats(-0.5, 1.5)


@settings(max_examples=300)
@given(
    poly=polygons,
    a=st.tuples(coords, coords, heights),
    b=st.tuples(coords, coords, heights),
    z_min=st.floats(0.0, 0.5),
    height=st.floats(0.05, 0.8),
)
def test_segment_prism_distance_is_exact(poly, a, b, z_min, height) -> None:
    verts = np.array(poly)
    z_max = z_min + height
    exact = segment_prism_distance(np.array(a), np.array(b), verts, z_min, z_max)
    n = 4001
    t = np.linspace(0.0, 1.0, n)[:, None]
    samples = np.array(a) + t * (np.array(b) - np.array(a))
    sampled = brute_point_prism(samples, verts, z_min, z_max).min()
    length = math.dist(a, b)
    assert exact >= 0.0
    assert sampled >= exact - 1e-9  # no point of the segment is nearer than the exact distance
    assert sampled <= exact + length / (2 * (n - 1)) + 1e-9  # and one is that near


def test_segment_prism_distance_known_cases() -> None:
    box = np.array(SQUARE)
    d = segment_prism_distance
    assert d(np.array([0.5, 0.5, 2.0]), np.array([0.5, 0.5, 3.0]), box, 0.0, 1.0) == 1.0
    assert d(np.array([-1.0, 0.5, 0.5]), np.array([2.0, 0.5, 0.5]), box, 0.0, 1.0) == 0.0
    assert d(np.array([2.0, 2.0, 2.0]), np.array([3.0, 3.0, 3.0]), box, 0.0, 1.0) == pytest.approx(
        math.sqrt(3.0)
    )  # nearest to the corner (1, 1, 1)
    # parallel to a side face, 0.3 away, level with the prism
    assert d(np.array([1.3, -1.0, 0.5]), np.array([1.3, 2.0, 0.5]), box, 0.0, 1.0) == pytest.approx(
        0.3
    )
    # in the notch of the L: inside its bounding box but outside the polygon
    notch = d(np.array([0.6, 0.6, 0.5]), np.array([0.6, 0.6, 0.6]), np.array(L_SHAPE), 0.0, 1.0)
    assert notch == pytest.approx(0.4)
    # a zero-length segment is a point
    assert d(np.array([0.5, 2.0, 0.5]), np.array([0.5, 2.0, 0.5]), box, 0.0, 1.0) == 1.0


def test_arm_contacts_moves_the_links_with_the_base() -> None:
    shelf = PrismSet([SQUARE], [0.5], [0.6])
    link = np.array([[[0.0, 0.0, 0.55], [0.3, 0.0, 0.55]]])  # in the base frame
    radii = np.array([0.02])
    assert not arm_contacts(link, radii, (-0.5, 0.5, 0.0), shelf).any()  # ends 0.2 short
    assert arm_contacts(link, radii, (-0.25, 0.5, 0.0), shelf).all()  # reaches in 0.05
    assert not arm_contacts(link, radii, (-0.25, 0.5, math.pi), shelf).any()  # turned away
    assert arm_contacts(link, radii, (0.5, -0.25, math.pi / 2), shelf).all()  # from below
    # a capsule only its radius away touches; a little further does not
    assert arm_contacts(link, radii, (-0.3199, 0.5, 0.0), shelf).all()
    assert not arm_contacts(link, radii, (-0.3201, 0.5, 0.0), shelf).any()
    above = np.array([[[0.5, 0.5, 0.6199], [0.6, 0.5, 0.6199]]])
    assert arm_contacts(above, radii, (0.0, 0.0, 0.0), shelf).all()
    assert not arm_contacts(above, np.array([0.0198]), (0.0, 0.0, 0.0), shelf).any()


def test_circle_footprint_clearances() -> None:
    east_wall = bounds_walls((-5.0, -5.0, 5.0, 5.0))[1]
    world = FootprintWorld(0.26, np.zeros((0, 2)), [east_wall, SQUARE, L_SHAPE])
    least = world.clearances((2.0, 0.5, 0.0))
    np.testing.assert_allclose(world.table[0], (3.0 - 0.26, -1.0, 0.0))
    np.testing.assert_allclose(world.table[1], (1.0 - 0.26, 1.0, 0.0))  # square, normal +x
    assert least == pytest.approx(0.74)
    world.clearances((0.5, 0.5, 0.0))  # centre inside both
    assert world.table[1, 0] == pytest.approx(-0.5 - 0.26)
    world.clearances((0.7, 0.6, 0.0))  # in the L's notch, nearest its foot
    assert world.table[2, 0] == pytest.approx(0.4 - 0.26)
    np.testing.assert_allclose(world.table[2, 1:], (0.0, 1.0), atol=1e-12)


def test_polygon_footprint_clearances() -> None:
    rect = np.array([(-0.3, -0.2), (0.3, -0.2), (0.3, 0.2), (-0.3, 0.2)])
    world = FootprintWorld(0.0, rect, [bounds_walls((-5.0, -5.0, 5.0, 5.0))[1], SQUARE])
    world.clearances((2.0, 0.5, 0.0))
    assert world.table[1, 0] == pytest.approx(0.7)
    np.testing.assert_allclose(world.table[1, 1:], (1.0, 0.0), atol=1e-12)
    world.clearances((2.0, 0.5, math.pi / 2))  # turned: now 0.2 of it points at the square
    assert world.table[1, 0] == pytest.approx(0.8)
    world.clearances((1.5, 1.5, 0.0))  # corner to corner: (1.2, 1.3) is nearest (1, 1)
    assert world.table[1, 0] == pytest.approx(math.hypot(0.2, 0.3))
    np.testing.assert_allclose(world.table[1, 1:], np.array([0.2, 0.3]) / math.hypot(0.2, 0.3))
    assert world.clearances((1.25, 0.5, 0.0)) == pytest.approx(-0.05)  # 5 cm in
    assert world.clearances((0.5, 0.5, 0.0)) < 0  # the footprint inside the square
    pebble = ((0.0, 0.0), (0.05, 0.0), (0.05, 0.05), (0.0, 0.05))
    assert FootprintWorld(0.0, rect, [pebble]).clearances((0, 0, 0.3)) < 0
    world.clearances((4.6, 0.0, 0.0))
    assert world.table[0, 0] == pytest.approx(0.1)  # 0.4 to the wall minus the 0.3 half-length
    np.testing.assert_allclose(world.table[0, 1:], (-1.0, 0.0), atol=1e-12)


@settings(max_examples=100)
@given(poly=polygons, x=coords, y=coords, r=st.floats(0.01, 0.5))
def test_circle_clearance_is_the_signed_distance_minus_the_radius(poly, x, y, r) -> None:
    world = FootprintWorld(r, np.zeros((0, 2)), [poly])
    world.clearances((x, y, 0.0))
    dist = brute_point_prism(np.array([[x, y, 0.5]]), np.array(poly), 0.0, 1.0)[0]
    if contains_point(poly, x, y):  # inside, or on the boundary (distance 0, to rounding)
        assert world.table[0, 0] <= -r + 1e-12
    else:
        assert world.table[0, 0] == pytest.approx(dist - r, abs=1e-12)


# ---------------------------------------------------------------------------- polygons


def test_simple_polygons() -> None:
    assert polygon_problem(SQUARE) is None and polygon_problem(L_SHAPE) is None
    assert "intersects itself" in polygon_problem(((0, 0), (1, 1), (1, 0), (0, 1)))  # bow tie
    figure_eight = ((0, 0), (2, 0), (1, 1), (2, 2), (0, 2), (1, 1))
    assert "vertices 2 and 5" in polygon_problem(figure_eight)  # touches itself at a vertex
    assert polygon_problem(((0, 0), (1, 0), (1, 0), (0, 1))) is None  # a repeat is dropped
    assert "zero area" in polygon_problem(((0, 0), (1, 0), (2, 0)))
    assert "at least 3" in polygon_problem(((0, 0), (1, 0)))


def test_orientation_and_convexity() -> None:
    cw = SQUARE[::-1]
    assert signed_area(cw) == -1.0 and signed_area(ccw(cw)) == 1.0
    assert is_convex(SQUARE) and not is_convex(L_SHAPE)
    assert contains_point(L_SHAPE, 0.1, 0.9) and not contains_point(L_SHAPE, 0.5, 0.5)
    assert contains_point(SQUARE, 1.0, 0.5)  # the boundary counts


@given(poly=polygons)
def test_convex_pieces_tile_the_polygon(poly) -> None:
    pieces = convex_pieces(poly)
    assert all(is_convex(p) and signed_area(p) > 0 for p in pieces)
    assert sum(signed_area(p) for p in pieces) == pytest.approx(abs(signed_area(poly)))
    if is_convex(ccw(poly)):
        assert len(pieces) == 1


@pytest.mark.parametrize("poly", [SQUARE, L_SHAPE, ((-0.2, -0.1), (0.3, -0.1), (0.1, 0.25))])
def test_polygon_moment_matches_pymunk(poly) -> None:
    assert polygon_moment(2.0, poly) == pytest.approx(pymunk.moment_for_poly(2.0, ccw(poly)))
