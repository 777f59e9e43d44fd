"""A thesis-like robot in a small world, for the tests, the benchmarks and dry runs.

The robot follows section 5.1: a Pioneer2-like differential base (swing
radius 0.26 m, 21.5 cm tall, about 9 kg with the arm, wheels 0.33 m apart,
0.75 m/s) carrying a five-joint arm with 0–180° joints and a 5 cm gripper.
The arm is *not* the Edubot's exact kinematics (Appendix A, modelled by
``cbdsl/robot/``) but a closed-form stand-in of the same shape, so that the
simulator can be tested on its own:

* mount 0.125 m ahead of the base centre on its top (z = 0.215 m);
* joint 1 turns the arm about the vertical (90° points forward);
* a 0.072 m riser to the shoulder; joints 2–4 pitch the 0.18, 0.18 and
  0.12 m links in one vertical plane (joint 2 at 0° points the upper arm
  forward and level, at 90° straight up; joints 3 and 4 at 90° keep the next
  link in line with the previous one);
* joint 5 rolls the wrist and moves no point.

The world is the thesis's 10 m × 10 m square with a crate, a table carrying a
cup, an arm-height shelf the base can pass under, and an L-shaped wall (a
non-convex obstacle).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cbdsl.sim.spec import (
    ArmSpec,
    DifferentialBaseSpec,
    GripperSpec,
    ObjectSpec,
    ObstacleSpec,
    SimSpec,
)

__all__ = [
    "ARM_LINKS",
    "ARM_MOUNT",
    "five_joint_arm",
    "five_joint_points",
    "parallel_gripper",
    "pioneer_base",
    "sample_objects",
    "sample_obstacles",
    "sample_spec",
]

#: Arm mount in the base frame (x forward, z up) [m].
ARM_MOUNT = (0.125, 0.0, 0.215)
#: Riser to the shoulder, then upper arm, forearm and hand (to the fingertips' centre) [m].
ARM_LINKS = (0.072, 0.18, 0.18, 0.12)
_RADII = (0.03, 0.025, 0.02, 0.015)
_HALF_PI = 0.5 * math.pi


def _chain(q: np.ndarray, pose: np.ndarray) -> list[tuple[float, float, float]]:
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    c, s = math.cos(th), math.sin(th)
    mx, my, mz = ARM_MOUNT
    ox, oy = x + c * mx - s * my, y + s * mx + c * my
    psi = th + float(q[0]) - _HALF_PI
    cp, sp = math.cos(psi), math.sin(psi)
    riser, upper, fore, hand = ARM_LINKS
    a2 = float(q[1])
    a3 = a2 + float(q[2]) - _HALF_PI
    a4 = a3 + float(q[3]) - _HALF_PI
    points = [(ox, oy, mz), (ox, oy, mz + riser)]
    r, z = 0.0, mz + riser
    for length, angle in ((upper, a2), (fore, a3), (hand, a4)):
        r += length * math.cos(angle)
        z += length * math.sin(angle)
        points.append((ox + r * cp, oy + r * sp, z))
    return points


def five_joint_points(q: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Mount, shoulder, elbow, wrist and end effector in the world, ``(5, 3)`` [m].

    ``q`` holds the five joint angles [rad], ``pose`` the base (x [m], y [m], θ [rad]).
    """
    return np.array(_chain(q, pose))


def _segments(q: np.ndarray, pose: np.ndarray) -> np.ndarray:
    p = np.array(_chain(q, pose))
    out = np.empty((len(p) - 1, 2, 3))
    out[:, 0] = p[:-1]
    out[:, 1] = p[1:]
    return out


def _ee(q: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return np.array(_chain(q, pose)[-1])


def five_joint_arm(velocity_limit: float = 1.0) -> ArmSpec:
    """The five-joint test arm, 0–180° on every joint, ``velocity_limit`` [rad/s] each."""
    return ArmSpec(
        joint_names=("j1", "j2", "j3", "j4", "j5"),
        lower=(0.0,) * 5,
        upper=(math.pi,) * 5,
        velocity_limits=(velocity_limit,) * 5,
        link_radii=_RADII,
        reach=ARM_MOUNT[0] + sum(ARM_LINKS[1:]) + max(_RADII),
        link_segments=_segments,
        ee_position=_ee,
    )


def pioneer_base(**overrides: Any) -> DifferentialBaseSpec:
    """A Pioneer2-like differential base (section 5.1); keyword arguments override fields."""
    fields: dict[str, Any] = {
        "footprint_radius": 0.26,
        "height": 0.215,
        "mass": 9.0,
        "wheel_base": 0.33,
        "max_wheel_speed": 0.75,
        "max_linear_acceleration": 1.0,
        "max_angular_acceleration": 6.0,
        "lookahead": 0.15,
    }
    return DifferentialBaseSpec(**{**fields, **overrides})


def parallel_gripper() -> GripperSpec:
    """The Edubot's gripper: fingers part 5 cm, at 5 cm/s; grasps within 3 cm."""
    return GripperSpec(opening_range=(0.0, 0.05), speed=0.05, reach_tolerance=0.03)


def _box(x0: float, y0: float, x1: float, y1: float) -> tuple[tuple[float, float], ...]:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def sample_obstacles() -> tuple[ObstacleSpec, ...]:
    """A crate, a table, a shelf above base height and a non-convex L-shaped wall."""
    return (
        ObstacleSpec(name="crate", polygon=_box(6.0, 2.0, 6.6, 2.6), z_max=0.5),
        ObstacleSpec(name="table", polygon=_box(7.5, 7.0, 8.5, 8.0), z_max=0.4),
        ObstacleSpec(name="shelf", polygon=_box(2.0, 7.6, 3.0, 8.0), z_min=0.55, z_max=0.6),
        ObstacleSpec(
            name="wall",
            polygon=((4.0, 4.0), (5.0, 4.0), (5.0, 4.2), (4.2, 4.2), (4.2, 5.0), (4.0, 5.0)),
            z_max=1.0,
        ),
    )


def sample_objects() -> tuple[ObjectSpec, ...]:
    """A cup (4 × 4 × 8 cm, 0.1 kg) on the table."""
    return (ObjectSpec(name="cup", size=(0.04, 0.04, 0.08), mass=0.1, position=(8.0, 7.2)),)


def sample_spec(**overrides: Any) -> SimSpec:
    """The thesis-like robot in the sample world; keyword arguments override the fields."""
    fields: dict[str, Any] = {
        "base": pioneer_base(),
        "arm": five_joint_arm(),
        "gripper": parallel_gripper(),
        "obstacles": sample_obstacles(),
        "objects": sample_objects(),
        "bounds": (0.0, 0.0, 10.0, 10.0),
        "start_pose": (1.0, 1.0, 0.0),
        "start_arm": (_HALF_PI, 2.2, 0.6, 1.2, _HALF_PI),
        "dt": 0.005,
    }
    return SimSpec(**{**fields, **overrides})
