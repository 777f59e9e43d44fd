"""World files: what the robot must avoid and reach, and where it starts.

A world (``policies/worlds/NAME.toml``, see ``docs/worlds.md``) has bounds,
obstacles (vertical prisms whose geometry decides whether they stop the base,
the arm or both), named targets (base positions and poses, end-effector points,
lines and regions, joint postures), graspable objects and a start state. Load
one with :func:`load_world`; the C-space mappings in :mod:`cbdsl.cspace` take the
resulting :class:`World`.
"""

from cbdsl.world.load import load_world, resolve_world, shipped_worlds
from cbdsl.world.objects import GraspObject
from cbdsl.world.obstacles import Obstacle, ObstacleKind, affects_base, obstacle_kind
from cbdsl.world.targets import (
    BaseTarget,
    BoxTarget,
    CartesianTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
    SphereTarget,
    Target,
)
from cbdsl.world.world import Bounds, StartState, World

__all__ = [
    "BaseTarget",
    "Bounds",
    "BoxTarget",
    "CartesianTarget",
    "GraspObject",
    "LineTarget",
    "Obstacle",
    "ObstacleKind",
    "PointTarget",
    "PostureTarget",
    "SphereTarget",
    "StartState",
    "Target",
    "World",
    "affects_base",
    "load_world",
    "obstacle_kind",
    "resolve_world",
    "shipped_worlds",
]
