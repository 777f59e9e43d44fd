"""Robots as data: description files, ``RobotModel`` and Pinocchio kinematics.

``load_robot("pioneer2_edubot")`` finds a shipped robot file (or takes a path),
validates it and builds a :class:`RobotModel`: control coordinates, resources
(``Base``, ``Manip``, ``Gripper``, …), frame kinematics, manipulability and its
analytic gradient, and the arm's link capsules with a batch link FK.

Finding and validating description files needs only pydantic, so those names
are imported eagerly; the Pinocchio-backed names load on first use (PEP 562),
which keeps ``cbdsl check`` free of Pinocchio and numba.
"""

from importlib import import_module
from typing import Any

from cbdsl.robot.catalog import load_robot, robot_names, robot_path
from cbdsl.robot.description import RobotDescription, load_description

__all__ = [
    "FrameKinematics",
    "LinkSegment",
    "Resource",
    "RobotDescription",
    "RobotModel",
    "load_description",
    "load_robot",
    "manipulability",
    "manipulability_gradient",
    "robot_names",
    "robot_path",
]

_LAZY = {
    "FrameKinematics": "cbdsl.robot.kinematics",
    "manipulability": "cbdsl.robot.kinematics",
    "manipulability_gradient": "cbdsl.robot.kinematics",
    "RobotModel": "cbdsl.robot.model",
    "LinkSegment": "cbdsl.robot.resource",
    "Resource": "cbdsl.robot.resource",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'cbdsl.robot' has no attribute {name!r}")
    return getattr(import_module(module), name)
