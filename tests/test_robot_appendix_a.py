"""The thesis robot's kinematics against Appendix A's closed-form equations.

The functions below transcribe Appendix A directly (millimetres, as the thesis
writes them): each maps a point given in one coordinate system into the next one
toward the world. They are written from the thesis equations, not from our URDF,
so they check the URDF and the Pinocchio model built from it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbdsl.robot import RobotModel, load_robot

TOL_MM = 0.01  # the brief's bound: under 0.01 mm


def joint5_to_joint4(p: np.ndarray, t5: float) -> np.ndarray:
    """A.39–A.41."""
    x, y, z = p
    return np.array(
        [x * math.cos(t5) - y * math.sin(t5), -z, x * math.sin(t5) + y * math.cos(t5) + 45.75]
    )


def joint4_to_joint3(p: np.ndarray, t4: float) -> np.ndarray:
    """A.33–A.35."""
    x, y, z = p
    return np.array(
        [z + 92, x * math.sin(t4) + y * math.cos(t4), -x * math.cos(t4) + y * math.sin(t4)]
    )


def joint3_to_joint2(p: np.ndarray, t3: float) -> np.ndarray:
    """A.27–A.29."""
    x, y, z = p
    return np.array(
        [x * math.sin(t3) + y * math.cos(t3) + 160, -x * math.cos(t3) + y * math.sin(t3), z]
    )


def joint2_to_joint1(p: np.ndarray, t2: float) -> np.ndarray:
    """A.19–A.23, with α and β as the thesis defines them."""
    alpha = math.sin(t2) / math.sqrt(2) - math.cos(t2) / math.sqrt(2)
    beta = math.sin(t2) / math.sqrt(2) + math.cos(t2) / math.sqrt(2)
    x, y, z = p
    return np.array([x * alpha + y * beta + 68.75, z, x * beta - y * alpha + 72])


def joint1_to_manip_base(p: np.ndarray, t1: float) -> np.ndarray:
    """A.13–A.15."""
    x, y, z = p
    return np.array([x * math.cos(t1) - y * math.sin(t1), x * math.sin(t1) + y * math.cos(t1), z])


def manip_base_to_base(p: np.ndarray) -> np.ndarray:
    """A.7–A.9."""
    x, y, z = p
    return np.array([y + 125, -x, z + 119.5])


def base_to_world(p: np.ndarray, xg: float, yg: float, tg: float) -> np.ndarray:
    """A.1–A.3 (X_g, Y_g in mm here)."""
    x, y, z = p
    return np.array(
        [x * math.cos(tg) - y * math.sin(tg) + xg, x * math.sin(tg) + y * math.cos(tg) + yg, z]
    )


def to_world(p_mm: np.ndarray, frame: int, theta: np.ndarray, base: np.ndarray) -> np.ndarray:
    """A point given in joint ``frame``'s coordinates (0 = manipulator base) → world [mm]."""
    steps = [
        joint1_to_manip_base,
        joint2_to_joint1,
        joint3_to_joint2,
        joint4_to_joint3,
        joint5_to_joint4,
    ]
    p = np.asarray(p_mm, dtype=float)
    for k in range(frame, 0, -1):
        p = steps[k - 1](p, theta[k - 1])
    p = manip_base_to_base(p)
    return base_to_world(p, base[0] * 1000.0, base[1] * 1000.0, base[2])


@pytest.fixture(scope="module")
def robot() -> RobotModel:
    return load_robot("pioneer2_edubot")


def _world_point_ours(robot: RobotModel, q: np.ndarray, frame: str, p_mm: np.ndarray) -> np.ndarray:
    position, rotation = robot.frame_pose(q, frame)
    return (position + rotation @ (p_mm / 1000.0)) * 1000.0


def _random_configuration(
    robot: RobotModel, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    theta = rng.uniform(0.0, math.pi, 5)
    base = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-math.pi, math.pi)])
    q = robot.configuration(base=base, arm=theta)
    return q, theta, base


@pytest.mark.parametrize("frame", [1, 2, 3, 4, 5])
def test_each_joint_frame_matches_appendix_a(
    robot: RobotModel, rng: np.random.Generator, frame: int
) -> None:
    """Points in joint k's frame map to the world as Appendix A's chain of equations says."""
    for _ in range(50):
        q, theta, base = _random_configuration(robot, rng)
        for _ in range(4):
            p = rng.uniform(-200.0, 200.0, 3)
            ours = _world_point_ours(robot, q, f"joint{frame}", p)
            thesis = to_world(p, frame, theta, base)
            assert np.max(np.abs(ours - thesis)) < TOL_MM


