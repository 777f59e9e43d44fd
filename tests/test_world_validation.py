"""Every way a world file can be wrong is reported at its key's line, saying why."""

from __future__ import annotations

import textwrap

import pytest
from pydantic import ValidationError

from cbdsl.cli.app import main
from cbdsl.errors import Diagnostic, WorldFileError
from cbdsl.world import Obstacle, StartState, World, load_world

START = "[start]\nbase = [1.0, 1.0]\n"


def problems(tmp_path, body: str, start: str = START) -> list[Diagnostic]:
    p = tmp_path / "w.toml"
    p.write_text(textwrap.dedent(body) + "\n" + start, encoding="utf-8")
    with pytest.raises(WorldFileError) as info:
        load_world(p)
    for d in info.value.diagnostics:
        assert d.file == str(p)
    return list(info.value.diagnostics)


def one(tmp_path, body: str, key: str, start: str = START) -> Diagnostic:
    """The single problem, which must name ``key`` and sit on the line that wrote it."""
    (d,) = problems(tmp_path, body, start)
    assert d.message.startswith(f"{key}: "), d.message
    text = (tmp_path / "w.toml").read_text(encoding="utf-8").splitlines()
    assert d.span is not None
    written = text[d.span.line - 1].strip()
    last = key.split(".")[-1].split("[")[0]
    assert written.startswith(last) or last in written, (written, key)
    return d


WALL = """
[obstacles.wall]
box = [[4.0, 0.0], [5.0, 10.0]]
z = [0.0, 2.0]
"""

SHELF = """
[obstacles.shelf]
box = [[6.0, 6.0], [7.0, 7.0]]
z = [0.8, 1.0]
"""


@pytest.mark.parametrize(
    ("target", "key", "words"),
    [
        ("base = [4.5, 3.0]", "base", "inside obstacle 'wall'"),
        ("point = [4.5, 3.0, 1.0]", "point", "inside obstacle 'wall'"),
        ("line = [[1.0, 3.0, 0.5], [8.0, 3.0, 0.5]]", "line", "passes through obstacle 'wall'"),
        ("box = [[4.2, 2.0, 0.2], [4.8, 3.0, 0.4]]", "box", "centre inside obstacle 'wall'"),
        ("sphere = [4.5, 3.0, 1.0]\nradius = 0.1", "sphere", "centre inside obstacle 'wall'"),
        ("point = [6.5, 6.5, 0.9]", "point", "inside obstacle 'shelf'"),
    ],
)
def test_a_target_inside_an_obstacle(tmp_path, target: str, key: str, words: str) -> None:
    d = one(tmp_path, WALL + SHELF + f"\n[targets.t]\n{target}\n", f"targets.t.{key}")
    assert words in d.message


def test_targets_touching_or_under_an_obstacle_are_fine(tmp_path) -> None:
    p = tmp_path / "w.toml"
    p.write_text(
        WALL
        + SHELF
        + "[targets.under]\nbase = [6.5, 6.5]\n"  # the base drives under a shelf
        + "[targets.top]\npoint = [4.5, 3.0, 2.0]\n"  # on the top face
        + "[targets.over]\nline = [[6.2, 6.2, 1.0], [6.8, 6.8, 1.0]]\n"
        + START,
        encoding="utf-8",
    )
    assert set(load_world(p).targets) == {"under", "top", "over"}


@pytest.mark.parametrize(
    ("target", "key"),
    [
        ("base = [11.0, 3.0]", "base"),
        ("point = [1.0, 1.0, 2.5]", "point"),
        ("line = [[1.0, 1.0, 0.5], [1.0, -1.0, 0.5]]", "line"),
        ("box = [[9.5, 9.5, 0.0], [10.5, 9.8, 0.5]]", "box"),
        ("sphere = [1.0, 1.0, -0.5]\nradius = 0.1", "sphere"),
    ],
)
def test_a_target_outside_the_bounds(tmp_path, target: str, key: str) -> None:
    d = one(tmp_path, f"[targets.t]\n{target}\n", f"targets.t.{key}")
    assert "outside the world's bounds" in d.message and "x [0, 10] m" in d.message


def test_bounds_of_the_file_are_used(tmp_path) -> None:
    d = one(
        tmp_path, "[bounds]\nx = [0, 4]\ny = [0, 4]\n[targets.t]\nbase = [5, 1]\n", "targets.t.base"
    )
    assert "x [0, 4] m" in d.message


@pytest.mark.parametrize(
    ("vertices", "words"),
    [
        ("[[1, 1], [2, 2]]", "at least 3 distinct vertices"),
        ("[[1, 1], [2, 2], [1, 1], [2, 2]]", "at least 3 distinct vertices, this one has 2"),
        ("[[1, 1], [2, 2], [3, 3]]", "zero area"),
        ("[[1, 1], [3, 3], [3, 1], [1, 3]]", "intersects itself"),
        ("[[1, 1], [3, 1], [2, 1], [2, 2]]", "folds back"),
        ("[[0, 0], [4, 0], [4, 4], [2, 0], [0, 4]]", "intersects itself"),
    ],
)
def test_a_degenerate_polygon(tmp_path, vertices: str, words: str) -> None:
    d = one(tmp_path, f"[obstacles.o]\npolygon = {vertices}\nz = [0, 1]\n", "obstacles.o.polygon")
    assert words in d.message


