"""Footprint polygons and obstacle prisms: validity, containment, distance, classification."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.path import Path as MplPath

from cbdsl.geometry.polygon import (
    boundary_distance,
    contains,
    distance,
    normalise,
    polygon_problem,
    segment_meets,
    signed_area,
)
from cbdsl.world import Obstacle, affects_base, obstacle_kind


@st.composite
def star_polygons(draw, min_vertices: int = 3, max_vertices: int = 9) -> np.ndarray:
    """Simple polygons: vertices at increasing angles round a centre, random radii."""
    n = draw(st.integers(min_vertices, max_vertices))
    gaps = draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n))
    angles = np.cumsum(gaps) / sum(gaps) * 2 * math.pi
    radii = np.array(draw(st.lists(st.floats(0.3, 2.0), min_size=n, max_size=n)))
    cx, cy = draw(st.floats(-3, 3)), draw(st.floats(-3, 3))
    return np.stack([cx + radii * np.cos(angles), cy + radii * np.sin(angles)], axis=1)


@st.composite
def convex_polygons(draw, min_vertices: int = 3) -> np.ndarray:
    n = draw(st.integers(min_vertices, 8))
    gaps = draw(st.lists(st.floats(0.4, 1.0), min_size=n, max_size=n))
    angles = np.cumsum(gaps) / sum(gaps) * 2 * math.pi
    r = draw(st.floats(0.5, 2.0))
    return np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)


@given(star_polygons())
def test_star_polygons_are_simple_and_normalise_counter_clockwise(v: np.ndarray) -> None:
    assert polygon_problem(v) is None
    assert polygon_problem(v[::-1]) is None
    ccw = normalise(v[::-1])
    assert signed_area(ccw) > 0
    assert signed_area(ccw) == pytest.approx(abs(signed_area(v)))


@given(convex_polygons(min_vertices=4), st.data())
def test_swapping_neighbouring_vertices_makes_a_polygon_cross_itself(v, data) -> None:
    i = data.draw(st.integers(0, len(v) - 1))
    j = (i + 1) % len(v)
    bad = v.copy()
    bad[[i, j]] = bad[[j, i]]
    assert "intersects itself" in polygon_problem(bad)


@given(star_polygons(), st.integers(0, 2**32 - 1))
def test_contains_agrees_with_matplotlib(v: np.ndarray, seed: int) -> None:
    pts = np.random.default_rng(seed).uniform(-6, 6, (300, 2))
    # away from the boundary the answer is unambiguous
    clear = boundary_distance(v, pts) > 1e-6
    ours = contains(v, pts)
    theirs = MplPath(np.vstack([v, v[:1]]), closed=True).contains_points(pts)
    assert np.array_equal(ours[clear], theirs[clear])


@given(star_polygons(), st.integers(0, 2**32 - 1))
def test_boundary_distance_matches_dense_sampling(v: np.ndarray, seed: int) -> None:
    pts = np.random.default_rng(seed).uniform(-6, 6, (50, 2))
    t = np.linspace(0, 1, 400)[:, None]
    boundary = np.concatenate([a + t * (b - a) for a, b in zip(v, np.roll(v, -1, 0), strict=True)])
    brute = np.linalg.norm(pts[:, None, :] - boundary[None], axis=-1).min(axis=1)
    exact = boundary_distance(v, pts)
    step = max(np.linalg.norm(b - a) for a, b in zip(v, np.roll(v, -1, 0), strict=True)) / 399
    assert np.all(exact <= brute + 1e-12)
    assert np.all(brute - exact <= step / 2 + 1e-9)
    inside = contains(v, pts)
    assert np.all(distance(v, pts)[inside] == 0.0)
    assert np.allclose(distance(v, pts)[~inside], exact[~inside])


def test_segment_meets() -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert segment_meets(square, [-1, 0.5], [2, 0.5])  # crosses
    assert segment_meets(square, [0.2, 0.2], [0.4, 0.4])  # inside
    assert segment_meets(square, [-1, 1], [2, 1])  # along an edge
    assert not segment_meets(square, [-1, 2], [2, 2])
    assert not segment_meets(square, [2, -1], [3, 3])


# -- obstacles -----------------------------------------------------------------------

BASE_HEIGHT = 0.3


def test_the_three_obstacle_types_follow_from_geometry() -> None:
    floor_block = Obstacle(box=((0, 0), (1, 1)), z=(0.0, 0.2))
    shelf = Obstacle(box=((0, 0), (1, 1)), z=(0.8, 1.0))
    wall = Obstacle(polygon=((0, 0), (1, 0), (1, 0.1), (0, 0.1)), z=(0.0, 2.0))
    assert (affects_base(floor_block, BASE_HEIGHT), obstacle_kind(floor_block, BASE_HEIGHT)) == (
        True,
        "base",
    )
    assert (affects_base(shelf, BASE_HEIGHT), obstacle_kind(shelf, BASE_HEIGHT)) == (False, "arm")
    assert (affects_base(wall, BASE_HEIGHT), obstacle_kind(wall, BASE_HEIGHT)) == (True, "both")
    # a low shelf the base cannot pass under stops it, whatever its name
    low_shelf = Obstacle(box=((0, 0), (1, 1)), z=(0.25, 0.5))
    assert affects_base(low_shelf, BASE_HEIGHT) and obstacle_kind(low_shelf, BASE_HEIGHT) == "both"
    assert not affects_base(low_shelf, 0.2) and obstacle_kind(low_shelf, 0.2) == "arm"


@given(st.floats(0.0, 2.0), st.floats(0.01, 2.0), st.floats(0.05, 1.0))
def test_kind_is_consistent_with_affects_base(z0: float, dz: float, h: float) -> None:
    ob = Obstacle(box=((0, 0), (1, 1)), z=(z0, z0 + dz))
    kind = obstacle_kind(ob, h)
    assert (kind != "arm") == affects_base(ob, h) == (z0 < h)
    assert (kind == "base") == (z0 < h and z0 + dz <= h)


@given(star_polygons(), st.floats(0.0, 1.0), st.floats(0.1, 1.0), st.integers(0, 2**32 - 1))
def test_prism_distance_and_containment(v, z0: float, dz: float, seed: int) -> None:
    ob = Obstacle(polygon=tuple(map(tuple, v)), z=(z0, z0 + dz))
    pts = np.random.default_rng(seed).uniform(-5, 5, (200, 3))
    pts[:, 2] = np.random.default_rng(seed + 1).uniform(-1, 3, 200)
    d = ob.distance(pts)
    inside = ob.contains(pts)
    assert np.all(d[inside] == 0.0)
    # the distance is the hypotenuse of the planar and vertical parts
    dxy = distance(ob.footprint, pts[:, :2])
    dz_out = np.maximum(np.maximum(z0 - pts[:, 2], pts[:, 2] - (z0 + dz)), 0)
    assert np.allclose(d, np.hypot(dxy, dz_out))
