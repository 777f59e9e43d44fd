"""Bad robot files fail with clear errors placed at their keys, with the valid choices."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cbdsl.errors import CbdslError, RobotFileError
from cbdsl.paths import data_dir
from cbdsl.robot.builder import build_robot

GOOD = """\
name = "tester"

[model]
urdf = "arm.urdf"

[base]
type = "differential"
footprint_radius = 0.26
height = 0.215
wheel_base = 0.33
mass = 10.0
max_linear_velocity = 0.75
max_linear_acceleration = 0.3
max_angular_velocity = 1.7
max_angular_acceleration = 1.7

[resources.Base]
grid = { cells = [49, 49] }

[resources.Manip]
joints = ["theta1", "theta2", "theta3", "theta4", "theta5"]
base_frame = "manip_base"
grid = { cells = [32, 16, 16, 16, 8] }

[[resources.Manip.links]]
from = "joint1"
to = "joint2"
radius = 0.03

[resources.Gripper]
opening = [0.0, 0.05]
speed = 0.05
"""


def write(tmp_path: Path, text: str) -> Path:
    shutil.copy(data_dir("robots") / "pioneer2_edubot.urdf", tmp_path / "arm.urdf")
    path = tmp_path / "tester.toml"
    path.write_text(text, encoding="utf-8")
    return path


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), start=1) if fragment in line)


def fails(tmp_path: Path, text: str) -> RobotFileError:
    path = write(tmp_path, text)
    with pytest.raises(RobotFileError) as err:
        build_robot(path)
    return err.value


def test_the_template_is_good(tmp_path: Path) -> None:
    robot = build_robot(write(tmp_path, GOOD))
    assert robot.nq == 9 and robot.manip.ee == "ee"


def test_missing_urdf(tmp_path: Path) -> None:
    text = GOOD.replace('urdf = "arm.urdf"', 'urdf = "missing.urdf"')
    err = fails(tmp_path, text)
    assert "no such URDF file" in str(err) and "missing.urdf" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "missing.urdf")


def test_malformed_urdf_reports_urdfdoms_reason_without_leaking_stderr(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    path = write(tmp_path, GOOD)
    (tmp_path / "arm.urdf").write_text(
        "<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='b'/></joint></robot>"
    )
    with pytest.raises(RobotFileError) as err:
        build_robot(path)
    assert "cannot read the URDF" in str(err.value)
    assert "does not specify limits" in str(err.value)
    assert err.value.span is not None and err.value.span.line == 4
    assert "Error:" not in capfd.readouterr().err


def test_unknown_joint_lists_the_valid_ones(tmp_path: Path) -> None:
    text = GOOD.replace('"theta3", "theta4"', '"theta_3", "theta4"')
    err = fails(tmp_path, text)
    assert "unknown joint 'theta_3'" in str(err)
    assert err.diagnostics[0].choices == ("theta1", "theta2", "theta3", "theta4", "theta5")
    assert err.span is not None and err.span.line == line_of(text, "joints = ")


def test_unknown_frame_lists_the_closest(tmp_path: Path) -> None:
    text = GOOD.replace('from = "joint1"', 'from = "jiont1"')
    err = fails(tmp_path, text)
    assert "unknown frame 'jiont1'" in str(err)
    assert "joint1" in err.diagnostics[0].choices
    assert err.span is not None and err.span.line == line_of(text, 'from = "jiont1"')


def test_unknown_end_effector(tmp_path: Path) -> None:
    text = GOOD.replace('base_frame = "manip_base"', 'base_frame = "manip_base"\nee = "tip"')
    err = fails(tmp_path, text)
    assert "unknown end-effector frame 'tip'" in str(err)
    assert err.span is not None and err.span.line == line_of(text, 'ee = "tip"')


def test_inverted_joint_limits(tmp_path: Path) -> None:
    text = GOOD.replace(
        'base_frame = "manip_base"',
        'base_frame = "manip_base"\nlimits = [[0, 3], [2, 1], [0, 3], [0, 3], [0, 3]]',
    )
    err = fails(tmp_path, text)
    assert "lower (2) must be below upper (1)" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "limits = ")


def test_inverted_gripper_opening(tmp_path: Path) -> None:
    text = GOOD.replace("opening = [0.0, 0.05]", "opening = [0.05, 0.0]")
    err = fails(tmp_path, text)
    assert "opening is [closed, open]" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "opening = ")


def test_missing_manip_resource(tmp_path: Path) -> None:
    start = GOOD.index("[resources.Manip]")
    stop = GOOD.index("[resources.Gripper]")
    err = fails(tmp_path, GOOD[:start] + GOOD[stop:])
    assert "missing required resource Manip" in str(err)


def test_missing_base_resource(tmp_path: Path) -> None:
    text = GOOD.replace("[resources.Base]\ngrid = { cells = [49, 49] }\n", "")
    err = fails(tmp_path, text)
    assert "missing required resource Base" in str(err)


def test_grid_with_the_wrong_number_of_dimensions(tmp_path: Path) -> None:
    text = GOOD.replace("cells = [32, 16, 16, 16, 8]", "cells = [32, 16, 16, 16]")
    err = fails(tmp_path, text)
    assert "one cell count per joint (5), not 4" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "cells = [32")


def test_grid_with_too_few_cells(tmp_path: Path) -> None:
    text = GOOD.replace("cells = [32, 16, 16, 16, 8]", "cells = [32, 16, 1, 16, 8]")
    err = fails(tmp_path, text)
    assert "greater than or equal to 2" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "cells = [32")


def test_base_grid_takes_no_ranges(tmp_path: Path) -> None:
    text = GOOD.replace(
        "grid = { cells = [49, 49] }",
        "grid = { cells = [49, 49], lower = [0, 0], upper = [10, 10] }",
    )
    err = fails(tmp_path, text)
    assert "ranges come from the world's bounds" in str(err)


def test_gripper_has_no_grid(tmp_path: Path) -> None:
    text = GOOD.replace("speed = 0.05", "speed = 0.05\ngrid = { cells = [4] }")
    err = fails(tmp_path, text)
    assert "the gripper has no C-space grid" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "cells = [4]")


def test_bad_base_type_lists_the_choices(tmp_path: Path) -> None:
    text = GOOD.replace('type = "differential"', 'type = "tracked"')
    err = fails(tmp_path, text)
    assert err.diagnostics[0].choices == ("differential", "holonomic")
    assert err.span is not None and err.span.line == line_of(text, 'type = "tracked"')


def test_wrong_value_type(tmp_path: Path) -> None:
    text = GOOD.replace("mass = 10.0", 'mass = "heavy"')
    err = fails(tmp_path, text)
    assert "base.mass" in str(err) and err.span is not None
    assert err.span.line == line_of(text, "mass = ")


def test_key_of_another_kind_of_resource(tmp_path: Path) -> None:
    text = GOOD.replace("speed = 0.05", 'speed = 0.05\njoints = ["theta5"]')
    err = fails(tmp_path, text)
    assert "a gripper resource takes no 'joints'" in str(err)


def test_joints_out_of_chain_order(tmp_path: Path) -> None:
    text = GOOD.replace('"theta1", "theta2"', '"theta2", "theta1"')
    err = fails(tmp_path, text)
    assert "base to tip" in str(err)


def test_gripper_joint_taken_from_the_arm(tmp_path: Path) -> None:
    text = GOOD.replace("speed = 0.05", 'speed = 0.05\njoint = "theta5"\njoint_positions = [0, 1]')
    err = fails(tmp_path, text)
    assert "'theta5' is an arm joint" in str(err)
    assert err.span is not None and err.span.line == line_of(text, 'joint = "theta5"')


def test_neutral_outside_the_limits(tmp_path: Path) -> None:
    text = GOOD.replace(
        'base_frame = "manip_base"', 'base_frame = "manip_base"\nneutral = [0, 0, 4, 0, 0]'
    )
    err = fails(tmp_path, text)
    assert "neutral 4 lies outside" in str(err)
    assert err.span is not None and err.span.line == line_of(text, "neutral = ")


def test_locked_joint_problems(tmp_path: Path) -> None:
    text = GOOD.replace('urdf = "arm.urdf"', 'urdf = "arm.urdf"\nlocked = { wheel = 0.0 }')
    assert "unknown joint 'wheel'" in str(fails(tmp_path, text))
    text = GOOD.replace('urdf = "arm.urdf"', 'urdf = "arm.urdf"\nlocked = { theta1 = 0.0 }')
    assert "controlled by a resource" in str(fails(tmp_path, text))


def test_both_or_neither_model_source(tmp_path: Path) -> None:
    text = GOOD.replace(
        'urdf = "arm.urdf"', 'urdf = "arm.urdf"\nerd = "so_arm_description/urdf/so100.urdf"'
    )
    assert "exactly one kinematic model" in str(fails(tmp_path, text))
    text = GOOD.replace('urdf = "arm.urdf"', 'erd = "no_such_description/robot.urdf"')
    assert "example-robot-data has no" in str(fails(tmp_path, text))


def test_malformed_toml(tmp_path: Path) -> None:
    err = fails(tmp_path, GOOD.replace("mass = 10.0", "mass = = 10.0"))
    assert "malformed TOML" in str(err) and err.span is not None


def test_a_link_frame_that_moves_with_the_gripper(tmp_path: Path) -> None:
    """SO-100's moving jaw hangs on the gripper joint, not on the arm alone."""
    text = (data_dir("robots") / "so100_rover.toml").read_text(encoding="utf-8")
    text = text.replace('from = "wrist"\nto = "ee"', 'from = "wrist"\nto = "jaw"')
    path = tmp_path / "rover.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(RobotFileError) as err:
        build_robot(path)
    assert "does not move with the arm's joints only" in str(err.value)
    assert err.value.span is not None and err.value.span.line == line_of(text, 'to = "jaw"')


