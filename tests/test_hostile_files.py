"""Hostile robot and world files: special files, scale attacks and numeric extremes are
refused at their key (or before reading), naming the limit."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cbdsl.datafile import MAX_DIGITS, MAX_FILE_BYTES, MAX_NESTING, read_data_text
from cbdsl.errors import CbdslIOError, RobotFileError, WorldFileError
from cbdsl.geometry.polygon import MAX_VERTICES, polygon_problem, segments_touch
from cbdsl.paths import data_dir
from cbdsl.robot.builder import build_robot
from cbdsl.robot.description import load_description
from cbdsl.robot.limits import MAX_BASE_GRID_CELLS
from cbdsl.world import load_world
from cbdsl.world.limits import MAX_TOLERANCE

WORLD = (data_dir("policies") / "worlds" / "experiment1.toml").read_text(encoding="utf-8")
ROBOT = (data_dir("robots") / "pioneer2_edubot.toml").read_text(encoding="utf-8")


def world_error(tmp_path: Path, text: str) -> WorldFileError:
    path = tmp_path / "w.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(WorldFileError) as info:
        load_world(path)
    return info.value


def robot_error(tmp_path: Path, text: str) -> RobotFileError:
    path = tmp_path / "r.toml"
    path.write_text(text, encoding="utf-8")
    (tmp_path / "pioneer2_edubot.urdf").write_bytes(
        (data_dir("robots") / "pioneer2_edubot.urdf").read_bytes()
    )
    with pytest.raises(RobotFileError) as info:
        load_description(path)
    return info.value


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


def located(err, text: str, fragment: str) -> str:
    """The first diagnostic's message; it must sit on the line that holds ``fragment``."""
    d = err.diagnostics[0]
    assert d.span is not None, d.message
    assert d.span.line == line_of(text, fragment), (d.span, d.message)
    return d.message


# -- before reading ----------------------------------------------------------------------


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "w.toml"
    os.mkfifo(fifo)
    with pytest.raises(CbdslIOError, match="not a regular file"):
        load_world(fifo)


def test_a_folder_is_refused(tmp_path: Path) -> None:
    with pytest.raises(CbdslIOError, match="is a folder, not a"):
        load_world(tmp_path / ".." / tmp_path.name)


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="needs /proc")
def test_proc_files_are_never_shown(tmp_path: Path) -> None:
    os.environ["CBDSL_SECRET_FOR_TEST"] = "s3cr3t-value"
    try:
        for load in (load_world, load_description):
            with pytest.raises(CbdslIOError) as info:
                load("/proc/self/environ")
            assert "s3cr3t" not in info.value.render()
            assert "holds more than its size" in str(info.value)
    finally:
        del os.environ["CBDSL_SECRET_FOR_TEST"]


def test_a_file_over_the_size_limit_is_refused_unread(tmp_path: Path) -> None:
    path = tmp_path / "w.toml"
    with path.open("wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(CbdslIOError, match="over the 2 MiB limit"):
        load_world(path)


@pytest.mark.parametrize(("data", "words"), [(b"a = 1\x00", "NUL byte"), (b"\xff\xfe", "UTF-8")])
def test_binary_files_are_refused(tmp_path: Path, data: bytes, words: str) -> None:
    path = tmp_path / "x.toml"
    path.write_bytes(data)
    with pytest.raises(CbdslIOError, match=words):
        read_data_text(path)


# -- limits the TOML reader would not keep -------------------------------------------------


@pytest.mark.parametrize("depth", [MAX_NESTING + 1, 5000])
def test_deep_nesting_is_a_located_error(tmp_path: Path, depth: int) -> None:
    text = WORLD + "\ndeep = " + "[" * depth + "]" * depth + "\n"
    err = world_error(tmp_path, text)
    assert f"nested more than {MAX_NESTING} deep" in located(err, text, "deep = ")


def test_deep_dotted_keys_are_a_located_error(tmp_path: Path) -> None:
    text = WORLD + "\n" + ".".join(["a"] * 3000) + " = 1\n"
    err = world_error(tmp_path, text)
    assert "nested more than" in located(err, text, "a.a.a")


@pytest.mark.parametrize("digits", [MAX_DIGITS + 1, 4301, 20_000])
def test_a_number_with_too_many_digits_is_a_located_error(tmp_path: Path, digits: int) -> None:
    text = WORLD.replace("gripper = 0.0", "gripper = 1" + "0" * (digits - 1))
    err = world_error(tmp_path, text)
    assert f"more than {MAX_DIGITS} digits" in located(err, text, "gripper = ")


def test_digits_inside_strings_and_comments_do_not_count(tmp_path: Path) -> None:
    text = WORLD.replace('description = "', 'description = "' + "9" * 500) + "# " + "1" * 500
    path = tmp_path / "w.toml"
    path.write_text(text, encoding="utf-8")
    assert load_world(path).description.startswith("9" * 500)


# -- numeric extremes, for every kind of number --------------------------------------------


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e308", "1e300"])
def test_an_absurd_line_tolerance_is_refused_at_its_key(tmp_path: Path, value: str) -> None:
    text = WORLD.replace("tolerance = 0.02", f"tolerance = {value}")
    message = located(world_error(tmp_path, text), text, "tolerance = ")
    assert "finite" in message or f"{MAX_TOLERANCE:g}" in message


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("mass = 10.0", "mass = 1e80"),
        ("max_linear_velocity = 0.75", "max_linear_velocity = 1e300"),
        ("max_angular_velocity = 1.7453292519943295", "max_angular_velocity = 1e9"),
        ("footprint_radius = 0.26", "footprint_radius = -1.0"),
        ("height = 0.215", "height = 0"),
    ],
)
def test_absurd_base_numbers_are_refused_at_their_key(tmp_path: Path, key: str, value: str) -> None:
    text = ROBOT.replace(key, value)
    message = located(robot_error(tmp_path, text), text, value)
    assert "Input should be" in message


