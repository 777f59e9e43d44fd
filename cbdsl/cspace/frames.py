"""Rigid transforms between the world, the robot base and the manipulator base.

Three frames, all right-handed, in metres:

* **world**: the world file's frame, z up, the floor at ``bounds.z[0]``;
* **base**: the robot base at pose ``(x, y, θ)``, origin on the floor under the
  base centre, x forward, z up (thesis Appendix A.1.1: the base moves in the
  plane and turns about z);
* **manipulator base** ("manip"): where the arm is mounted; the arm's Cartesian
  voxel grid lives here (thesis section 5.1.1.1).

Transforms are 4 × 4 homogeneous matrices ``T_a_b`` that map coordinates in
frame *b* to frame *a*: ``p_a = T_a_b @ p_b``. The **mount** is ``T_base_manip``,
the pose of the manipulator base in the base frame, which is how URDF and
Pinocchio give a fixed joint's placement; for the thesis robot (Appendix A.1.3)
it is :func:`thesis_mount`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from cbdsl.errors import ParameterError

__all__ = [
    "base_pose_matrix",
    "check_rigid",
    "invert",
    "manip_in_world",
    "thesis_mount",
    "transform_points",
    "world_in_manip",
]


def base_pose_matrix(pose: ArrayLike) -> np.ndarray:
    """``T_world_base`` for a base pose ``(x [m], y [m], θ [rad])`` (thesis eq. A.1–A.3)."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ParameterError(f"a base pose is three finite numbers (x, y, θ), got {p.tolist()}")
    x, y, theta = (float(v) for v in p)
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


def check_rigid(transform: ArrayLike, what: str = "mount") -> np.ndarray:
    """``transform`` as a float 4 × 4 array, or :class:`ParameterError` if it is not rigid."""
    T = np.asarray(transform, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ParameterError(f"the {what} must be a finite 4 × 4 matrix, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], atol=1e-9):
        raise ParameterError(f"the {what}'s last row must be [0, 0, 0, 1], got {T[3].tolist()}")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ParameterError(f"the {what}'s rotation part is not a rotation matrix")
    return T


def invert(transform: np.ndarray) -> np.ndarray:
    """The inverse of a rigid transform (``T_b_a`` from ``T_a_b``)."""
    R, t = transform[:3, :3], transform[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ t
    return out


def manip_in_world(base_pose: ArrayLike, mount: ArrayLike) -> np.ndarray:
    """``T_world_manip = T_world_base @ T_base_manip``: manip-base coordinates → world."""
    return base_pose_matrix(base_pose) @ check_rigid(mount)


def world_in_manip(base_pose: ArrayLike, mount: ArrayLike) -> np.ndarray:
    """``T_manip_world``: world coordinates → manipulator-base coordinates."""
    return invert(manip_in_world(base_pose, mount))


def transform_points(transform: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Apply a 4 × 4 transform to points of shape ``(..., 3)``."""
    p = np.asarray(points, dtype=float)
    return p @ transform[:3, :3].T + transform[:3, 3]


def thesis_mount() -> np.ndarray:
    """The thesis robot's mount ``T_base_manip`` (Appendix A.1.3, eqs. A.7–A.9).

    The Edubot's base sits 0.125 m ahead of the Pioneer's centre and 0.1195 m up,
    turned −90° about z: its x axis points to the base's right (base −y), its y
    axis forward (base +x). For examples, tests and benchmarks; a robot model
    supplies its own mount.
    """
    return np.array(
        [
            [0.0, 1.0, 0.0, 0.125],
            [-1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.1195],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
