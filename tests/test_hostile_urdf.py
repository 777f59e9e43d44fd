"""Hostile URDFs: a tree that is not a tree, entities, and mesh paths out of the data folder
are refused at their line in the URDF, before Pinocchio reads it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cbdsl.errors import CbdslIOError, RobotFileError
from cbdsl.paths import data_dir
from cbdsl.robot import RobotModel, robot_names
from cbdsl.robot.builder import build_robot
from cbdsl.robot.urdf_tree import check_tree, read_tree, resolve_mesh

URDF = (data_dir("robots") / "pioneer2_edubot.urdf").read_text(encoding="utf-8")
ROBOT = (data_dir("robots") / "pioneer2_edubot.toml").read_text(encoding="utf-8")


def build(tmp_path: Path, urdf: str) -> RobotModel:
    (tmp_path / "pioneer2_edubot.urdf").write_text(urdf, encoding="utf-8")
    (tmp_path / "r.toml").write_text(ROBOT, encoding="utf-8")
    return build_robot(tmp_path / "r.toml")


def refused(tmp_path: Path, urdf: str, fragment: str) -> str:
    """The error's message; it must sit in the URDF at the line holding ``fragment``."""
    with pytest.raises(RobotFileError) as info:
        build(tmp_path, urdf)
    d = info.value.diagnostics[0]
    assert d.span is not None and d.span.file == str(tmp_path / "pioneer2_edubot.urdf")
    line = next(i for i, text in enumerate(urdf.splitlines(), 1) if fragment in text)
    assert d.span.line == line, (d.span, d.message)
    return d.message


def joint(name: str) -> str:
    return re.search(rf'<joint name="{name}".*?</joint>', URDF, re.S).group()


def test_a_joint_loop_is_refused_at_a_joint_of_the_loop(tmp_path: Path) -> None:
    j = joint("theta1")
    looped = URDF.replace(j, j.replace('<parent link="manip_base"/>', '<parent link="joint3"/>'))
    message = refused(tmp_path, looped, '<joint name="theta3"')
    assert "loop" in message and "its own ancestor" in message


def test_a_link_that_is_its_own_parent_is_a_loop(tmp_path: Path) -> None:
    extra = '<joint name="self" type="fixed"><parent link="joint2"/><child link="joint2"/></joint>'
    text = URDF.replace("</robot>", extra + "\n</robot>")
    assert "two parents" in refused(tmp_path, text, '<joint name="self"')


def test_a_child_with_two_parents_is_refused_at_the_second_joint(tmp_path: Path) -> None:
    extra = '<joint name="extra" type="fixed"><parent link="base"/><child link="joint2"/></joint>'
    text = URDF.replace("</robot>", extra + "\n</robot>")
    message = refused(tmp_path, text, '<joint name="extra"')
    assert "link 'joint2' has two parents" in message and "'theta2'" in message


def test_a_joint_naming_an_unknown_link_is_refused(tmp_path: Path) -> None:
    text = URDF.replace('<child link="joint1"/>', '<child link="nowhere"/>')
    assert "'nowhere', which is not declared" in refused(tmp_path, text, '<joint name="theta1"')


def test_two_roots_are_refused(tmp_path: Path) -> None:
    text = URDF.replace("</robot>", '<link name="floating_away"/>\n</robot>')
    assert "both have no parent" in refused(tmp_path, text, '<link name="floating_away"')


def test_entities_are_never_expanded(tmp_path: Path) -> None:
    laughs = '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]>\n'
    assert "DOCTYPE" in refused(tmp_path, laughs + URDF, "<!DOCTYPE")


def test_malformed_xml_is_located(tmp_path: Path) -> None:
    text = URDF.replace('<joint name="theta2"', '<joint name="theta2" <', 1)
    assert "malformed URDF XML" in refused(tmp_path, text, '<joint name="theta2"')


@pytest.mark.parametrize(
    "mesh", ["package://../../../etc/passwd", "/etc/passwd", "file:///etc/shadow", "../../x.stl"]
)
def test_mesh_paths_cannot_leave_the_data_folder(tmp_path: Path, mesh: str) -> None:
    node = f'<link name="m"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>'
    node += '<joint name="mj" type="fixed"><parent link="base"/><child link="m"/></joint>'
    text = URDF.replace("</robot>", node + "\n</robot>")
    assert "outside the robot's data folder" in refused(tmp_path, text, '<link name="m">')


def test_package_paths_resolve_inside_the_data_folder(tmp_path: Path) -> None:
    share = tmp_path / "share"
    data = share / "example-robot-data"
    urdf = data / "robots" / "x_description" / "x.urdf"
    inside = "package://example-robot-data/robots/x_description/meshes/a.stl"
    assert resolve_mesh(inside, urdf, data, share) == (data / "robots/x_description/meshes/a.stl")
    assert resolve_mesh("package://other/a.stl", urdf, data, share) is None
    assert resolve_mesh("../meshes/a.stl", urdf, data, share) is not None


def test_a_urdf_that_is_no_regular_file_is_refused(tmp_path: Path) -> None:
    import os

    (tmp_path / "r.toml").write_text(ROBOT, encoding="utf-8")
    os.mkfifo(tmp_path / "pioneer2_edubot.urdf")
    with pytest.raises((RobotFileError, CbdslIOError)):
        build_robot(tmp_path / "r.toml")


def test_the_shipped_urdfs_are_trees() -> None:
    for name in robot_names():
        robot = build_robot(data_dir("robots") / f"{name}.toml")
        assert robot.nq > 0
    tree = read_tree(URDF, "pioneer2_edubot.urdf")
    check_tree(tree)
    assert len(tree.joints) == URDF.count("<joint ")
