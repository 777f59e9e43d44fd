"""Planar geometry [m], written once: polygons (:mod:`.polygon`) and their numba kernels
(:mod:`.kernels`), for the world files, the robot footprints, the C-space maps and the
simulator alike."""

from cbdsl.geometry.polygon import (
    AREA_EPSILON,
    MAX_VERTICES,
    Point,
    boundary_distance,
    ccw,
    closest_on_segment,
    contains,
    contains_point,
    convex_pieces,
    distance,
    is_convex,
    normalise,
    polygon_moment,
    polygon_problem,
    segment_distance,
    segment_meets,
    segments_touch,
    signed_area,
)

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
