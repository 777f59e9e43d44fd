"""The robot file format's less common corners: subset resources, fixed arms, footprints."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.errors import RobotFileError
from cbdsl.geometry.polygon import polygon_problem
from cbdsl.paths import data_dir
from cbdsl.robot.builder import build_robot
from cbdsl.robot.description import BaseSpec
from cbdsl.robot.suggest import MAX_LISTED, choices_for

ARM_ONLY = """\
name = "edubot_arm"

[model]
urdf = "arm.urdf"

[resources.Manip]
joints = ["theta1", "theta2", "theta3", "theta4", "theta5"]
grid = { cells = [8, 8, 8, 8, 4] }

[resources.Wrist]
kind = "arm"
joints = ["theta4", "theta5"]
grid = { cells = [16, 8], lower = [0.5, 0.0], upper = [2.5, 3.0] }
"""


def write(tmp_path: Path, text: str) -> Path:
    shutil.copy(data_dir("robots") / "pioneer2_edubot.urdf", tmp_path / "arm.urdf")
    path = tmp_path / "robot.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_fixed_arm_with_a_subset_resource(tmp_path: Path) -> None:
    robot = build_robot(write(tmp_path, ARM_ONLY))
    assert robot.base is None and robot.base_resource is None and robot.gripper is None
    assert robot.coordinate_names == ("theta1", "theta2", "theta3", "theta4", "theta5")
    wrist = robot.resource("Wrist")
    assert wrist.indices == (3, 4) and wrist.ee == "ee" and wrist.base_frame == "manip_base"
    assert wrist.grid_spec().lower == (0.5, 0.0) and wrist.grid_spec().cells == (16, 8)
    # without a planar root the URDF's base link is the world
    q = robot.neutral
    pos, _ = robot.frame_pose(q, "manip_base")
    np.testing.assert_allclose(pos, [0.125, 0.0, 0.1195], atol=1e-12)
    J = robot.jacobian(q, "ee", "Wrist")
    assert J.shape == (6, 2)
    np.testing.assert_allclose(J, robot.jacobian(q, "ee")[:, 3:5], atol=1e-12)
    w, grad = robot.manipulability_gradient(q, "ee", "Wrist")  # 3×2: √det(JᵀJ)
    s = np.linalg.svd(J[:3], compute_uv=False)
    assert w == pytest.approx(float(np.prod(s)), rel=1e-9) and grad.shape == (2,)


def test_a_subset_resource_must_use_manip_joints(tmp_path: Path) -> None:
    text = ARM_ONLY.replace('joints = ["theta4", "theta5"]', 'joints = ["theta4", "ee_fixed"]')
    with pytest.raises(RobotFileError) as err:
        build_robot(write(tmp_path, text))
    assert "unknown joint 'ee_fixed'" in str(err.value)


def test_an_unknown_resource_needs_a_kind(tmp_path: Path) -> None:
    text = ARM_ONLY.replace('kind = "arm"\n', "")
    with pytest.raises(RobotFileError) as err:
        build_robot(write(tmp_path, text))
    assert "resources.Wrist.kind: only the resources named Base" in str(err.value)
    assert err.value.span is not None and err.value.span.line == 10  # [resources.Wrist]


def test_a_mount_needs_a_base(tmp_path: Path) -> None:
    text = ARM_ONLY.replace('urdf = "arm.urdf"', 'urdf = "arm.urdf"\nmount = { xyz = [0, 0, 0.1] }')
    with pytest.raises(RobotFileError) as err:
        build_robot(write(tmp_path, text))
    assert "declare the [base] table" in str(err.value)


def test_an_arm_mounted_on_a_declared_base(tmp_path: Path) -> None:
    """Composition with a base frame of our own name; the arm URDF's frames keep theirs."""
    text = (data_dir("robots") / "so100_rover.toml").read_text(encoding="utf-8")
    text = text.replace('[resources.Base]\nframe = "base"', '[resources.Base]\nframe = "chassis"')
    path = tmp_path / "rover.toml"
    path.write_text(text, encoding="utf-8")
    robot = build_robot(path)
    assert robot.renamed_frames == {}
    assert {"chassis", "base", "manip_base"} <= set(robot.frame_names)
    q = robot.configuration(base=[1.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(robot.frame_position(q, "manip_base"), [1.0, 0.06, 0.12], atol=1e-12)


_coord = st.floats(-1.0, 1.0, allow_nan=False)


@given(st.lists(st.tuples(_coord, _coord), min_size=3, max_size=8), st.booleans())
def test_footprint_polygons_come_out_counter_clockwise(points: list, flip: bool) -> None:
    poly = tuple(points[::-1] if flip else points)
    area = sum(
        x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1], strict=True)
    )
    base = dict(
        type="holonomic",
        height=0.2,
        mass=1.0,
        max_linear_velocity=1.0,
        max_linear_acceleration=1.0,
        max_angular_velocity=1.0,
        max_angular_acceleration=1.0,
    )
    if abs(area) / 2 < 1e-12:
        with pytest.raises(ValueError, match="no area"):
            BaseSpec(footprint=poly, **base)
        return
    if polygon_problem(poly):  # a footprint must be a simple polygon
        with pytest.raises(ValueError, match="footprint"):
            BaseSpec(footprint=poly, **base)
        return
    spec = BaseSpec(footprint=poly, **base)
    ccw = spec.footprint_polygon
    assert ccw is not None
    assert (
        sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(ccw, ccw[1:] + ccw[:1], strict=True))
        > 0
    )
    assert spec.swing_radius == pytest.approx(max(math.hypot(x, y) for x, y in poly))


@given(
    st.lists(st.text("abcdefgh_", min_size=1, max_size=8), min_size=1, max_size=40, unique=True),
    st.text("abcdefgh_", min_size=1, max_size=8),
)
def test_choices_are_valid_names_and_few(valid: list[str], name: str) -> None:
    got = choices_for(name, valid)
    assert got and set(got) <= set(valid)
    assert len(got) <= max(MAX_LISTED, 5)
    if len(valid) <= MAX_LISTED:
        assert got == tuple(valid)
    elif name in valid:
        assert name in got