@pytest.mark.parametrize("cells", ["[5000, 5000]", "[10000000000000000000000000000000, 2]"])
def test_a_base_grid_over_budget_is_refused_before_allocation(tmp_path: Path, cells: str) -> None:
    text = ROBOT.replace("grid = { cells = [49, 49] }", f"grid = {{ cells = {cells} }}")
    message = located(robot_error(tmp_path, text), text, f"cells = {cells}")
    assert f"{MAX_BASE_GRID_CELLS:,}" in message or "less than or equal" in message


def test_an_arm_grid_over_budget_is_refused(tmp_path: Path) -> None:
    text = ROBOT.replace("[32, 16, 16, 16, 8]", "[256, 256, 256, 256, 256]")
    assert "budget" in located(robot_error(tmp_path, text), text, "[256, 256")


def test_every_numeric_world_key_refuses_1e308(tmp_path: Path) -> None:
    """Each number of a shipped world, set to 1e308, is refused at its own line."""
    import tomllib

    source = (data_dir("policies") / "worlds" / "experiment2.toml").read_text(encoding="utf-8")
    lines = source.splitlines()
    numeric = [
        i
        for i, line in enumerate(lines)
        if "=" in line
        and not line.lstrip().startswith("#")
        and any(c.isdigit() for c in line.split("=", 1)[1].split("#")[0])
        and not line.split("=", 1)[1].strip().startswith('"')
    ]
    assert len(numeric) > 10
    for i in numeric:
        key, value = lines[i].split("=", 1)
        body = value.split("#")[0]
        bad = "".join("1e308" if c.isdigit() else c for c in body)
        bad = bad.replace("1e3081e308", "1e308")
        while "1e3081e308" in bad or "1e308.1e308" in bad:
            bad = bad.replace("1e308.1e308", "1e308").replace("1e3081e308", "1e308")
        changed = lines.copy()
        changed[i] = f"{key}= {bad}"
        text = "\n".join(changed) + "\n"
        try:
            tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            continue
        err = world_error(tmp_path, text)
        d = err.diagnostics[0]
        assert d.span is not None and d.span.line == i + 1, (lines[i], d.message)


# -- located messages ----------------------------------------------------------------------


def test_an_unknown_top_level_table_says_did_you_mean(tmp_path: Path) -> None:
    text = WORLD + "\n[perpturbations.noise]\nbase_xy = 0.01\n"
    err = world_error(tmp_path, text)
    d = err.diagnostics[0]
    assert d.span is not None and d.span.line == line_of(text, "[perpturbations.noise]")
    assert d.hint == "did you mean `perturbations`?"
    assert "perturbations" in d.choices


def test_a_misspelt_robot_key_says_did_you_mean(tmp_path: Path) -> None:
    text = ROBOT.replace("wheel_base =", "wheelbase =")
    err = robot_error(tmp_path, text)
    hinted = [d for d in err.diagnostics if d.hint]
    assert hinted and hinted[0].hint == "did you mean `wheel_base`?"
    assert hinted[0].span is not None and hinted[0].span.line == line_of(text, "wheelbase =")


def test_a_missing_key_points_at_the_table_that_lacks_it(tmp_path: Path) -> None:
    text = ROBOT.replace("mass = 10.0", "")
    err = robot_error(tmp_path, text)
    assert "base.mass: Field required" in located(err, text, "[base]")


