"""Distance from points to a target, and the closest point of the target.

The harmonic controllers work on grid cells; the continuous controllers that
hold the end effector exactly on a line (experiment 1) need the exact distance
and the foot of the perpendicular. :func:`goal_distance` gives both, vectorised
over any number of points, in the world frame [m]:

* point: the distance to it;
* line: to the segment (the closest point clamps to the end points);
* box: to the solid box (0 inside, the point itself closest);
* sphere: to the solid ball (0 inside);
* base target: the same in the plane, for points of shape ``(..., 2)``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from cbdsl.errors import BindingError, ParameterError
from cbdsl.geometry.polygon import closest_on_segment
from cbdsl.world.targets import (
    BaseTarget,
    BoxTarget,
    CartesianTarget,
    LineTarget,
    PointTarget,
    SphereTarget,
)

__all__ = ["closest_point_fn", "goal_distance"]


def _closest(target: CartesianTarget | BaseTarget, p: np.ndarray) -> np.ndarray:
    if isinstance(target, BaseTarget):
        return np.broadcast_to(target.position, p.shape).copy()
    if isinstance(target, PointTarget):
        return np.broadcast_to(np.array(target.point, dtype=float), p.shape).copy()
    if isinstance(target, LineTarget):
        return closest_on_segment(p, target.start, target.end)
    if isinstance(target, BoxTarget):
        lo, hi = target.bounds
        return np.clip(p, lo, hi)
    if isinstance(target, SphereTarget):
        c = target.centre
        offset = p - c
        norm = np.linalg.norm(offset, axis=-1, keepdims=True)
        outside = norm > target.radius
        scale = np.where(outside, target.radius / np.where(outside, norm, 1.0), 1.0)
        return c + offset * scale
    kind = getattr(target, "kind", type(target).__name__)
    raise BindingError(
        f"a {kind} target has no distance in space; distances are to points, lines, "
        "boxes, spheres and base targets",
    )


def goal_distance(
    target: CartesianTarget | BaseTarget, points: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Distances [m] from ``points`` to ``target`` and the target's closest points.

    ``points`` has shape ``(..., 3)`` (world frame) for end-effector targets and
    ``(..., 2)`` for a base target. Returns ``(distance, closest)`` with shapes
    ``(...)`` and ``(..., 3)`` (or ``(..., 2)``).
    """
    p = np.asarray(points, dtype=float)
    dim = 2 if isinstance(target, BaseTarget) else 3
    if p.ndim == 0 or p.shape[-1] != dim:
        raise ParameterError(
            f"points for a {getattr(target, 'kind', '?')} target need {dim} coordinates "
            f"each, got shape {p.shape}"
        )
    closest = _closest(target, p)
    return np.linalg.norm(p - closest, axis=-1), closest


def closest_point_fn(target: CartesianTarget | BaseTarget) -> Callable[[np.ndarray], np.ndarray]:
    """``p ↦`` the target's point closest to one point ``p``, as :func:`goal_distance` gives it.

    For a controller that asks every tick: a line's constants are computed once
    and the one-point case skips the vectorised path (same arithmetic, same
    result); every other target goes through :func:`goal_distance`.
    """
    if isinstance(target, LineTarget):
        a = np.asarray(target.start, dtype=float)
        ab = np.asarray(target.end, dtype=float) - a
        denom = float(ab @ ab)
        if denom > 0.0:

            def on_line(p: np.ndarray) -> np.ndarray:
                t = min(max(float((p - a) @ ab) / denom, 0.0), 1.0)
                return a + t * ab

            return on_line
    return lambda p: goal_distance(target, p)[1]