def test_a_closed_polygon_repeating_its_first_vertex_is_fine(tmp_path) -> None:
    p = tmp_path / "w.toml"
    p.write_text(
        "[obstacles.o]\npolygon = [[3, 3], [4, 3], [4, 4], [3, 3]]\nz = [0, 1]\n" + START,
        encoding="utf-8",
    )
    ob = load_world(p).obstacles["o"]
    assert len(ob.footprint) == 3 and ob.area == pytest.approx(0.5)


def test_an_inverted_z_range(tmp_path) -> None:
    d = one(tmp_path, "[obstacles.o]\nbox = [[1, 1], [2, 2]]\nz = [1.0, 0.5]\n", "obstacles.o.z")
    assert "inverted" in d.message


def test_an_inverted_box(tmp_path) -> None:
    d = one(tmp_path, "[obstacles.o]\nbox = [[2, 1], [1, 2]]\nz = [0, 1]\n", "obstacles.o.box")
    assert "min < max" in d.message
    d = one(tmp_path, "[targets.r]\nbox = [[1, 1, 1], [2, 2, 0.5]]\n", "targets.r.box")
    assert "min < max" in d.message


def test_an_obstacle_needs_exactly_one_footprint(tmp_path) -> None:
    d = one(tmp_path, "[obstacles.o]\nz = [0, 1]\n", "obstacles.o")
    assert "exactly one footprint" in d.message
    both = "[obstacles.o]\nbox = [[1, 1], [2, 2]]\npolygon = [[1, 1], [2, 1], [2, 2]]\nz = [0, 1]\n"
    assert "exactly one footprint" in one(tmp_path, both, "obstacles.o").message


def test_an_obstacle_entirely_outside_the_bounds(tmp_path) -> None:
    d = one(tmp_path, "[obstacles.o]\nbox = [[11, 1], [12, 2]]\nz = [0, 1]\n", "obstacles.o")
    assert "entirely outside" in d.message


def test_inverted_bounds(tmp_path) -> None:
    d = one(tmp_path, "[bounds]\nx = [10, 0]\n", "bounds")
    assert "bounds.x: lower (10) must be below upper (0)" in d.message


def test_duplicate_names_list_both_places(tmp_path) -> None:
    body = (
        "[obstacles.cup]\nbox = [[6, 6], [7, 7]]\nz = [0, 1]\n"
        "[targets.cup]\nbase = [2, 2]\n"
        "[objects.cup]\nshape = 'box'\nsize = [0.1, 0.1, 0.1]\nmass = 0.2\nat = [3, 3, 0]\n"
    )
    found = problems(tmp_path, body)
    messages = sorted(d.message for d in found)
    assert len(messages) == 2
    assert messages[0].startswith("objects.cup: the name 'cup' is used twice, by obstacles.cup")
    assert messages[1].startswith("targets.cup: the name 'cup' is used twice, by obstacles.cup")
    assert all("one namespace" in m for m in messages)


def test_names_must_be_identifiers(tmp_path) -> None:
    d = one(tmp_path, '[targets."2nd goal"]\nbase = [2, 2]\n', "targets.2nd goal")
    assert "not a valid name" in d.message


@pytest.mark.parametrize(
    ("body", "key"),
    [
        ("colour = 'red'\n", "colour"),
        ("[targets.a]\nbase = [2, 2]\nspeed = 3\n", "targets.a.speed"),
        ("[obstacles.o]\nbox = [[1, 1], [2, 2]]\nz = [0, 1]\nheight = 2\n", "obstacles.o.height"),
        ("[bounds]\nw = [0, 1]\n", "bounds.w"),
    ],
)
def test_unknown_keys(tmp_path, body: str, key: str) -> None:
    d = one(tmp_path, body, key)
    assert "Extra inputs are not permitted" in d.message


def test_nan_is_rejected_at_its_key(tmp_path) -> None:
    d = one(tmp_path, "[targets.a]\nbase = [nan, 2]\n", "targets.a.base[0]")
    assert "finite" in d.message


@pytest.mark.parametrize(
    "target",
    ["radius = 0.3", "base = [2, 2]\npoint = [2, 2, 0.5]"],
    ids=["no-geometry", "two-geometries"],
)
def test_a_target_needs_exactly_one_geometry_key(tmp_path, target: str) -> None:
    d = one(tmp_path, f"[targets.t]\n{target}\n", "targets.t")
    assert "exactly one of the keys base, point, line, box, sphere or joints_deg" in d.message


def test_errors_inside_a_target_name_the_field_not_the_union_tag(tmp_path) -> None:
    d = one(tmp_path, "[targets.l]\nline = [[1, 1, 1], [1, 1, 1]]\n", "targets.l.line")
    assert "two distinct end points" in d.message
    d = one(tmp_path, "[targets.s]\nsphere = [1, 1, 1]\nradius = -1\n", "targets.s.radius")
    assert "greater than 0" in d.message


