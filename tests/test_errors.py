"""The error root renders compiler-style diagnostics with positions and choices."""

from __future__ import annotations

import pytest

from cbdsl.errors import (
    BindingError,
    CbdslError,
    CbdslIOError,
    Diagnostic,
    UsageError,
    excerpt,
    terminal_safe,
    words,
)
from cbdsl.source import SourceLines, Span, offsets, source_lines


def test_words_reads_as_a_sentence() -> None:
    assert words([]) == ""
    assert words(["a"]) == "a"
    assert words(["a", "b", "c"]) == "a, b or c"
    assert words(["x", "y"], "and") == "x and y"


def test_span_location_and_cover() -> None:
    a = Span.point(3, 17, file="p.cb", width=4)
    b = Span(file="p.cb", line=3, column=2, end_line=4, end_column=5)
    assert a.location() == "p.cb:3:17"
    c = a.cover(b)
    assert (c.line, c.column, c.end_line, c.end_column) == (3, 2, 4, 5)
    assert Span.point(1, 1).location() == "1:1"


def test_span_rejects_zero_based_positions() -> None:
    with pytest.raises(ValueError):
        Span(line=0, column=1, end_line=1, end_column=2)


def test_excerpt_puts_caret_under_region() -> None:
    text = "main = H^<Base>φ\n\tx = G^<Gripper>φ\n"
    shown = excerpt(text, Span.point(1, 8, width=9))
    assert shown.splitlines() == ["    main = H^<Base>φ", " " * 11 + "^" + "~" * 8]
    tabbed = excerpt(text, Span.point(2, 6, width=1))
    assert tabbed.splitlines()[1] == "    \t    ^"
    assert excerpt(text, Span.point(9, 1)) == ""


def test_render_has_location_source_and_choices() -> None:
    err = BindingError(
        "unknown resource 'Arm'; robot pioneer2_edubot has: Base, Manip, Gripper",
        span=Span.point(1, 10, file="p.cb", width=3),
        choices=("Base", "Manip", "Gripper"),
    )
    text = err.render({"p.cb": "main = H^<Arm>φ\n"})
    lines = text.splitlines()
    assert lines[0] == (
        "p.cb:1:10: error: unknown resource 'Arm'; robot pioneer2_edubot has: Base, Manip, Gripper"
    )
    assert lines[1] == "    main = H^<Arm>φ"
    assert lines[2] == "             ^~~"
    assert lines[3] == "  valid choices: Base, Manip, Gripper"
    assert err.exit_code == 1
    assert isinstance(err, CbdslError)


def test_render_reads_the_file_when_no_text_given(tmp_path) -> None:
    f = tmp_path / "q.cb"
    f.write_text("abc def\n", encoding="utf-8")
    d = Diagnostic(message="bad", span=Span.point(1, 5, file=str(f), width=3))
    assert d.render().splitlines()[1:] == ["    abc def", "        ^~~"]


def test_many_diagnostics_in_one_error() -> None:
    diags = [
        Diagnostic(message="first", span=Span.point(1, 1, file="a.cb")),
        Diagnostic(message="second", file="b.cb"),
    ]
    err = CbdslError.from_diagnostics(diags)
    assert err.diagnostics == tuple(diags)
    assert str(err) == "a.cb:1:1: first\nb.cb: second"
    with pytest.raises(ValueError):
        CbdslError.from_diagnostics([])


def test_usage_and_io_errors_exit_with_two() -> None:
    assert UsageError("x").exit_code == 2
    assert CbdslIOError("x").exit_code == 2


def test_offsets_cut_out_exactly_the_spanned_text() -> None:
    text = "robot r\nmain = a\n  → b  # c\nend\n"
    one = Span(line=2, column=8, end_line=2, end_column=9)
    many = Span(line=2, column=1, end_line=3, end_column=6)
    assert text[slice(*offsets(text, one))] == "a"
    assert text[slice(*offsets(text, many))] == "main = a\n  → b"


