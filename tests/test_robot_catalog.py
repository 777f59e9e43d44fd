"""Every shipped robot file loads, binds its resources and gives finite kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.errors import BindingError, CbdslIOError, UsageError
from cbdsl.paths import data_dir
from cbdsl.robot import RobotModel, load_robot, robot_names, robot_path
from cbdsl.robot.erd import erd_dir

SHIPPED = sorted(p.stem for p in data_dir("robots").glob("*.toml"))


def test_the_four_platforms_are_shipped() -> None:
    assert robot_names() == ("panda_rover", "pioneer2_edubot", "so100_rover", "tiago")
    assert list(robot_names()) == SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_every_robot_file_loads_and_binds(name: str, rng: np.random.Generator) -> None:
    robot = load_robot(name)
    assert robot.name == name
    manip = robot.resource("Manip")
    assert robot.resource("Manipulator") is manip
    assert (
        manip.kind == "arm" and manip.ee == "ee" and manip.sensor == "θ" and manip.actuator == "Θ"
    )
    assert robot.base is not None
    base = robot.resource("Base")
    assert base.indices == (0, 1, 2) and base.coordinates == ("x", "y", "theta")
    assert (base.sensor, base.actuator) == ("x", "X")
    gripper = robot.resource("Gripper")
    assert gripper.indices == (robot.nq - 1,) and gripper.sensor == "θg"
    # control layout: base, then the arm in chain order, then the opening
    assert robot.nq == 3 + manip.dof + 1
    assert manip.indices == tuple(range(3, 3 + manip.dof))
    # grids
    assert manip.has_grid and base.has_grid and not gripper.has_grid
    arm_grid = manip.grid_spec()
    assert arm_grid.ndim == manip.dof
    assert arm_grid.lower == manip.lower and arm_grid.upper == manip.upper
    assert base.grid_spec((-5.0, -5.0), (5.0, 5.0)).cells == (49, 49)
    with pytest.raises(BindingError, match="the gripper has no C-space grid"):
        gripper.grid_spec()
    # finite kinematics at random configurations within the limits
    lower = np.where(np.isfinite(robot.lower), robot.lower, -3.0)
    upper = np.where(np.isfinite(robot.upper), robot.upper, 3.0)
    for _ in range(10):
        q = rng.uniform(lower, upper)
        fk = robot.frame_kinematics(q, "ee", None)
        assert fk.jacobian.shape == (6, robot.nq)
        assert np.all(np.isfinite(fk.jacobian)) and np.all(np.isfinite(fk.position))
        np.testing.assert_allclose(fk.rotation @ fk.rotation.T, np.eye(3), atol=1e-12)
        w, grad = robot.manipulability_gradient(q)
        assert math.isfinite(w) and np.all(np.isfinite(grad)) and grad.shape == (manip.dof,)
    assert robot.manipulability(robot.neutral) > 1e-3  # the neutral posture is well conditioned
    assert np.all(robot.neutral >= robot.lower) and np.all(robot.neutral <= robot.upper)


def test_tiago_locks_what_no_resource_controls() -> None:
    robot = load_robot("tiago")
    assert robot.locked["torso_lift_joint"] == 0.15
    for joint in ("wheel_left_joint", "head_1_joint", "head_2_joint", "hand_index_joint"):
        assert joint in robot.locked
    assert robot.resource("Manip").joints == tuple(f"arm_{i}_joint" for i in range(1, 8))
    assert robot.resource("Manip").grid_cells == (16, 10, 20, 12, 3, 5, 2)
    assert robot.resource("Manip").grid_spec().size == 1_152_000
    # only the planar root and the seven arm joints are left
    assert robot.pinocchio_model.nv == 3 + 7


def test_so100_rover_is_composed_in_its_file() -> None:
    robot = load_robot("so100_rover")
    assert robot.renamed_frames == {"base": "arm_base"}
    assert robot.resource("Gripper").joints == ("gripper",)
    pos, _ = robot.arm_base_pose(robot.configuration(base=[1.0, 2.0, 0.0]))
    np.testing.assert_allclose(pos, [1.06, 2.0, 0.12], atol=1e-12)
    assert robot.base is not None and robot.base.footprint_polygon is not None
    assert robot.base.swing_radius == pytest.approx(math.hypot(0.15, 0.125))


@pytest.mark.parametrize("name", SHIPPED)
def test_control_coordinates_round_trip_through_pinocchio(name: str) -> None:
    robot = load_robot(name)

    @settings(max_examples=30)
    @given(st.lists(st.floats(-1.0, 1.0), min_size=robot.nq, max_size=robot.nq))
    def check(fractions: list[float]) -> None:
        lower = np.where(np.isfinite(robot.lower), robot.lower, -10.0)
        upper = np.where(np.isfinite(robot.upper), robot.upper, 10.0)
        q = (lower + upper) / 2 + np.array(fractions) * (upper - lower) / 2
        q[2] = np.clip(q[2], -3.0, 3.0)  # θ comes back in (−π, π]
        q_pin = robot.to_pinocchio(q)
        assert q_pin.shape == (robot.pinocchio_model.nq,)
        back = robot.from_pinocchio(q_pin)
        if robot.gripper is not None and not robot.gripper.joints:
            back[robot.gripper.indices[0]] = q[robot.gripper.indices[0]]  # no joint to carry it
        np.testing.assert_allclose(back, q, atol=1e-12)

    check()


def test_dofs_accept_names_and_indices() -> None:
    robot = load_robot("pioneer2_edubot")
    assert robot.dofs("Base").tolist() == [0, 1, 2]
    assert robot.dofs(("Base", "Manip")).tolist() == list(range(8))
    assert robot.dofs([4, 5]).tolist() == [4, 5]
    assert robot.dofs(None).tolist() == list(range(9))
    with pytest.raises(BindingError) as err:
        robot.dofs("Arm")
    assert "Manip" in err.value.diagnostics[0].choices
    with pytest.raises(ValueError, match="control indices"):
        robot.dofs([9])
    with pytest.raises(ValueError, match="9 control coordinates"):
        robot.jacobian(np.zeros(8))


def test_unknown_names_offer_choices() -> None:
    robot = load_robot("tiago")
    with pytest.raises(BindingError) as err:
        robot.frame_id("arm_7_lnk")
    assert "arm_7_link" in err.value.diagnostics[0].choices
    with pytest.raises(UsageError) as err2:
        robot_path("tiagoo")
    assert err2.value.diagnostics[0].choices == (
        "panda_rover",
        "pioneer2_edubot",
        "so100_rover",
        "tiago",
    )
    with pytest.raises(CbdslIOError):
        robot_path("no/such/robot.toml")


def test_a_robot_file_can_be_named_by_path() -> None:
    path = data_dir("robots") / "pioneer2_edubot.toml"
    robot = load_robot(str(path))
    assert isinstance(robot, RobotModel) and robot.name == "pioneer2_edubot"
    assert load_robot(str(path)) is robot  # cached


def test_example_robot_data_is_found_locally() -> None:
    root = erd_dir()
    assert root is not None and (root / "tiago_description").is_dir()