def test_an_empty_file_is_the_one_error_with_nowhere_to_point(tmp_path: Path) -> None:
    err = world_error(tmp_path, "")
    assert err.diagnostics[0].span is None and "start" in err.diagnostics[0].message


def test_a_footprint_polygon_must_be_simple(tmp_path: Path) -> None:
    text = ROBOT.replace(
        "footprint_radius = 0.26", "footprint = [[0, 0], [0.4, 0.1], [0.4, 0], [0, 0.3]]"
    )
    assert "intersects itself" in located(robot_error(tmp_path, text), text, "footprint = ")


# -- paths ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ('erd = "/etc/passwd"', "absolute path"),
        ('erd = "../../../../../../../../etc/passwd"', "leads out of"),
        ('urdf = "/etc/passwd"', "absolute path"),
        ('urdf = "../../../../../../../etc/passwd"', "leads out of"),
    ],
)
def test_model_paths_cannot_leave_their_folder(tmp_path: Path, line: str, words: str) -> None:
    text = ROBOT.replace('urdf = "pioneer2_edubot.urdf"', line)
    assert words in located(robot_error(tmp_path, text), text, line)


# -- polygons ------------------------------------------------------------------------------


def _circle(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    r = 2.0 + 0.2 * rng.random(n)
    return np.c_[5 + r * np.cos(t), 5 + r * np.sin(t)]


def test_a_polygon_over_the_vertex_budget_is_a_located_error(tmp_path: Path) -> None:
    points = ", ".join(f"[{x:.6f}, {y:.6f}]" for x, y in _circle(MAX_VERTICES + 1))
    text = WORLD + f"\n[obstacles.blob]\npolygon = [{points}]\nz = [0.0, 1.0]\n"
    message = located(world_error(tmp_path, text), text, "polygon = ")
    assert f"at most {MAX_VERTICES:,} vertices" in message


def test_a_polygon_at_the_budget_is_accepted(tmp_path: Path) -> None:
    assert polygon_problem(_circle(MAX_VERTICES)) is None
    bad = _circle(MAX_VERTICES)
    bad[[10, 5000]] = bad[[5000, 10]]  # two far vertices swapped: edges cross
    assert "intersects itself" in (polygon_problem(bad) or "")


def _brute_force_crosses(v: np.ndarray) -> bool:
    n = len(v)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            if segments_touch(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]):
                return True
    return False


_grid_point = st.tuples(st.integers(0, 4), st.integers(0, 4))


@given(st.lists(_grid_point, min_size=3, max_size=10, unique=True))
def test_the_sweep_agrees_with_comparing_every_pair(points: list) -> None:
    """Integer vertices make collinear and touching edges common: the hard cases."""
    v = np.array(points, dtype=float)
    problem = polygon_problem(v)
    if problem is None:
        assert not _brute_force_crosses(v)
    elif "intersects itself" in problem:
        assert _brute_force_crosses(v)


def test_a_symbolic_link_out_of_the_folder_is_refused(tmp_path: Path) -> None:
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "arm.urdf").write_bytes((data_dir("robots") / "pioneer2_edubot.urdf").read_bytes())
    robot_dir = tmp_path / "robot"
    robot_dir.mkdir()
    (robot_dir / "arm.urdf").symlink_to(outside / "arm.urdf")
    text = ROBOT.replace('urdf = "pioneer2_edubot.urdf"', 'urdf = "arm.urdf"')
    path = robot_dir / "r.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(RobotFileError) as info:
        load_description(path)
    assert "leads out of" in located(info.value, text, 'urdf = "arm.urdf"')


def test_arm_cells_wider_than_half_a_turn_are_refused_at_the_grid(tmp_path: Path) -> None:

    text = ROBOT.replace("[32, 16, 16, 16, 8] }", "[32, 16, 16, 16, 2], upper = [3, 3, 3, 3, 7] }")
    text = text.replace(
        "grid = { cells = [32, 16, 16, 16, 2]",
        "grid = { lower = [0, 0, 0, 0, 0], cells = [32, 16, 16, 16, 2]",
    )
    path = tmp_path / "r.toml"
    path.write_text(text, encoding="utf-8")
    (tmp_path / "pioneer2_edubot.urdf").write_bytes(
        (data_dir("robots") / "pioneer2_edubot.urdf").read_bytes()
    )
    with pytest.raises(RobotFileError) as info:
        build_robot(path)
    assert "over 180°" in located(info.value, text, "cells = [32, 16, 16, 16, 2]")
