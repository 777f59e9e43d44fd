"""``cbdsl world list|show|plot``: summaries, JSON, plots, and errors without tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from cbdsl.cli.app import main
from cbdsl.world import shipped_worlds

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_list_names_every_shipped_world(capsys) -> None:
    assert main(["world", "list"]) == 0
    out = capsys.readouterr().out
    for name in shipped_worlds():
        assert name in out


def test_show_summarises_a_world(capsys) -> None:
    assert main(["world", "show", "experiment2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("world experiment2 (")
    assert "obstacles: 5 (what they stop for a base 0.215 m high)" in out
    assert "wall_south  both" in out and "crate       base" in out and "shelf       arm" in out
    assert "grasp       point (3, 7.5, 0.05), following 'cup', tolerance 0.01 m" in out
    assert "pickup      base (2.6, 7.5) heading 0°, following 'cup'" in out
    assert "stow        posture 5 joints [30, 0, 30, 0, 90]°" in out
    assert "cup         cylinder r 0.02 m, h 0.1 m, 0.1 kg" in out
    assert "start: base (1.5, 1.5) heading 90°, posture stow, gripper 0.05 m" in out


def test_the_base_height_decides_the_kinds(capsys) -> None:
    assert main(["world", "show", "experiment2", "--base-height", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "shelf       both" in out and "crate       base" in out


def test_show_json_is_the_model(capsys) -> None:
    assert main(["world", "show", "experiment1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["targets"]["line"]["line"] == [[2.0, 3.3, 0.25], [8.5, 4.3, 0.25]]
    assert data["start"]["base"] == [2.0, 3.0]


def test_show_a_file_by_path(tmp_path, capsys) -> None:
    p = tmp_path / "room.toml"
    p.write_text(
        "[obstacles.pillar]\npolygon = [[4, 4], [5, 4], [4.5, 5]]\nz = [0, 2]\n"
        "[start]\nbase = [1, 1]\n",
        encoding="utf-8",
    )
    assert main(["world", "show", str(p)]) == 0
    out = capsys.readouterr().out
    assert "world room" in out and "pillar  both  polygon of 3" in out


def test_plot_writes_a_png(tmp_path, capsys) -> None:
    out = tmp_path / "e2.png"
    assert main(["world", "plot", "experiment2", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC and out.stat().st_size > 10_000
    assert f"wrote {out}" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "code", "words"),
    [
        (["world", "show", "nope"], 1, "no world named 'nope'"),
        (["world", "show", "missing/file.toml"], 2, "no such world file"),
        (["world", "plot", "open", "-o", "x.nope"], 2, "unknown image format '.nope'"),
        (["world", "plot", "open", "-o", "/nonexistent/dir/x.png"], 2, "cannot write"),
    ],
)
def test_errors_exit_with_their_code_and_no_traceback(argv, code, words, capsys) -> None:
    assert main(argv) == code
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


def test_usage_errors(capsys) -> None:
    for argv in (["world"], ["world", "show"], ["world", "show", "open", "--base-height", "-1"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 2
    assert "must be a positive distance" in capsys.readouterr().err


def test_a_broken_file_is_an_input_error_in_a_fresh_process(tmp_path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text("[start]\nbase = [1, 1]\n[targets.t]\npoint = [1, 1, 99]\n", encoding="utf-8")
    out = subprocess.run(
        [sys.executable, "-m", "cbdsl", "world", "show", str(p)], capture_output=True, text=True
    )
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert f"{p}:4:1: error: targets.t.point:" in out.stderr


def test_robot_gives_the_base_height_and_footprint(capsys) -> None:
    from cbdsl.cli.app import build_parser
    from cbdsl.cli.cmd_world import _base_of
    from cbdsl.robot.catalog import robot_path
    from cbdsl.robot.description import load_description

    assert main(["world", "show", "experiment2", "--robot", "tiago"]) == 0
    out = capsys.readouterr().out
    assert "for a base 0.3 m high" in out
    assert "crate       base" in out and "shelf       arm" in out
    so100 = load_description(robot_path("so100_rover")).description.base
    parser = build_parser()
    args = parser.parse_args(["world", "plot", "open", "-o", "x.png", "--robot", "so100_rover"])
    assert _base_of(args) == (so100.height, so100.swing_radius)
    args = parser.parse_args(
        ["world", "plot", "open", "-o", "x.png", "--robot", "so100_rover", "--base-height", "1"]
    )
    assert _base_of(args) == (1.0, so100.swing_radius)  # a flag wins over --robot
    args = parser.parse_args(["world", "plot", "open", "-o", "x.png"])
    assert _base_of(args) == (0.215, 0.26)  # the thesis robot without --robot


def test_plot_with_an_unknown_robot_is_a_usage_error(tmp_path, capsys) -> None:
    out = tmp_path / "w.png"
    assert main(["world", "plot", "open", "-o", str(out), "--robot", "pioner"]) == 2
    assert "unknown robot 'pioner'" in capsys.readouterr().err and not out.exists()
