"""The arm tables' disk cache: loaded when valid, never stale, rebuilt when broken."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cbdsl.cspace import ArmLookup, VoxelGrid
from cbdsl.cspace.arm_cache import table_folder
from cbdsl.fields.grid import GridSpec
from cbdsl.paths import data_dir
from cbdsl.robot import RobotModel, load_robot
from cbdsl.robot.builder import build_robot

COARSE = GridSpec(cells=(8, 4, 4, 4, 2), lower=(0.0,) * 5, upper=(math.pi,) * 5)


@pytest.fixture(autouse=True)
def _private_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("CBDSL_CACHE_DIR", str(tmp_path / "cache"))


def same_tables(a: ArmLookup, b: ArmLookup) -> bool:
    return (
        np.array_equal(a.point_table, b.point_table)
        and np.array_equal(a.ee_voxel, b.ee_voxel)
        and np.array_equal(a.cell_reach, b.cell_reach)
    )


def copied_robot(tmp_path: Path, edit_toml=None, edit_urdf=None) -> RobotModel:
    src = data_dir("robots")
    folder = tmp_path / f"robot{len(list(tmp_path.glob('robot*')))}"
    folder.mkdir()
    toml = (src / "pioneer2_edubot.toml").read_text(encoding="utf-8")
    urdf = (src / "pioneer2_edubot.urdf").read_text(encoding="utf-8")
    (folder / "pioneer2_edubot.toml").write_text(edit_toml(toml) if edit_toml else toml)
    (folder / "pioneer2_edubot.urdf").write_text(edit_urdf(urdf) if edit_urdf else urdf)
    return build_robot(folder / "pioneer2_edubot.toml")


def test_a_second_build_loads_the_first_from_disk(tmp_path: Path) -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    assert not first.loaded and first.cached
    assert (tmp_path / "cache" / "armlut" / first.key / "meta.json").is_file()
    second = ArmLookup.build(robot, COARSE)
    assert second.loaded and second.key == first.key
    assert isinstance(second.point_table, np.memmap)
    assert same_tables(first, second)
    assert not ArmLookup.build(robot, COARSE, cache=False).loaded


def test_an_explicit_cache_folder_is_used(tmp_path: Path) -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE, cache=tmp_path / "elsewhere")
    assert (tmp_path / "elsewhere" / "armlut" / first.key).is_dir()
    assert ArmLookup.build(robot, COARSE, cache=tmp_path / "elsewhere").loaded
    assert not ArmLookup.build(robot, COARSE).loaded  # the default folder is another


def test_a_different_grid_gets_a_different_key() -> None:
    robot = load_robot("pioneer2_edubot")
    a = ArmLookup.build(robot, COARSE)
    finer = GridSpec(cells=(8, 4, 4, 4, 3), lower=COARSE.lower, upper=COARSE.upper)
    narrower = GridSpec(cells=COARSE.cells, lower=COARSE.lower, upper=(math.pi,) * 4 + (3.0,))
    for grid in (finer, narrower):
        b = ArmLookup.build(robot, grid)
        assert b.key != a.key and not b.loaded
    c = ArmLookup.build(robot, COARSE, VoxelGrid(cells=(48, 48, 48), cell_size=0.02))
    assert c.key != a.key and not c.loaded


def test_a_changed_robot_never_meets_a_stale_table(tmp_path: Path) -> None:
    base = copied_robot(tmp_path)
    a = ArmLookup.build(base, COARSE)
    assert ArmLookup.build(copied_robot(tmp_path), COARSE).loaded  # same content, same key
    # a different link radius (the model's link geometry)
    thicker = copied_robot(
        tmp_path, edit_toml=lambda t: t.replace("radius = 0.015", "radius = 0.016")
    )
    b = ArmLookup.build(thicker, COARSE)
    assert b.key != a.key and not b.loaded
    # a different kinematic offset in the URDF (the forearm 1 mm longer)
    longer = copied_robot(
        tmp_path, edit_urdf=lambda u: u.replace('xyz="0.092 0 0"', 'xyz="0.093 0 0"')
    )
    c = ArmLookup.build(longer, COARSE)
    assert c.key not in (a.key, b.key) and not c.loaded
    assert not np.array_equal(c.point_table, a.point_table)
    # a URDF change that leaves the kinematics alone still changes the key
    commented = copied_robot(tmp_path, edit_urdf=lambda u: u + "\n<!-- edited -->\n")
    assert ArmLookup.build(commented, COARSE).key != a.key


def test_a_broken_table_is_rebuilt(tmp_path: Path) -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    folder = table_folder(first.key)
    assert folder is not None
    data = (folder / "point_table.npy").read_bytes()
    (folder / "point_table.npy").write_bytes(data[: len(data) // 2])
    again = ArmLookup.build(robot, COARSE)
    assert not again.loaded and same_tables(first, again)
    assert ArmLookup.build(robot, COARSE).loaded  # and stored whole again
    (folder / "meta.json").write_text("{not json")
    assert not ArmLookup.build(robot, COARSE).loaded


def test_an_unwritable_cache_is_no_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("CBDSL_CACHE_DIR", str(blocker / "cache"))
    robot = load_robot("pioneer2_edubot")
    lookup = ArmLookup.build(robot, COARSE)
    assert not lookup.loaded and lookup.point_table.shape == (6, COARSE.size, 3)
    assert lookup.fixed_obstacle_cells(0.0, 2.0).any()
    assert not ArmLookup.build(robot, COARSE).loaded


def test_fixed_obstacle_cells_are_kept_beside_the_table() -> None:
    robot = load_robot("pioneer2_edubot")
    first = ArmLookup.build(robot, COARSE)
    fixed = first.fixed_obstacle_cells(0.0, 2.0)
    folder = table_folder(first.key)
    assert folder is not None and len(list(folder.glob("fixed-*.npy"))) == 1
    second = ArmLookup.build(robot, COARSE)
    assert second.loaded
    assert np.array_equal(second.fixed_obstacle_cells(0.0, 2.0), fixed)
    other = second.fixed_obstacle_cells(0.0, 2.0, self_collision=False)
    assert len(list(folder.glob("fixed-*.npy"))) == 2 and other.sum() < fixed.sum()


def test_the_edited_strings_are_in_the_shipped_files() -> None:
    # the copies above edit these; without them the edits would change nothing
    src = data_dir("robots")
    assert "radius = 0.015" in (src / "pioneer2_edubot.toml").read_text(encoding="utf-8")
    assert 'xyz="0.092 0 0"' in (src / "pioneer2_edubot.urdf").read_text(encoding="utf-8")
