"""Obstacles: vertical prisms in the world, and which parts of a robot they stop.

An obstacle is a footprint in the world's x-y plane (an axis-aligned box or a
simple polygon, [m]) extruded over a height range ``z = [z_min, z_max]`` [m].
Nothing in the file says whether it affects the base or the arm: that follows
from its geometry and the robot's base height, as in the thesis's three obstacle
types (section 5.2.6):

* a **floor block** (``z_min`` at the floor, ``z_max`` at or below the top of the
  base) stops the base; the arm still meets it where it reaches down into it;
* an **overhanging shelf** (``z_min`` at or above the top of the base) stops only
  the arm: the base drives underneath;
* a **full-height wall** (from below the top of the base to above it) stops both.

:func:`affects_base` is the one rule the base mapping uses. The arm mapping uses
no rule at all: it voxelises every obstacle's full 3-D prism, so a floor block
enters the arm's C-space exactly where the arm would reach into it.
"""

from __future__ import annotations

from functools import cached_property
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, ValidationInfo, field_validator, model_validator

from cbdsl.geometry import polygon
from cbdsl.world.limits import MAX_TOTAL_VERTICES, Coordinate

__all__ = ["Obstacle", "ObstacleKind", "affects_base", "obstacle_kind"]

#: What an obstacle stops, for a given base height: the base, the arm or both.
ObstacleKind = Literal["base", "arm", "both"]

Point2 = tuple[Coordinate, Coordinate]


class Obstacle(BaseModel):
    """A vertical prism: a footprint (``box`` or ``polygon``, [m]) over ``z`` [m].

    ``box = [[x_min, y_min], [x_max, y_max]]`` or ``polygon = [[x, y], …]`` (at
    least three distinct vertices, either orientation, not self-intersecting);
    exactly one of the two. ``z = [z_min, z_max]`` with ``z_min < z_max``.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    box: tuple[Point2, Point2] | None = None
    polygon: tuple[Point2, ...] | None = None
    z: tuple[Coordinate, Coordinate]

    @field_validator("box")
    @classmethod
    def _box_ordered(cls, box: tuple[Point2, Point2] | None) -> tuple[Point2, Point2] | None:
        if box is not None:
            (x0, y0), (x1, y1) = box
            if not (x0 < x1 and y0 < y1):
                raise ValueError(
                    f"box corners must be [[x_min, y_min], [x_max, y_max]] with min < max; "
                    f"got [[{x0:g}, {y0:g}], [{x1:g}, {y1:g}]]"
                )
        return box

    @field_validator("polygon", mode="before")
    @classmethod
    def _budget(cls, vertices: Any, info: ValidationInfo) -> Any:
        """At most :data:`~cbdsl.geometry.polygon.MAX_VERTICES` vertices, before any is read,
        and :data:`~cbdsl.world.limits.MAX_TOTAL_VERTICES` over the file's obstacles."""
        if isinstance(vertices, (list, tuple)):
            if len(vertices) > polygon.MAX_VERTICES:
                raise ValueError(
                    f"a polygon has at most {polygon.MAX_VERTICES:,} vertices (the limit for "
                    f"world files), this one has {len(vertices):,}"
                )
            context = info.context
            if isinstance(context, dict):
                total = context.get("polygon_vertices", 0) + len(vertices)
                context["polygon_vertices"] = total
                if total > MAX_TOTAL_VERTICES:
                    raise ValueError(
                        f"the world's polygons have more than {MAX_TOTAL_VERTICES:,} vertices "
                        "in all (the limit for world files)"
                    )
        return vertices

    @field_validator("polygon")
    @classmethod
    def _simple(cls, vertices: tuple[Point2, ...] | None) -> tuple[Point2, ...] | None:
        if vertices is not None:
            problem = polygon.polygon_problem(vertices)
            if problem:
                raise ValueError(problem)
        return vertices

    @field_validator("z")
    @classmethod
    def _z_ordered(cls, z: tuple[float, float]) -> tuple[float, float]:
        if not z[0] < z[1]:
            raise ValueError(
                f"z range is inverted or empty: z_min {z[0]:g} must be below z_max {z[1]:g}"
            )
        return z

    @model_validator(mode="after")
    def _one_footprint(self) -> Obstacle:
        if (self.box is None) == (self.polygon is None):
            raise ValueError("an obstacle needs exactly one footprint: 'box' or 'polygon'")
        return self

    @property
    def z_min(self) -> float:
        """Bottom of the prism [m]."""
        return self.z[0]

    @property
    def z_max(self) -> float:
        """Top of the prism [m]."""
        return self.z[1]

    @cached_property
    def footprint(self) -> np.ndarray:
        """The footprint's vertices, counter-clockwise, shape ``(n, 2)`` [m] (read-only)."""
        if self.box is not None:
            (x0, y0), (x1, y1) = self.box
            v = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
        else:
            assert self.polygon is not None  # one of box and polygon (validated)
            v = polygon.normalise(self.polygon)
        v.flags.writeable = False
        return v

    @property
    def footprint_bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of the footprint [m]."""
        v = self.footprint
        return (
            float(v[:, 0].min()),
            float(v[:, 1].min()),
            float(v[:, 0].max()),
            float(v[:, 1].max()),
        )

    @property
    def area(self) -> float:
        """Footprint area [m²]."""
        return abs(polygon.signed_area(self.footprint))

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each 3-D point (shape ``(..., 3)``, world frame [m]) lies inside the prism."""
        p = np.asarray(points, dtype=float)
        inside_z = (p[..., 2] >= self.z_min) & (p[..., 2] <= self.z_max)
        return inside_z & polygon.contains(self.footprint, p[..., :2])

    def contains_xy(self, points: np.ndarray) -> np.ndarray:
        """Whether each 2-D point (shape ``(..., 2)``) lies inside the footprint."""
        return polygon.contains(self.footprint, points)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Euclidean distance [m] from each 3-D point to the solid prism (0 inside)."""
        p = np.asarray(points, dtype=float)
        dxy = polygon.distance(self.footprint, p[..., :2])
        dz = np.maximum(np.maximum(self.z_min - p[..., 2], p[..., 2] - self.z_max), 0.0)
        return np.hypot(dxy, dz)


def affects_base(obstacle: Obstacle, base_height: float) -> bool:
    """Whether the obstacle stops a base whose top is ``base_height`` [m] above the floor.

    It does when it starts below the top of the base (``z_min < base_height``):
    floor blocks and full-height walls do, overhanging shelves do not.
    """
    return obstacle.z_min < base_height


def obstacle_kind(obstacle: Obstacle, base_height: float) -> ObstacleKind:
    """``"base"``, ``"arm"`` or ``"both"``: the thesis's three types, for display and docs.

    ``"arm"`` for a shelf the base passes under; ``"base"`` for a block no higher
    than the base (the arm meets it only by reaching down into it); ``"both"``
    for anything rising from below the top of the base to above it.
    """
    if not affects_base(obstacle, base_height):
        return "arm"
    return "base" if obstacle.z_max <= base_height else "both"
