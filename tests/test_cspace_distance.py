"""Exact distances to targets and their closest points, against brute force."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.cspace import goal_distance
from cbdsl.errors import BindingError, ParameterError
from cbdsl.geometry.polygon import closest_on_segment
from cbdsl.world import BaseTarget, BoxTarget, LineTarget, PointTarget, PostureTarget, SphereTarget

coord = st.floats(-3, 3)
point3 = st.tuples(coord, coord, coord)


def query_points(seed: int, n: int = 40, dim: int = 3) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-4, 4, (n, dim))


def brute(samples: np.ndarray, points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[:, None, :] - samples[None], axis=-1).min(axis=1)


@given(point3, st.integers(0, 2**32 - 1))
def test_point(p, seed) -> None:
    pts = query_points(seed)
    d, closest = goal_distance(PointTarget(point=p), pts)
    assert np.allclose(d, np.linalg.norm(pts - p, axis=1))
    assert np.allclose(closest, p)


@given(point3, point3, st.integers(0, 2**32 - 1))
def test_line(a, b, seed) -> None:
    if np.allclose(a, b):
        return
    line = LineTarget(line=(a, b))
    pts = query_points(seed)
    d, closest = goal_distance(line, pts)
    samples = line.start + np.linspace(0, 1, 4001)[:, None] * (line.end - line.start)
    step = line.length / 4000
    assert np.all(d <= brute(samples, pts) + 1e-12)
    assert np.all(brute(samples, pts) - d <= step / 2 + 1e-9)
    # the closest point lies on the segment and realises the distance
    assert np.allclose(np.linalg.norm(pts - closest, axis=1), d)
    along = np.linalg.norm(closest - line.start, axis=1) + np.linalg.norm(
        closest - line.end, axis=1
    )
    assert np.allclose(along, line.length)


@given(point3, st.tuples(*[st.floats(0.05, 2)] * 3), st.integers(0, 2**32 - 1))
def test_box(lo, size, seed) -> None:
    hi = tuple(v + s for v, s in zip(lo, size, strict=True))
    box = BoxTarget(box=(lo, hi))
    pts = query_points(seed)
    d, closest = goal_distance(box, pts)
    # a box is a product of intervals: brute-force each axis, then add the squares
    per_axis = [
        np.abs(pts[:, k, None] - np.linspace(lo[k], hi[k], 2001)[None]).min(axis=1)
        for k in range(3)
    ]
    sampled = np.sqrt(np.sum(np.square(per_axis), axis=0))
    resolution = np.linalg.norm(np.array(size) / 2000) / 2
    assert np.all(d <= sampled + 1e-12)
    assert np.all(sampled - d <= resolution + 1e-9)
    inside = np.all((pts >= lo) & (pts <= hi), axis=1)
    assert np.all(d[inside] == 0.0) and np.allclose(closest[inside], pts[inside])
    assert np.all((closest >= np.array(lo) - 1e-12) & (closest <= np.array(hi) + 1e-12))


@given(point3, st.floats(0.05, 2), st.integers(0, 2**32 - 1))
def test_sphere(c, r, seed) -> None:
    ball = SphereTarget(sphere=c, radius=r)
    pts = query_points(seed)
    d, closest = goal_distance(ball, pts)
    expected = np.maximum(np.linalg.norm(pts - c, axis=1) - r, 0.0)
    assert np.allclose(d, expected)
    assert np.all(np.linalg.norm(closest - c, axis=1) <= r + 1e-9)
    assert np.allclose(np.linalg.norm(pts - closest, axis=1), d)


def test_base_targets_are_planar() -> None:
    d, closest = goal_distance(BaseTarget(base=(1.0, 2.0)), [[4.0, 6.0], [1.0, 2.0]])
    assert d == pytest.approx([5.0, 0.0]) and closest.tolist() == [[1.0, 2.0]] * 2


def test_a_single_point_gives_a_scalar_shape() -> None:
    d, closest = goal_distance(PointTarget(point=(0, 0, 0)), [3.0, 4.0, 0.0])
    assert d.shape == () and float(d) == 5.0 and closest.shape == (3,)


def test_wrong_shapes_and_kinds_are_errors() -> None:
    with pytest.raises(ParameterError):
        goal_distance(PointTarget(point=(0, 0, 0)), [[1.0, 2.0]])
    with pytest.raises(ParameterError):
        goal_distance(BaseTarget(base=(0, 0)), [[1.0, 2.0, 3.0]])
    with pytest.raises(BindingError):
        goal_distance(PostureTarget(joints_deg=(1.0, 2.0)), [[1.0, 2.0, 3.0]])


def test_closest_on_a_degenerate_segment_is_its_point() -> None:
    assert closest_on_segment([[5.0, 5.0]], [1.0, 1.0], [1.0, 1.0]).tolist() == [[1.0, 1.0]]


@given(point3, point3, st.integers(0, 2**32 - 1))
def test_closest_point_fn_is_goal_distances_closest_point(a, b, seed) -> None:
    from cbdsl.cspace.distance import closest_point_fn

    targets = [PointTarget(point=a)] + ([LineTarget(line=(a, b))] if a != b else [])
    for target in targets:
        closest = closest_point_fn(target)
        for p in query_points(seed, n=10):
            np.testing.assert_array_equal(closest(p), goal_distance(target, p)[1])