def test_per_joint_transforms_match_each_equation(
    robot: RobotModel, rng: np.random.Generator
) -> None:
    """Each joint's own transform (A.21–23, A.27–29, A.33–35, A.39–41) on its own."""
    steps = [joint2_to_joint1, joint3_to_joint2, joint4_to_joint3, joint5_to_joint4]
    for _ in range(50):
        q, theta, _ = _random_configuration(robot, rng)
        for k, step in enumerate(steps, start=2):
            p_parent, r_parent = robot.frame_pose(q, f"joint{k - 1}")
            p_child, r_child = robot.frame_pose(q, f"joint{k}")
            point = rng.uniform(-100.0, 100.0, 3)
            # point in joint k → joint k-1, through the world
            world = p_child + r_child @ (point / 1000.0)
            ours = r_parent.T @ (world - p_parent) * 1000.0
            assert np.max(np.abs(ours - step(point, theta[k - 1]))) < TOL_MM


def test_manipulator_base_and_joint1(robot: RobotModel, rng: np.random.Generator) -> None:
    """A.7–A.9 (manipulator base in the base frame) and A.13–A.15 (joint 1)."""
    for _ in range(20):
        q, theta, base = _random_configuration(robot, rng)
        p = rng.uniform(-300.0, 300.0, 3)
        assert (
            np.max(
                np.abs(_world_point_ours(robot, q, "manip_base", p) - to_world(p, 0, theta, base))
            )
            < TOL_MM
        )
        b_pos, b_rot = robot.frame_pose(q, "base")
        m_pos, m_rot = robot.frame_pose(q, "manip_base")
        in_base = b_rot.T @ (m_pos + m_rot @ (p / 1000.0) - b_pos) * 1000.0
        assert np.max(np.abs(in_base - manip_base_to_base(p))) < TOL_MM


def test_end_effector_is_the_documented_gripper_tip(
    robot: RobotModel, rng: np.random.Generator
) -> None:
    """ee is 100 mm along joint 5's x axis (our choice, docs/robots.md)."""
    for _ in range(20):
        q, theta, base = _random_configuration(robot, rng)
        tip = robot.frame_position(q, "ee") * 1000.0
        assert np.max(np.abs(tip - to_world(np.array([100.0, 0.0, 0.0]), 5, theta, base))) < TOL_MM


def test_reach_is_fifty_centimetres(robot: RobotModel) -> None:
    """Fully extended (θ2 and θ3 in line, tip along the forearm), the tip is ≈ 50 cm out.

    Section 5.1 gives a 50 cm range; with our 100 mm gripper the distance from the
    manipulator base's origin to the tip, extended straight along the shoulder
    direction, is 99.55 + 160 + 92 + 45.75 + 100 = 497.3 mm.
    """
    q = robot.configuration(arm=[math.pi / 2] * 5)
    base_pos, _ = robot.frame_pose(q, "manip_base")
    shoulder = robot.frame_position(q, "joint2")
    tip = robot.frame_position(q, "ee")
    straight = np.linalg.norm(shoulder - base_pos) + 160e-3 + 92e-3 + 45.75e-3 + 100e-3
    assert np.linalg.norm(tip - shoulder) == pytest.approx(0.39775, abs=1e-9)
    assert straight == pytest.approx(0.4973, abs=1e-4)


def test_joint_limits_and_grid_are_the_thesis_values(robot: RobotModel) -> None:
    manip = robot.resource("Manip")
    assert manip.lower == (0.0,) * 5
    assert manip.upper == pytest.approx((math.pi,) * 5)
    spec = manip.grid_spec()
    assert spec.cells == (32, 16, 16, 16, 8)
    assert np.degrees(spec.spacing) == pytest.approx([5.625, 11.25, 11.25, 11.25, 22.5])
    base = robot.resource("Base").grid_spec((0.0, 0.0), (10.0, 10.0))
    assert base.spacing == pytest.approx([0.204082, 0.204082], abs=1e-6)
    assert robot.base is not None
    assert robot.base.footprint_radius == 0.26 and robot.base.height == 0.215
    assert robot.resource("Gripper").upper == (0.05,)
