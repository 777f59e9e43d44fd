"""Robots as data: description files, ``RobotModel`` and Pinocchio kinematics.

``load_robot("pioneer2_edubot")`` finds a shipped robot file (or takes a path),
validates it and builds a :class:`RobotModel`: control coordinates, resources
(``Base``, ``Manip``, ``Gripper``, …), frame kinematics, manipulability and its
analytic gradient, and the arm's link capsules with a batch link FK.
"""

from cbdsl.robot.catalog import load_robot, robot_names, robot_path
from cbdsl.robot.description import RobotDescription, load_description
from cbdsl.robot.kinematics import FrameKinematics, manipulability, manipulability_gradient
from cbdsl.robot.model import RobotModel
from cbdsl.robot.resource import LinkSegment, Resource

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