def test_errors_render_with_file_line_and_caret(tmp_path: Path) -> None:
    text = GOOD.replace('type = "differential"', 'type = "tracked"')
    err = fails(tmp_path, text)
    rendered = err.render()
    assert f"tester.toml:{line_of(text, 'tracked')}:1: error:" in rendered
    assert 'type = "tracked"' in rendered and "^" in rendered
    assert "valid choices: differential, holonomic" in rendered


_VALUES = ["-1", "0", "1e9", '"x"', "[]", "[1, 2]", "true", "{}", '"theta9"', '["joint1"]', "0.5"]


@settings(max_examples=80, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.lists(st.tuples(st.integers(0, 200), st.sampled_from(_VALUES), st.booleans()), max_size=3)
)
def test_mangled_files_fail_cleanly(tmp_path: Path, edits: list[tuple[int, str, bool]]) -> None:
    """Whatever a file says, the build gives a model or a CbdslError, never anything else."""
    lines = GOOD.splitlines()
    for where, value, delete in edits:
        i = where % len(lines)
        if delete:
            del lines[i]
        elif "=" in lines[i]:
            lines[i] = lines[i].split("=", 1)[0] + "= " + value
    path = write(tmp_path, "\n".join(lines) + "\n")
    try:
        build_robot(path)
    except CbdslError as err:
        assert err.render()