# ---- the line index ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "",
        "\n",
        "a",
        "a\n",
        "a\nb",
        "a\r\nb\r\n",
        "\n\n",
        "a\rb\x0bc\x0cd\x1ce\x85f\u2028g\u2029",
        "x\r",
    ],
)
def test_the_line_index_has_the_lines_splitlines_has(text: str) -> None:
    lines = SourceLines(text)
    assert [lines.line(n) for n in range(1, len(lines) + 1)] == text.splitlines()
    assert lines.line(0) is None and lines.line(len(lines) + 1) is None
    kept = text.splitlines(keepends=True)
    for n in range(1, len(kept) + 1):  # each line starts where the ones before it end
        assert lines.offset(n, 1) == sum(len(line) for line in kept[: n - 1])
    assert lines.offset(len(kept) + 1, 1) == len(text)


def test_many_diagnostics_in_a_large_file_render_each_its_own_line() -> None:
    # 40,000 statements: every excerpt is its own line, found through the one index
    n = 40_000
    text = "".join(f"d{i} = H^<Base>φ(g{i})\n" for i in range(n))
    rendered = [
        Diagnostic(message=f"m{i}", span=Span.point(i + 1, 1, file="big.cb", width=len(f"d{i}")))
        for i in range(0, n, 7)
    ]
    for d in rendered:
        i = d.span.line - 1
        assert d.render(text).splitlines()[1:] == [
            f"    d{i} = H^<Base>φ(g{i})",
            "    ^" + "~" * (len(f"d{i}") - 1),
        ]
    assert source_lines(text) is source_lines(text)  # indexed once
    span = Span(line=n, column=1, end_line=n, end_column=3)
    assert text[slice(*offsets(text, span))] == f"d{n - 1}"[:2]


# ---- nothing reaches the terminal raw ----------------------------------------------------


@pytest.mark.parametrize(
    ("raw", "shown"),
    [
        ("\x1b[2J", "\\x1b[2J"),
        ("a\x00b\x07c\x7fd", "a\\x00b\\x07c\\x7fd"),
        ("\x9b31m", "\\x9b31m"),  # C1 CSI
        ("\u202eevil\u202c", "\\u202eevil\\u202c"),
        (
            "\u2066\u2067\u2068\u2069\u200e\u200f\u061c",
            "\\u2066\\u2067\\u2068\\u2069\\u200e\\u200f\\u061c",
        ),
        ("line\nbreak\r\u2028", "line\\x0abreak\\x0d\\u2028"),
        ("tab\tstays, φ ◁ θ₁ stay", "tab\tstays, φ ◁ θ₁ stay"),
    ],
)
def test_terminal_safe_escapes_what_a_terminal_would_act_on(raw: str, shown: str) -> None:
    assert terminal_safe(raw) == shown


def test_every_part_of_a_rendered_diagnostic_is_terminal_safe() -> None:
    evil = "\x1b[2J\u202e"
    text = f'robot "{evil}"\nmain = a\n'
    d = Diagnostic(
        message=f"unknown robot {evil}",
        span=Span(file=f"p{evil}.cb", line=1, column=7, end_line=1, end_column=7 + len(evil) + 2),
        expected=(f"'{evil}'",),
        choices=(evil,),
        hint=evil,
    )
    out = d.render(text)
    assert "\x1b" not in out and "\u202e" not in out
    assert out.count("\\x1b[2J\\u202e") == 6  # file, message, line, expected, choices, hint
    line, caret = out.splitlines()[1:3]
    assert line == '    robot "\\x1b[2J\\u202e"'
    # the caret still starts under the opening quote and ends under the closing one
    assert caret.index("^") == line.index('"') and len(caret) == len(line)
    err = CbdslError.from_diagnostics([d])
    assert "\x1b" not in str(err) and "\x1b" not in err.render({d.span.file: text})


def test_an_excerpt_with_an_escape_keeps_the_caret_on_the_character_after_it() -> None:
    text = "main = \x1b a ◁ b\n"
    shown = excerpt(text, Span.point(1, 10, width=1))  # the 'a' after ESC and a space
    line, caret = shown.splitlines()
    assert line[caret.index("^")] == "a"
