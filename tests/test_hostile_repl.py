"""The REPL against hostile scripts: statements end where a file's would, a command is never
swallowed, special files never block, and paths are quoted."""

from __future__ import annotations

import io
import os
import shutil
from pathlib import Path

import pytest

from cbdsl.paths import data_dir
from cbdsl.repl.console import run_lines
from cbdsl.repl.session import ReplSession, begins_with_operator, needs_more
from cbdsl.syntax import format_expression, parse_policy


def script(session: ReplSession, *lines: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    status = run_lines(session, [f"{line}\n" for line in lines], out, err)
    return status, out.getvalue(), err.getvalue()


def test_an_unclosed_bracket_does_not_swallow_quit() -> None:
    session = ReplSession()
    status, _, err = script(session, "main = H^<Base>φ(B", ":quit", "main = H^<Base>φ(A)")
    assert status == 1 and "expected" in err
    assert not session.buffer.has_main  # the line after :quit was never read


def test_a_command_after_an_unfinished_statement_still_runs() -> None:
    session = ReplSession()
    _, out, err = script(session, "main = (H^<Base>φ(B) ◁", ":show")
    assert "robot pioneer2_edubot" in out and "<repl>:" in err


def test_a_line_beginning_with_an_operator_joins_the_one_before_as_in_a_file() -> None:
    lines = ("main = H^<Base>φ(A)", "", "# between", "  ⇌ H^<Base>φ(B)", "  → H^<Base>φ(A)")
    session = ReplSession()
    status, _, err = script(session, *lines)
    assert status == 0, err
    text = "robot pioneer2_edubot\nworld experiment1\n" + "\n".join(lines) + "\n"
    from_file = parse_policy(text).mains[0]
    from_repl = session.policy().mains[0]
    assert format_expression(from_repl.body) == format_expression(from_file.body)
    assert "⇌" in format_expression(from_repl.body) and len(session.buffer.entries) == 3


@pytest.mark.parametrize(
    ("text", "more"),
    [
        ("main = H^<Base>φ(B", True),
        ("main = a ◁", True),
        ("main = a ◁\n# a comment", True),
        ("f(a,", True),
        ("main = a", False),
        ("# only a comment", False),
        ("main = (a\n)", False),
        ('main = a  # "(', False),
    ],
)
def test_unfinished_follows_the_file_rules(text: str, more: bool) -> None:
    assert needs_more(text) is more


def test_leading_operators() -> None:
    assert begins_with_operator("  ⇌ H^<Base>φ(B)") and begins_with_operator("-> x")
    assert begins_with_operator("@ {timeout = 3}")
    assert not begins_with_operator("main = a") and not begins_with_operator("")


def test_load_refuses_a_binary_file(tmp_path: Path) -> None:
    binary = tmp_path / "ls"
    binary.write_bytes(b"\x7fELF\x02\x01\x01\x00" + bytes(range(256)) * 4)
    reply = ReplSession().handle(f":load {binary}")
    assert not reply.ok and "a policy file is a text file" in reply.text


def test_load_refuses_a_fifo_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    reply = ReplSession().handle(f":load {fifo}")  # would block forever if it opened to read
    assert not reply.ok and "not a regular file" in reply.text


def test_a_robot_path_is_quoted_into_the_session(tmp_path: Path) -> None:
    folder = tmp_path / "my robots"
    folder.mkdir()
    for name in ("pioneer2_edubot.toml", "pioneer2_edubot.urdf"):
        shutil.copy(data_dir("robots") / name, folder / name)
    robot = str(folder / "pioneer2_edubot.toml")
    session = ReplSession(robot, "experiment1")
    assert session.problems() == ""
    assert session.buffer.get("robot").text == f'robot "{robot}"'
    assert session.handle("H^<Base>φ(B)").ok


def test_a_posture_of_the_wrong_length_is_located_at_its_key(tmp_path: Path) -> None:
    world = (data_dir("policies") / "worlds" / "experiment1.toml").read_text(encoding="utf-8")
    path = tmp_path / "w.toml"
    path.write_text(world + "\n[targets.stow]\njoints_deg = [0, 0, 0, 0]\n", encoding="utf-8")
    reply = ReplSession("pioneer2_edubot", str(path)).handle("H^<Manip>φ(stow)")
    assert not reply.ok
    line = len(world.splitlines()) + 3
    assert f"{path}:{line}:1: error: targets.stow.joints_deg: posture 'stow' has 4" in reply.text


def test_definitions_are_checked_once_per_session() -> None:
    session = ReplSession()
    for i in range(30):
        assert session.handle(f"m{i} = H^<Base>φ(B) ◁ H^<Manip>φ(line)").ok
    assert len(session._checked) == 30  # one check per definition, not one per input
