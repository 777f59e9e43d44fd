"""The error root renders compiler-style diagnostics with positions and choices."""

from __future__ import annotations

import pytest

from cbdsl.errors import BindingError, CbdslError, CbdslIOError, Diagnostic, UsageError, words
from cbdsl.source import Span, excerpt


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
    from cbdsl.source import offsets

    text = "robot r\nmain = a\n  → b  # c\nend\n"
    one = Span(line=2, column=8, end_line=2, end_column=9)
    many = Span(line=2, column=1, end_line=3, end_column=6)
    assert text[slice(*offsets(text, one))] == "a"
    assert text[slice(*offsets(text, many))] == "main = a\n  → b"
