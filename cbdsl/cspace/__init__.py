"""Mapping a world into each resource's C-space grid.

* :mod:`cbdsl.cspace.base`: the base's 2-D grid: obstacles that stop the base,
  inflated by the footprint, and goal cells (:func:`map_base`).
* :mod:`cbdsl.cspace.voxels`: the Cartesian side of the arm's mapping: obstacle
  and goal voxels in the manipulator-base frame at a base pose
  (:func:`obstacle_voxels`, :func:`goal_voxels`).
* :mod:`cbdsl.cspace.arm`: the joint side: lookup tables from every arm cell
  to its link points and end-effector voxel (:class:`ArmLookup`, cached on
  disk), and the arm's obstacle and goal cells at a base pose (:func:`arm_masks`).
* :mod:`cbdsl.cspace.frames`: world ↔ base ↔ manipulator-base transforms.
* :mod:`cbdsl.cspace.distance`: exact distances to targets (:func:`goal_distance`).

Importing this package does not compile anything; the numba kernels compile
(or load from their cache) on first use.
"""

from cbdsl.cspace.arm import ArmLookup, ArmMasks, arm_masks, arm_mount
from cbdsl.cspace.base import BaseMap, base_grid, base_obstacles, footprint_radius, map_base
from cbdsl.cspace.distance import goal_distance
from cbdsl.cspace.frames import (
    base_pose_matrix,
    manip_in_world,
    thesis_mount,
    transform_points,
    world_in_manip,
)
from cbdsl.cspace.voxels import VoxelGrid, goal_voxels, obstacle_voxels

__all__ = [
    "ArmLookup",
    "ArmMasks",
    "BaseMap",
    "VoxelGrid",
    "arm_masks",
    "arm_mount",
    "base_grid",
    "base_obstacles",
    "base_pose_matrix",
    "footprint_radius",
    "goal_distance",
    "goal_voxels",
    "manip_in_world",
    "map_base",
    "obstacle_voxels",
    "thesis_mount",
    "transform_points",
    "world_in_manip",
]
