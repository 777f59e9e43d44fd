"""Where a robot's hand can be relative to its base: seeded samples of its arm, for placing targets.

:func:`arm_samples` evaluates the robot's batch link kinematics at
:data:`SAMPLES` arm configurations drawn uniformly within the joint limits
(seeded, so every generator sees the same set) with the base at the origin
facing +x. A sample is **valid** when every link point stays at least its
link's radius plus 2 cm above the floor and the hand is clear of the base's
body (outside its swing disc, or 5 cm above its top). Targets are placed only
where valid samples are dense (:meth:`ArmSamples.dense_at`), so the arm's
grid search has room to find them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cbdsl.robot import load_robot

__all__ = ["ArmSamples", "SAMPLES", "arm_samples"]

#: Arm configurations sampled per robot.
SAMPLES = 20000


@dataclass(frozen=True)
class ArmSamples:
    """Sampled arm configurations and their link points [m, base frame at the origin]."""

    robot: str
    joints: np.ndarray  # (n, dof) [rad]
    points: np.ndarray  # (n, n_points, 3) [m]
    valid: np.ndarray  # (n,) bool
    swing_radius: float  # [m]
    base_height: float  # [m]

    @property
    def ee(self) -> np.ndarray:
        """Hand positions (n, 3) [m, base frame]."""
        return self.points[:, -1]

    def reach(self) -> float:
        """The farthest horizontal distance of a valid hand from the base's centre [m]."""
        ee = self.ee[self.valid]
        return float(np.hypot(ee[:, 0], ee[:, 1]).max())

    def dense_at(self, p: np.ndarray, radius: float = 0.03, count: int = 3) -> bool:
        """Whether ``count`` or more valid hands lie within ``radius`` [m] of ``p`` (base frame)."""
        d = np.linalg.norm(self.ee[self.valid] - np.asarray(p, dtype=float), axis=1)
        return int((d <= radius).sum()) >= count

    def compact(self, margin: float = 0.05) -> np.ndarray:
        """Valid samples whose every link point stays within the swing radius + ``margin`` [m]."""
        rho = np.hypot(self.points[..., 0], self.points[..., 1]).max(axis=1)
        return np.flatnonzero(self.valid & (rho <= self.swing_radius + margin))

    def extent(self, index: int) -> float:
        """How far sample ``index``'s links reach horizontally from the base's centre [m]."""
        p = self.points[index]
        return float(np.hypot(p[:, 0], p[:, 1]).max())


@lru_cache(maxsize=8)
def arm_samples(robot_name: str) -> ArmSamples:
    """The seeded arm samples of a robot (a shipped name or a path), cached per process."""
    robot = load_robot(robot_name)
    manip = robot.manip
    lo, hi = np.array(manip.lower), np.array(manip.upper)
    rng = np.random.default_rng(20091)
    joints = lo + (hi - lo) * rng.random((SAMPLES, manip.dof))
    local = robot.link_points_batch(joints)
    p0, rot = robot.arm_base_pose(robot.configuration(base=[0.0, 0.0, 0.0]))
    points = local @ rot.T + p0
    radii = np.zeros(points.shape[1])
    for (a, b), r in zip(robot.link_point_pairs, robot.link_radii, strict=True):
        radii[a] = max(radii[a], r)
        radii[b] = max(radii[b], r)
    above = (points[..., 2] - radii >= 0.02).all(axis=1)
    base = robot.base
    swing = base.swing_radius if base else 0.0
    height = base.height if base else 0.0
    ee = points[:, -1]
    clear = (np.hypot(ee[:, 0], ee[:, 1]) > swing + 0.03) | (ee[:, 2] > height + 0.05)
    return ArmSamples(robot.name, joints, points, above & clear, swing, height)
