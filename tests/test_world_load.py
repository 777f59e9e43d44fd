"""The shipped worlds load, resolve by name or path, and hold what the experiments need."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbdsl.cspace.frames import manip_in_world, thesis_mount
from cbdsl.errors import BindingError, CbdslIOError, WorldFileError
from cbdsl.geometry.polygon import segment_meets
from cbdsl.world import (
    BaseTarget,
    LineTarget,
    PointTarget,
    PostureTarget,
    load_world,
    obstacle_kind,
    resolve_world,
    shipped_worlds,
)
from cbdsl.world.load import worlds_dir

THESIS_BASE_HEIGHT = 0.215  # [m] Pioneer 2
THESIS_REACH = 0.45  # [m] from the arm's base, the design figure of the brief


def test_the_experiment_worlds_are_shipped() -> None:
    assert {"experiment1", "experiment1_obstacle", "experiment2", "open"} <= set(shipped_worlds())


@pytest.mark.parametrize("name", shipped_worlds())
def test_every_shipped_world_loads_by_name_and_by_path(name: str) -> None:
    by_name = load_world(name)
    by_path = load_world(worlds_dir() / f"{name}.toml")
    assert by_name.name == name == by_path.name
    assert by_name.source == by_path.source == worlds_dir() / f"{name}.toml"
    assert by_name.model_dump() == by_path.model_dump()
    assert by_name.description
    if name == "kitchen":  # the Panda's 6 m × 6 m kitchen
        assert by_name.bounds.x == (0.0, 6.0) and by_name.bounds.y == (0.0, 6.0)
    else:  # the thesis's 10 m × 10 m rooms
        assert by_name.bounds.x == (0.0, 10.0) and by_name.bounds.y == (0.0, 10.0)


def test_resolve_reads_paths_as_paths(tmp_path) -> None:
    own = tmp_path / "mine.toml"
    own.write_text("[start]\nbase = [1, 1]\n", encoding="utf-8")
    assert resolve_world(own) == own
    assert resolve_world(str(own)) == own
    assert load_world(own).name == "mine"
    with pytest.raises(CbdslIOError) as info:
        resolve_world(tmp_path / "missing.toml")
    assert info.value.exit_code == 2


def test_an_unknown_name_lists_the_shipped_worlds() -> None:
    with pytest.raises(WorldFileError) as info:
        load_world("experiment9")
    (d,) = info.value.diagnostics
    assert "no world named 'experiment9'" in d.message
    assert set(d.choices) == set(shipped_worlds())


def test_lookups_name_the_valid_choices() -> None:
    w = load_world("experiment2")
    assert isinstance(w.base_target("pickup"), BaseTarget)
    assert isinstance(w.cartesian_target("grasp"), PointTarget)
    assert isinstance(w.posture("stow"), PostureTarget)
    with pytest.raises(BindingError) as info:
        w.target("pick")
    assert "no target 'pick'" in str(info.value) and "pickup" in info.value.diagnostics[0].choices
    with pytest.raises(BindingError) as info:
        w.base_target("grasp")
    assert "is a point target, not a base target" in str(info.value)
    assert set(info.value.diagnostics[0].choices) == {"start", "pickup", "dropoff"}
    with pytest.raises(BindingError):
        w.cartesian_target("stow")
    with pytest.raises(BindingError) as info:
        w.grasp_object("mug")
    assert info.value.diagnostics[0].choices == ("cup",)


def test_span_of_points_at_the_key() -> None:
    w = load_world("experiment1")
    span = w.span_of("targets", "B", "base")
    text = w.source.read_text(encoding="utf-8").splitlines()
    assert span is not None and text[span.line - 1].startswith("base = [8.0, 3.0]")


def test_angles_are_degrees_in_the_file_and_radians_in_the_model() -> None:
    w = load_world("experiment2")
    assert w.start.heading == pytest.approx(math.pi / 2)
    assert w.start.pose == pytest.approx([1.5, 1.5, math.pi / 2])
    assert w.base_target("pickup").heading == 0.0
    assert w.posture("carry").joints() == pytest.approx(
        tuple(map(math.radians, (90, 60, 0, 0, 90)))
    )
    assert load_world("experiment1").base_target("B").heading is None


def test_postures_may_be_keyed_per_robot(tmp_path) -> None:
    p = tmp_path / "w.toml"
    p.write_text(
        "[start]\nbase = [1, 1]\nposture = 'stow'\n\n"
        "[targets.stow]\njoints_deg.tiago = [0, 90]\njoints_deg.so100 = [10, 20, 30]\n",
        encoding="utf-8",
    )
    stow = load_world(p).posture("stow")
    assert stow.robots == ("tiago", "so100")
    assert stow.joints("so100") == pytest.approx(tuple(map(math.radians, (10, 20, 30))))
    with pytest.raises(BindingError) as info:
        stow.joints("pr2", name="stow")
    assert "no joint values for robot 'pr2'" in str(info.value)
    assert info.value.diagnostics[0].choices == ("tiago", "so100")


# -- the experiment designs (docs/worlds.md) ------------------------------------------


def _arm_base(xy: tuple[float, float], heading: float) -> np.ndarray:
    return manip_in_world((*xy, heading), thesis_mount())[:3, 3]


def _distance_to_line(p: np.ndarray, line: LineTarget) -> float:
    a, b = line.start, line.end
    t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def test_experiment1_straight_path_loses_the_line() -> None:
    w = load_world("experiment1")
    a, b, line = w.base_target("A"), w.base_target("B"), w.cartesian_target("line")
    assert isinstance(line, LineTarget)
    assert line.start[2] == line.end[2] == pytest.approx(0.25)
    ab = b.position - a.position
    direction = (line.end - line.start)[:2]
    angle = math.degrees(
        math.acos(np.dot(ab, direction) / np.linalg.norm(ab) / np.linalg.norm(direction))
    )
    assert 5.0 < angle < 20.0  # clearly not parallel
    heading = math.atan2(ab[1], ab[0])
    reach = [
        _distance_to_line(_arm_base(tuple(a.position + s * ab), heading), line)
        for s in np.linspace(0, 1, 61)
    ]
    assert reach[0] < THESIS_REACH  # the arm holds the line at A
    assert max(reach) > THESIS_REACH + 0.3  # the straight path takes it well out of reach
    lost = next(i for i, d in enumerate(reach) if d > THESIS_REACH) / 60
    assert lost < 0.5  # in the first half of the drive
    assert w.start.pose[:2] == pytest.approx(a.position)


def test_experiment1_obstacle_blocks_the_straight_path_only() -> None:
    plain, w = load_world("experiment1"), load_world("experiment1_obstacle")
    assert plain.targets == w.targets and plain.start == w.start
    (block,) = w.obstacles.values()
    a, b = w.base_target("A").position, w.base_target("B").position
    assert segment_meets(block.footprint, a, b)
    assert obstacle_kind(block, THESIS_BASE_HEIGHT) == "base"
    line = w.cartesian_target("line")
    assert block.z_max < line.start[2]  # the line passes over it, never through


def test_experiment2_has_every_obstacle_type_and_the_targets() -> None:
    w = load_world("experiment2")
    kinds = {obstacle_kind(ob, THESIS_BASE_HEIGHT) for ob in w.obstacles.values()}
    assert kinds == {"base", "arm", "both"}
    assert {"start", "pickup", "dropoff", "grasp", "release", "stow", "carry"} <= set(w.targets)
    cup = w.grasp_object("cup")
    assert w.cartesian_target("grasp").point == pytest.approx(tuple(cup.centre))
    assert 2 * cup.radius <= w.start.gripper  # the open gripper fits round the cup
    table = w.obstacles["table"]
    release = np.array(w.cartesian_target("release").point)
    assert table.contains_xy(release[:2]) and release[2] > table.z_max
    assert w.start.posture == "stow"
    for base, arm in (("pickup", "grasp"), ("dropoff", "release")):
        t = w.base_target(base)
        reach = np.linalg.norm(
            np.array(w.cartesian_target(arm).point) - _arm_base(t.base, t.heading)
        )
        assert reach < THESIS_REACH


def test_experiment2_shelf_stops_a_raised_arm_only() -> None:
    w = load_world("experiment2")
    shelf = w.obstacles["shelf"]
    assert THESIS_BASE_HEIGHT < 0.31 < shelf.z_min < 0.41 < shelf.z_max  # stow under, carry into
    pickup, dropoff = w.base_target("pickup").position, w.base_target("dropoff").position
    door = np.array([5.0, 4.6])
    assert segment_meets(shelf.footprint, door, dropoff)  # on the straight way to the drop-off
    assert not segment_meets(shelf.footprint, pickup, door)
