"""The REPL: sessions built one statement at a time, checked, shown, saved, loaded and run."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from prompt_toolkit.document import Document

from cbdsl.paths import data_dir
from cbdsl.repl import Buffer, Entry, ReplSession, needs_more, statement_key
from cbdsl.repl.completion import SessionCompleter, completions
from cbdsl.repl.console import run_lines
from cbdsl.syntax import format_policy, parse_policy, same_shape

EXPERIMENT1 = "M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)"


@pytest.fixture
def session() -> ReplSession:
    return ReplSession("pioneer2_edubot", "experiment1")


# ---------------------------------------------------------------- reading input


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("robot tiago", "robot"),
        ("world experiment2", "world"),
        ("option timeout = 30", "option:timeout"),
        ("main = H^<Base>φ(B)", "main"),
        ("move(to) = H^<Base>φ(to)", "def:move"),
        ("hold_line = H^<Manip>φ(line)", "def:hold_line"),
        ("H^<Base>φ(B, hold=ee)", None),
        ("move(B) ◁ M^<Manip>φ", None),
        ("robotic(x) = H^<Base>φ(x)", "def:robotic"),
    ],
)
def test_statements_are_told_from_expressions(text: str, key: str | None) -> None:
    assert statement_key(text) == key


@pytest.mark.parametrize(
    ("text", "more"),
    [
        ("H^<Base>φ(B)", False),
        ("H^<Base>φ(B) ◁", True),
        ("H^<Base>φ(B) <|", True),
        ("move(to) =", True),
        ("H^<Base>φ(B,", True),
        ("(H^<Base>φ(B) ; M^<Manip>φ", True),
        ("(H^<Base>φ(B) ; M^<Manip>φ)", False),
        ("a <-> b", False),
        ("a -> b  # a comment ending in an operator ->", False),
        ("move(to) =\n  H^<Base>φ(to)", False),
        ("move(B) @", True),
        ("move(B) @ {timeout = 30 s,", True),
        ("move(B) @ {timeout = 30 s}", False),
    ],
)
def test_unfinished_input_continues(text: str, more: bool) -> None:
    assert needs_more(text) is more


def test_buffer_keeps_file_order_and_replaces_in_place() -> None:
    b = Buffer.start("pioneer2_edubot", "experiment1")
    b = b.with_entry(Entry("main", "main = a"))
    b = b.with_entry(Entry("def:a", "a = H^<Base>φ(B)"))
    b = b.with_entry(Entry("option:timeout", "option timeout = 3"))
    b = b.with_entry(Entry("def:b", "b = H^<Manip>φ(line)"))
    b = b.with_entry(Entry("def:a", "a = H^<Base>φ(A)\n  ◁ b"))
    assert [e.key for e in b.entries] == [
        "robot",
        "world",
        "option:timeout",
        "def:a",
        "def:b",
        "main",
    ]
    assert b.get("def:a").text.startswith("a = H^<Base>φ(A)")
    assert list(b.lines_of("def:a")) == [4, 5]
    assert list(b.lines_of("main")) == [7]
    assert b.keys("def") == ("a", "b")
    assert b.without("def:b").keys("def") == ("a",)


# ---------------------------------------------------------------- checking as you type


def test_an_expression_becomes_main_and_is_echoed_canonically(session) -> None:
    reply = session.handle("M^<Base,Manip>phi <| H^<Base>phi(B, hold=ee) <| H^<Manip>phi(line)")
    assert reply.ok
    assert reply.text == f"main = {EXPERIMENT1}"
    assert session.buffer.has_main


def test_a_bad_resource_is_refused_with_its_position_and_choices(session) -> None:
    session.handle("H^<Base>φ(B)")
    before = session.buffer
    reply = session.handle("H^<Base>φ(B) ◁ H^<Arm>φ(line)")
    assert not reply.ok
    assert reply.text.startswith("<repl>:3:26: error: unknown resource 'Arm'")
    assert "valid choices: Base, Manip, Gripper" in reply.text
    assert "^~~" in reply.text
    assert session.buffer == before


def test_a_syntax_error_is_refused_with_expected_tokens(session) -> None:
    reply = session.handle("H^<Base>φ(B) H^<Manip>φ")
    assert not reply.ok
    assert reply.text.startswith("<repl>:3:")
    assert "expected" in reply.text
    assert not session.buffer.has_main


def test_a_definition_is_bound_when_typed(session) -> None:
    reply = session.handle("move(to) = H^<Base>φ(to) ◁ H^<Arm>φ(line)")
    assert not reply.ok
    assert reply.text.startswith("<repl>:3:31: error: unknown resource 'Arm'")
    reply = session.handle("reach(goal) = H^<Manip>φ(nowhere) ◁ H^<Base>φ(goal)")
    assert not reply.ok
    assert "world 'experiment1' has no target 'nowhere'" in reply.text
    assert "'goal'" not in reply.text  # a parameter is checked where it is called
    assert session.buffer.keys("def") == ()


def test_definitions_build_up_a_composition(session) -> None:
    assert session.handle("move(to) = H^<Base>φ(to) ◁ H^<Manip>φ(line)").ok
    assert session.handle("move(B) ◁ M^<Manip>φ").text == "main = move(B) ◁ M^<Manip>φ"
    expanded = session.handle(":expand")
    assert expanded.text == "(H^<Base>φ(B) ◁ H^<Manip>φ(line)) ◁ M^<Manip>φ"
    # a redefinition replaces the first, and main is checked against it
    reply = session.handle("move(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)")
    assert reply.ok, reply.text
    assert "move" in reply.text and "error" in reply.text  # main's call has one argument
    assert session.buffer.keys("def") == ("move",)
    assert not session.handle(":check").ok


def test_a_change_that_breaks_main_elsewhere_is_kept_and_reported(session) -> None:
    session.handle("H^<Base>φ(B)")
    reply = session.handle("world experiment2")
    assert reply.ok
    assert "unknown target 'B'" in reply.text or "'B'" in reply.text
    assert session.buffer.get("world").text == "world experiment2"
    assert session.handle("H^<Base>φ(pickup)").ok
    assert session.handle(":check").text == "ok: the session checks and binds"


def test_undo_and_drop(session) -> None:
    session.handle("H^<Base>φ(B)")
    session.handle("H^<Base>φ(A)")
    assert session.handle(":undo").ok
    assert session.buffer.get("main").text == "main = H^<Base>φ(B)"
    assert session.handle(":drop main").ok
    assert not session.buffer.has_main
    reply = session.handle(":drop nothing")
    assert not reply.ok and "sets nothing called 'nothing'" in reply.text
    while session.history:
        session.handle(":undo")
    assert not session.handle(":undo").ok


def test_a_bad_robot_is_refused_with_the_robots_there_are(session) -> None:
    reply = session.handle("robot nosuch")
    assert not reply.ok
    assert "valid choices: panda_rover, pioneer2_edubot, so100_rover, tiago" in reply.text
    assert session.buffer.get("robot").text == "robot pioneer2_edubot"


def test_one_statement_at_a_time(session) -> None:
    reply = session.handle("robot tiago\nworld experiment2")
    assert not reply.ok and "one statement at a time" in reply.text


def test_views(session) -> None:
    session.handle(EXPERIMENT1)
    assert session.handle(":show").text.splitlines()[2] == f"  3  main = {EXPERIMENT1}"
    tree = session.handle(":tree").text.splitlines()
    assert tree[0].startswith("subject_to ◁") and "controller M^<Base,Manip>φ" in tree[1]
    assert "H^<Manip>phi(line)" in session.handle(":fmt --ascii").text
    resources = session.handle(":resources").text
    assert "Manip (also Manipulator): arm, σ θ, τ Θ, grid 32 × 16 × 16 × 16 × 8" in resources
    assert "line  line (2, 3.3, 0.25)" in session.handle(":world").text
    assert "tiago" in session.handle(":robots").text
    assert "experiment2" in session.handle(":worlds").text
    assert "manipulability" in session.handle(":controllers").text
    assert ":run" in session.handle(":help").text
    assert session.handle(":help run").text.startswith(":run [--max-time S]")


def test_steps_take_their_own_settings(session) -> None:
    reply = session.handle("H^<Base>φ(B) @ {timeout = 30 s} → G^<Gripper>φ(open)")
    assert reply.ok, reply.text
    assert reply.text == "main = H^<Base>φ(B) @ {timeout = 30 s} → G^<Gripper>φ(open)"
    reply = session.handle("H^<Base>φ(B) @ {timeout = 30 s, wait = 2} → G^<Gripper>φ(open)")
    assert not reply.ok and "wait" in reply.text


def test_ascii_echo(session) -> None:
    assert session.handle(":ascii on").ok
    assert session.handle(EXPERIMENT1).text == (
        "main = M^<Base,Manip>phi <| H^<Base>phi(B, hold=ee) <| H^<Manip>phi(line)"
    )
    assert not session.handle(":ascii maybe").ok


def test_unknown_commands_list_the_commands(session) -> None:
    reply = session.handle(":frobnicate")
    assert not reply.ok
    assert "unknown command ':frobnicate'" in reply.text and ":run" in reply.text
    assert not session.handle(":show extra").ok
    assert not session.handle(":tree").ok  # no main yet
    assert session.handle(":quit").quit


# ---------------------------------------------------------------- files


def test_load_gives_the_policy_and_save_writes_it_back(session, tmp_path: Path) -> None:
    source = data_dir("policies") / "experiment2.cb"
    reply = session.handle(f":load {source}")
    assert reply.ok, reply.text
    original = parse_policy(source.read_text(encoding="utf-8"), file=str(source))
    loaded = session.policy()
    assert same_shape(loaded.statements, original.statements)
    out = tmp_path / "session.cb"
    assert session.handle(f":save {out}").ok
    assert out.read_text(encoding="utf-8") == format_policy(loaded)
    assert not session.handle(f":load {tmp_path / 'missing.cb'}").ok
    assert not session.handle(f":save {tmp_path / 'no' / 'such' / 'dir.cb'}").ok


# ---------------------------------------------------------------- running


def test_run_on_the_kinematic_backend(session, tmp_path: Path) -> None:
    session.handle("G^<Gripper>φ(open)")
    out, png = tmp_path / "run", tmp_path / "run.png"
    reply = session.handle(f":run --backend kinematic --max-time 5 --out {out} --plot {png}")
    assert reply.ok, reply.text
    assert (out / "summary.json").is_file() and png.stat().st_size > 0
    assert f"plot: {png}" in reply.text
    assert "converged (step 1)" in reply.text
    assert "main: converged after" in reply.text
    session.handle("G^<Gripper>φ(close)")  # nothing between the jaws: G fails
    reply = session.handle(":run --backend kinematic --max-time 5")
    assert not reply.ok and "closed on nothing" in reply.text
    assert not session.handle(":run --bogus").ok


def test_run_refuses_a_session_with_errors(session) -> None:
    session.handle("H^<Base>φ(B)")
    session.handle("world experiment2")  # B is not a target there
    reply = session.handle(":run --backend kinematic")
    assert not reply.ok and "not run" in reply.text


# ---------------------------------------------------------------- completion


@pytest.mark.parametrize(
    ("before", "expected"),
    [
        (":r", [":reset", ":resources", ":robots", ":run"]),
        ("H^<Ma", ["Manip", "Manipulator"]),
        ("H^<Base>φ(B) ◁ H^<", ["Base", "Gripper", "Manip", "Manipulator"]),
        ("H^<Base>φ(l", ["line"]),
        ("G^<Gripper>φ(c", ["close"]),
        ("", ["G", "H", "M", "main", "option", "robot", "world"]),
        (":run --", []),
        ("H^<Base>φ(B) @ {ti", ["timeout"]),
    ],
)
def test_completions(session, before: str, expected: list[str]) -> None:
    assert completions(session, before) == expected


def test_completions_include_definitions_and_follow_the_world(session) -> None:
    session.handle("move_to(t) = H^<Base>φ(t)")
    assert completions(session, "mo") == ["move_to"]
    session.handle("world experiment2")
    assert completions(session, "H^<Base>φ(pi") == ["pickup"]


def test_the_prompt_toolkit_completer_replaces_the_word(session) -> None:
    got = list(SessionCompleter(session).get_completions(Document("H^<Ma"), None))
    assert [(c.text, c.start_position) for c in got] == [("Manip", -2), ("Manipulator", -2)]
    got = list(SessionCompleter(session).get_completions(Document(":wo"), None))
    assert [(c.text, c.start_position) for c in got] == [(":world", -3), (":worlds", -3)]


# ---------------------------------------------------------------- scripts and the CLI


def test_a_script_joins_continued_lines_and_reports_rejections(session) -> None:
    out, err = io.StringIO(), io.StringIO()
    lines = ["move(to) = H^<Base>φ(to) ◁\n", "   H^<Manip>φ(line)\n", "move(Q)\n", ":show\n"]
    assert run_lines(session, lines, out, err) == 1
    assert "move(to) = H^<Base>φ(to) ◁ H^<Manip>φ(line)" in out.getvalue()
    assert "unknown target 'Q'" in err.getvalue() or "'Q'" in err.getvalue()
    assert "  4     H^<Manip>φ(line)" in out.getvalue()


def test_a_clean_script_exits_0_and_quit_stops_it(session) -> None:
    out, err = io.StringIO(), io.StringIO()
    assert run_lines(session, ["H^<Base>φ(B)\n", ":quit\n", "H^<Bad>φ\n"], out, err) == 0
    assert err.getvalue() == ""


def _cli(*args: str, stdin: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "cbdsl", "repl", *args],
        input=stdin,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_repl_from_a_policy_file() -> None:
    source = str(data_dir("policies") / "experiment1.cb")
    done = _cli(source, stdin=":expand\n:check\n")
    assert done.returncode == 0, done.stderr
    assert EXPERIMENT1 in done.stdout
    assert "ok: the session checks and binds" in done.stdout
    assert "Traceback" not in done.stderr


def test_cli_repl_bad_start_is_a_usage_error() -> None:
    done = _cli("--robot", "nosuch", stdin="")
    assert done.returncode == 2
    assert "<repl>:1:7: error: unknown robot 'nosuch'" in done.stderr
    assert "Traceback" not in done.stderr


# ---------------------------------------------------------------- a property


_INPUTS = st.sampled_from(
    [
        "H^<Base>φ(B)",
        "H^<Base>φ(Q)",
        "M^<Base,Manip>φ ◁ H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)",
        "move(to) = H^<Base>φ(to) ◁ H^<Manip>φ(line)",
        "move(to, p) = H^<Base>φ(to) ◁ H^<Manip>φ(p)",
        "move(B) → G^<Gripper>φ(open)",
        "move(A, line)",
        "option timeout = 5",
        "option timeout = -1",
        "option subject_to = search",
        "robot tiago",
        "robot pioneer2_edubot",
        "world open",
        "world experiment1",
        "H^<Base>φ(B",
        ":undo",
        ":drop move",
        ":drop main",
    ]
)


@given(st.lists(_INPUTS, max_size=12))
def test_the_session_is_always_a_parseable_policy(inputs: list[str]) -> None:
    """Whatever is typed, the session stays one parseable policy with one robot and world,
    a refused input changes nothing, and :undo steps back through the accepted ones."""
    s = ReplSession()
    for text in inputs:
        before = s.buffer
        reply = s.handle(text)
        policy = s.policy()
        assert len(policy.robots) == len(policy.worlds) == 1
        assert len(policy.statements) == len(s.buffer.entries)
        if not reply.ok and not text.startswith(":"):
            assert s.buffer == before
    seen = [s.buffer]
    while s.history:
        s.handle(":undo")
        seen.append(s.buffer)
    assert seen[-1] == Buffer.start("pioneer2_edubot", "experiment1")


def test_the_terminal_loop_reads_continues_and_quits(session) -> None:
    from prompt_toolkit.history import InMemoryHistory
    from prompt_toolkit.input import create_pipe_input
    from prompt_toolkit.output import DummyOutput

    from cbdsl.repl.console import interactive

    said: list[str] = []
    with create_pipe_input() as pipe:
        pipe.send_text("move(to) = H^<Base>φ(to) ◁\r  H^<Manip>φ(line)\rmove(B)\r:quit\r")
        status = interactive(
            session,
            said.append,
            terminal_input=pipe,
            terminal_output=DummyOutput(),
            history=InMemoryHistory(),
        )
    assert status == 0
    assert said[0].startswith("cbdsl repl: robot pioneer2_edubot, world experiment1.")
    assert said[1:] == ["move(to) = H^<Base>φ(to) ◁ H^<Manip>φ(line)", "main = move(B)"]