def test_start_posture_must_exist_and_lists_the_postures(tmp_path) -> None:
    body = "[targets.stow]\njoints_deg = [0, 0]\n[targets.carry]\njoints_deg = [1, 1]\n"
    d = one(tmp_path, body, "start.posture", start=START + "posture = 'tuck'\n")
    assert "'tuck' is not a posture target" in d.message
    assert d.choices == ("stow", "carry")


def test_start_inside_an_obstacle_or_outside(tmp_path) -> None:
    d = one(tmp_path, WALL, "start.base", start="[start]\nbase = [4.5, 1.0]\n")
    assert "inside obstacle 'wall'" in d.message
    d = one(tmp_path, "", "start.base", start="[start]\nbase = [-1.0, 1.0]\n")
    assert "outside" in d.message


def test_start_takes_a_posture_or_joints_not_both(tmp_path) -> None:
    body = "[targets.stow]\njoints_deg = [0, 0]\n"
    d = one(tmp_path, body, "start", start=START + "posture = 'stow'\njoints_deg = [1, 2]\n")
    assert "not both" in d.message


def test_the_start_is_required(tmp_path) -> None:
    (d,) = problems(tmp_path, "[targets.a]\nbase = [2, 2]\n", start="")
    # a key missing at the top level: the file's first line stands for the top level
    assert d.message == "start: Field required"
    assert d.span is not None and d.span.line == 1


@pytest.mark.parametrize(
    ("obj", "words"),
    [
        ("shape = 'box'\nmass = 1\nat = [2, 2, 0]", "needs size"),
        ("shape = 'cylinder'\nradius = 0.1\nmass = 1\nat = [2, 2, 0]", "needs radius and height"),
        ("shape = 'box'\nsize = [1, 1, 1]\nradius = 1\nmass = 1\nat = [2, 2, 0]", "not radius"),
    ],
)
def test_object_shape_fields(tmp_path, obj: str, words: str) -> None:
    d = one(tmp_path, f"[objects.o]\n{obj}\n", "objects.o")
    assert words in d.message


def test_object_shape_lists_the_choices(tmp_path) -> None:
    d = one(tmp_path, "[objects.o]\nshape = 'cone'\nmass = 1\nat = [2, 2, 0]\n", "objects.o.shape")
    assert d.choices == ("box", "cylinder")


def test_objects_inside_an_obstacle_or_outside(tmp_path) -> None:
    obj = "[objects.o]\nshape = 'box'\nsize = [0.1, 0.1, 0.1]\nmass = 1\nat = [{}]\n"
    d = one(tmp_path, WALL + obj.format("4.5, 3, 0"), "objects.o.at")
    assert "inside obstacle 'wall'" in d.message
    d = one(tmp_path, obj.format("2, 3, 1.95"), "objects.o.at")
    assert "outside" in d.message
    p = tmp_path / "w.toml"
    table = "[obstacles.table]\nbox = [[4, 0], [5, 10]]\nz = [0.0, 0.7]\n"
    p.write_text(table + obj.format("4.5, 3, 0.7") + START, encoding="utf-8")  # on top: fine
    assert "o" in load_world(p).objects


def test_all_problems_are_reported_at_once(tmp_path) -> None:
    body = WALL + "[targets.a]\nbase = [4.5, 2]\n[targets.b]\npoint = [1, 1, 9]\n"
    found = problems(tmp_path, body, start="[start]\nbase = [4.2, 1.0]\n")
    assert [d.message.split(":")[0] for d in found] == [
        "targets.a.base",
        "targets.b.point",
        "start.base",
    ]
    assert [d.span.line for d in found] == sorted(d.span.line for d in found)


def test_the_cli_prints_every_problem_compiler_style(tmp_path, capsys) -> None:
    p = tmp_path / "w.toml"
    p.write_text(WALL + "[targets.a]\nbase = [4.5, 2]\n" + START, encoding="utf-8")
    assert main(["world", "show", str(p)]) == 1
    err = capsys.readouterr().err
    assert f"{p}:6:1: error: targets.a.base: target 'a' (base (4.5, 2)) lies inside obstacle" in err
    assert "    base = [4.5, 2]\n    ^~~~" in err and "Traceback" not in err


def test_python_construction_validates_too() -> None:
    wall = Obstacle(box=((4, 0), (5, 10)), z=(0, 2))
    with pytest.raises(ValidationError) as info:
        World(
            obstacles={"wall": wall},
            targets={"a": {"base": (4.5, 1)}},
            start=StartState(base=(1, 1)),
        )
    assert info.value.errors()[0]["loc"] == ("targets", "a", "base")
    with pytest.raises(ValidationError):
        Obstacle(box=((0, 0), (1, 1)), z=(1, 0))
    with pytest.raises(ValidationError):
        Obstacle(polygon=((0, 0), (1, float("nan")), (1, 1)), z=(0, 1))
    ok = World(targets={"a": {"base": (2, 1)}}, start=StartState(base=(1, 1)))
    assert (
        ok.base_target("a").base == (2.0, 1.0)
        and ok.source is None
        and ok.span_of("targets") is None
    )
