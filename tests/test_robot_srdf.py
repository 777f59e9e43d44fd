"""Postures from a robot's SRDF: group states are posture targets any world can use by name.

The Panda's SRDF (example-robot-data) names one group state, ``default``, and 35
pairs of links that need no collision check. The world's own postures override.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import pytest

from cbdsl.errors import BindingError, CheckError, RobotFileError
from cbdsl.robot.description import load_description
from cbdsl.robot.srdf import arm_postures, read_srdf, robot_srdf

DATA = Path(__file__).parent / "data"
ROBOTS = Path(__file__).parents[1] / "robots"
PANDA = ROBOTS / "panda_rover.toml"
SHELF = DATA / "panda_shelf.toml"
#: panda.srdf's ``default``: the arm's seven joints [rad]
DEFAULT = (0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398)


def policy(tmp_path: Path, robot: Path, world: Path, main: str) -> Path:
    path = tmp_path / "p.cb"
    path.write_text(f'robot "{robot}"\nworld "{world}"\n\nmain = {main}\n', encoding="utf-8")
    return path


def test_the_pandas_srdf_is_read() -> None:
    srdf = robot_srdf(load_description(PANDA))
    assert srdf is not None
    assert list(srdf.group_states) == ["default"]
    assert len(srdf.disabled_collisions) == 35
    joints = [f"panda_joint{i}" for i in range(1, 8)]
    assert arm_postures(srdf, joints) == {"default": DEFAULT}
    assert arm_postures(srdf, [*joints, "elbow"]) == {}  # another group's state
    pair = srdf.disabled_collisions[0]
    assert (pair.link1, pair.link2, pair.reason) == ("panda_hand", "panda_leftfinger", "Adjacent")


def test_a_world_without_it_uses_the_srdf_posture(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    loaded = load_policy(str(policy(tmp_path, PANDA, SHELF, "H^<Manip>φ(default)")))
    world = loaded.bound.world_model
    assert "default" not in SHELF.read_text(encoding="utf-8")
    assert world.target("default").joints() == pytest.approx(DEFAULT)
    span = world.span_of("targets", "default", "joints_deg")
    assert span is not None and span.file.endswith("panda.srdf") and span.line == 22


def test_the_worlds_posture_of_that_name_wins(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    world = tmp_path / "w.toml"
    world.write_text(
        SHELF.read_text(encoding="utf-8")
        + "\n[targets.default]\njoints_deg = [10.0, -45.0, 0.0, -135.0, 0.0, 90.0, 45.0]\n",
        encoding="utf-8",
    )
    loaded = load_policy(str(policy(tmp_path, PANDA, world, "H^<Manip>φ(default)")))
    assert loaded.bound.world_model.target("default").joints()[0] == pytest.approx(
        math.radians(10.0)
    )


def test_a_name_no_one_defines_lists_the_srdfs_too(tmp_path: Path) -> None:
    from cbdsl.running import load_policy

    with pytest.raises((BindingError, CheckError)) as info:
        load_policy(str(policy(tmp_path, PANDA, SHELF, "H^<Manip>φ(defualt)")))
    d = info.value.diagnostics[0]
    assert "default" in d.choices or "default" in (d.hint or "")


def thesis_with_srdf(tmp_path: Path, srdf: str) -> Path:
    for name in ("pioneer2_edubot.toml", "pioneer2_edubot.urdf"):
        shutil.copy(ROBOTS / name, tmp_path / name)
    robot = tmp_path / "pioneer2_edubot.toml"
    text = robot.read_text(encoding="utf-8").replace(
        'urdf = "pioneer2_edubot.urdf"', 'urdf = "pioneer2_edubot.urdf"\nsrdf = "edubot.srdf"'
    )
    robot.write_text(text, encoding="utf-8")
    (tmp_path / "edubot.srdf").write_text(srdf, encoding="utf-8")
    return robot


def state(name: str, values: dict[str, float]) -> str:
    joints = "".join(f'<joint name="{j}" value="{v}"/>\n' for j, v in values.items())
    return f'<group_state name="{name}" group="arm">\n{joints}</group_state>\n'


def test_a_urdf_robots_srdf_lies_beside_its_file(tmp_path: Path) -> None:
    from cbdsl.robot import load_robot

    upright = {f"theta{i}": math.radians(90.0) for i in range(1, 6)}
    robot = thesis_with_srdf(tmp_path, f"<robot name='e'>\n{state('upright', upright)}</robot>")
    srdf = robot_srdf(load_description(robot))
    assert srdf is not None and list(srdf.group_states) == ["upright"]
    load_robot(str(robot))  # every joint it names is the URDF's


def test_a_joint_the_urdf_lacks_is_refused_at_the_srdf_line(tmp_path: Path) -> None:
    from cbdsl.robot import load_robot

    robot = thesis_with_srdf(
        tmp_path, f"<robot name='e'>\n<group name='arm'/>\n{state('x', {'theta9': 0.0})}</robot>"
    )
    with pytest.raises(RobotFileError) as info:
        load_robot(str(robot))
    d = info.value.diagnostics[0]
    assert d.span is not None and d.span.file.endswith("edubot.srdf") and d.span.line == 3
    assert "no joint 'theta9'" in d.message


def test_a_missing_srdf_is_refused_at_its_key(tmp_path: Path) -> None:
    robot = thesis_with_srdf(tmp_path, "<robot/>")
    (tmp_path / "edubot.srdf").unlink()
    with pytest.raises(RobotFileError) as info:
        load_description(robot)
    d = info.value.diagnostics[0]
    assert "no such SRDF file" in d.message
    assert d.span is not None and d.span.line == 9


@pytest.mark.parametrize(
    ("text", "says", "line"),
    [
        ("<!DOCTYPE r [<!ENTITY a 'b'>]>\n<robot/>", "DOCTYPE", 1),
        ("<robot>\n<group_state name='a'>\n<joint name='j' value='x'/>", "not a finite", 3),
        ("<robot>\n<group_state name='a'/>\n<group_state name='a'/>\n</robot>", "twice", 3),
        ("<robot>\n<disable_collisions link1='a'/>\n</robot>", "link1 and link2", 2),
        ("<robot>\n<group_state>\n", "needs a name", 2),
        ("<robot>\n<unclosed>\n</robot>", "malformed SRDF XML", 3),
        ("<group/>", "root element is <robot>", 1),
    ],
)
def test_a_bad_srdf_is_refused_at_its_line(text: str, says: str, line: int) -> None:
    with pytest.raises(RobotFileError) as info:
        read_srdf(text, "x.srdf")
    d = info.value.diagnostics[0]
    assert says in d.message
    assert d.span is not None and (d.span.file, d.span.line) == ("x.srdf", line)


def test_robot_show_names_the_srdf_postures_and_the_voxel_map(capsys) -> None:
    from cbdsl.cli.app import main

    assert main(["robot", "show", "panda_rover"]) == 0
    out = capsys.readouterr().out
    assert "postures (usable in every world): default" in out
    assert "35 disabled collision pairs" in out
    assert "voxel map: sized from the arm's reach" in out


@pytest.mark.parametrize("srdf", ["/etc/passwd", "../../../../etc/passwd", "~/x.srdf"])
def test_an_srdf_path_cannot_leave_its_folder(tmp_path: Path, srdf: str) -> None:
    robot = thesis_with_srdf(tmp_path, "<robot/>")
    text = robot.read_text(encoding="utf-8").replace('"edubot.srdf"', f'"{srdf}"')
    robot.write_text(text, encoding="utf-8")
    with pytest.raises(RobotFileError) as info:
        load_description(robot)
    d = info.value.diagnostics[0]
    assert d.span is not None and d.span.line == 9
    assert "absolute path" in d.message or "leads out of" in d.message


def test_an_erd_srdf_path_cannot_leave_example_robot_data(tmp_path: Path) -> None:
    robot = tmp_path / "p.toml"
    text = PANDA.read_text(encoding="utf-8").replace(
        '"panda_description/srdf/panda.srdf"', '"../../../../../../etc/passwd"'
    )
    robot.write_text(text, encoding="utf-8")
    with pytest.raises(RobotFileError) as info:
        load_description(robot)
    assert "leads out of" in info.value.diagnostics[0].message


def test_an_srdf_with_too_many_entries_is_refused() -> None:
    from cbdsl.robot.srdf import MAX_ENTRIES

    pairs = "<disable_collisions link1='a' link2='b'/>\n" * (MAX_ENTRIES + 2)
    with pytest.raises(RobotFileError) as info:
        read_srdf(f"<robot>\n{pairs}</robot>", "x.srdf")
    d = info.value.diagnostics[0]
    assert f"more than {MAX_ENTRIES:,}" in d.message
    assert d.span is not None and d.span.line == MAX_ENTRIES + 3
