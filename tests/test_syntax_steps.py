"""Per-step settings, ``step @ {timeout = 30 s, retries = 2}``: syntax to binding."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from cbdsl.errors import CbdslSyntaxError
from cbdsl.syntax import (
    AnnotatedStep,
    Call,
    Concurrent,
    Controller,
    Number,
    Sequence,
    SubjectTo,
    check_policy,
    expand,
    format_expression,
    format_policy,
    outline_expression,
    parse_expression,
    parse_policy,
    same_shape,
    step_settings,
)

HEADER = "robot pioneer2_edubot\nworld experiment2\n"


def policy(body: str, extra: str = "") -> str:
    return f"{HEADER}{extra}main = {body}\n"


def diagnostics(text: str) -> list:
    return [d for d in check_policy(parse_policy(text, file="p.cb")) if d.severity == "error"]


# ---- syntax --------------------------------------------------------------------------


def test_a_step_with_settings_is_one_positioned_node() -> None:
    text = "a ⇌ reach(grasp) @ {timeout = 30 s, retries = 2} → c\n"
    seq = parse_expression(text, file="x.cb")
    assert isinstance(seq, Sequence) and len(seq.steps) == 3
    step = seq.steps[1]
    assert isinstance(step, AnnotatedStep) and isinstance(step.step, Call)
    col = text.index  # 0-based offsets: columns are one more
    assert (step.span.column, step.span.end_column) == (col("reach") + 1, col("}") + 2)
    assert (step.op_span.column, step.op_span.end_column) == (col("@") + 1, col("@") + 2)
    timeout, retries = step.settings
    assert (timeout.key.text, timeout.value.value, timeout.unit.text) == ("timeout", 30, "s")
    assert (timeout.span.column, timeout.span.end_column) == (col("timeout") + 1, col(",") + 1)
    assert (retries.key.text, retries.value.value, retries.unit) == ("retries", 2, None)
    assert step.setting("retries") is retries and step.setting("x") is None
    with pytest.raises(ValidationError):  # frozen
        step.settings = ()  # type: ignore[misc]


def test_settings_bind_looser_than_concurrency_and_subject_to() -> None:
    step = parse_expression("H^<Base>φ(B) ◁ H^<Manip>φ(p) ; G^<Gripper>φ @ {timeout = 3}\n")
    assert isinstance(step, AnnotatedStep) and isinstance(step.step, Concurrent)
    assert isinstance(step.step.members[0], SubjectTo)
    inner = parse_expression("a ◁ (b @ {timeout = 3})\n")
    assert isinstance(inner, SubjectTo) and isinstance(inner.dominant, AnnotatedStep)


def test_ascii_and_unicode_give_the_same_tree() -> None:
    uni = parse_expression("H^<Manip>φ ⇌ G^<Gripper>φ(close) @ {retries = 1}\n")
    asc = parse_expression("H^<Manip>phi <-> G^<Gripper>phi(close) @ {retries = 1}\n")
    assert same_shape(uni, asc)
    assert format_expression(uni, ascii=True) == (
        "H^<Manip>phi <-> G^<Gripper>phi(close) @ {retries = 1}"
    )


def test_a_step_goes_on_after_and_before_the_at_sign_and_inside_braces() -> None:
    text = policy("a\n    @ {timeout = 3,\n       retries = 1}\n    ⇌ b @\n    {timeout = 2 ms}")
    main = parse_policy(text).main
    assert main is not None and isinstance(main.body, Sequence)
    first, second = main.body.steps
    assert isinstance(first, AnnotatedStep) and len(first.settings) == 2
    assert isinstance(second, AnnotatedStep) and second.settings[0].unit.text == "ms"


@pytest.mark.parametrize(
    ("text", "words", "column"),
    [
        ("main = a @ b", "expected '{' after 'a @', not 'b'", 12),
        ("main = a @ {timeout 3}", "expected '='", 21),
        ("main = a @ {3 = 1}", "expected a step setting (timeout or retries)", 13),
        ("main = a @ {timeout = 3 s s}", "expected ',' or '}'", 27),
        ("main = a @ {timeout = }", "expected a value", 23),
        ("main = a @ {timeout = 1", "expected a unit (s, ms or min), ',' or '}' after '1'", 24),
    ],
)
def test_syntax_errors_in_step_settings_are_in_words(text: str, words: str, column: int) -> None:
    with pytest.raises(CbdslSyntaxError) as info:
        parse_policy(text, file="p.cb")
    (d,) = info.value.diagnostics
    assert words in d.message, d.message
    assert d.span.column == column
    assert "@" not in (d.expected[0] if d.expected else "") or "'{'" in d.expected


def test_the_operator_error_lists_the_at_sign_but_keeps_its_headline() -> None:
    with pytest.raises(CbdslSyntaxError) as info:
        parse_policy("main = H^<Base>φ H^<Manip>φ", file="p.cb")
    (d,) = info.value.diagnostics
    assert d.message.startswith("expected an operator (◁, ;, → or ⇌) or the end of the line")
    assert "'@'" in d.expected


# ---- formatting ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "canonical"),
    [
        ("a@{timeout=30s,retries=2}", "a @ {timeout = 30 s, retries = 2}"),
        ("a ; b @ {}", "a ; b @ {}"),
        ("a ◁ (b @ {timeout = 1})", "a ◁ (b @ {timeout = 1})"),
        ("(a → b) @ {timeout = 1}", "(a → b) @ {timeout = 1}"),
        ("(a @ {timeout = 1}) @ {retries = 1}", "(a @ {timeout = 1}) @ {retries = 1}"),
        ("a → (b @ {timeout = +2.})", "a → b @ {timeout = 2.0}"),
    ],
)
def test_settings_format_canonically(text: str, canonical: str) -> None:
    expr = parse_expression(text + "\n")
    assert format_expression(expr) == canonical
    again = parse_expression(canonical + "\n")
    assert same_shape(again, expr)
    assert format_expression(again) == canonical


def test_a_long_sequence_breaks_with_its_settings_on_each_step() -> None:
    steps = " ⇌ ".join(f"H^<Manip>φ(goal{i}) @ {{timeout = {i + 1} s}}" for i in range(4))
    text = format_policy(parse_policy(policy(steps)))
    assert "\n    ⇌ H^<Manip>φ(goal1) @ {timeout = 2 s}\n" in text
    assert format_policy(parse_policy(text)) == text


def test_the_outline_shows_the_settings() -> None:
    lines = outline_expression(parse_expression('a(" @ x") @ {timeout = 2 s}\n'))
    assert lines.splitlines()[0].startswith("step @ {timeout = 2 s}  ")
    assert lines.splitlines()[1].lstrip().startswith('call a(" @ x")')


# ---- checking ------------------------------------------------------------------------------


def test_well_formed_settings_check_clean_and_read_in_seconds() -> None:
    text = policy(
        "a @ {timeout = 1.5 min} ⇌ a @ {timeout = 250 ms, retries = 0}", "a = H^<Manip>φ\n"
    )
    assert diagnostics(text) == []
    main = parse_policy(text).main
    assert main is not None
    first, second = main.body.steps
    assert step_settings(first) == {"timeout": 90.0}
    assert step_settings(second) == {"timeout": 0.25, "retries": 0}


@pytest.mark.parametrize(
    ("body", "message", "at", "choices"),
    [
        ("a ⇌ a @ {tmeout = 3}", "unknown step setting 'tmeout'", "tmeout", ("retries", "timeout")),
        ("a ⇌ a @ {timeout = 3 h}", "unknown unit 'h' for timeout", "h}", ("s", "ms", "min")),
        ("a ⇌ a @ {timeout = 0}", "timeout takes a positive duration", "0", ()),
        ("a ⇌ a @ {timeout = fast}", "timeout takes a positive duration", "fast", ()),
        ("a ⇌ a @ {retries = 1.5}", "retries takes a whole number ≥ 0", "1.5", ()),
        ("a ⇌ a @ {retries = -1}", "retries takes a whole number ≥ 0", "-1", ()),
        ("a ⇌ a @ {retries = 2 s}", "retries is a count and takes no unit", "s}", ()),
        ("a ⇌ a @ {retries = 1, retries = 2}", "'retries' is given twice", "retries = 2", ()),
        ("a → a @ {retries = 1}", "this step is not reached by ⇌", "retries", ()),
        ("a @ {retries = 1} ⇌ a", "this step is not reached by ⇌", "retries", ()),
        ("a @ {retries = 1}", "this step is not reached by ⇌", "retries", ()),
        ("a ◁ (a @ {timeout = 1})", "(→, ⇌), not inside ◁", "@", ()),
        ("a ; (a @ {timeout = 1})", "not inside ;", "@", ()),
        ("(a @ {timeout = 1}) @ {timeout = 2}", "not a step that already has settings", "@", ()),
        ("a ◁ timed", "'timed' is a step with settings", "timed", ()),
        ("a → twice", "'twice' has its own retries, and this step is not", "twice", ()),
    ],
)
def test_bad_settings_are_errors_at_their_place(body, message, at, choices) -> None:
    defs = "a = H^<Manip>φ\ntimed = H^<Manip>φ @ {timeout = 1}\ntwice = a @ {retries = 2}\n"
    text = policy(body, defs)
    found = [d for d in diagnostics(text) if message in d.message]
    assert found, [d.message for d in diagnostics(text)]
    (d,) = found
    column = len("main = ") + body.index(at) + 1
    assert (d.span.line, d.span.column) == (6, column)
    assert d.choices == choices
    assert d.render(text).startswith(f"p.cb:6:{column}: error: ")


def test_a_misspelt_setting_gets_a_did_you_mean() -> None:
    (d,) = diagnostics(policy("a @ {timout = 3}", "a = H^<Manip>φ\n"))
    assert d.hint == "did you mean 'timeout'?"


# ---- expansion -------------------------------------------------------------------------------


def test_settings_survive_expansion_and_a_calls_settings_win() -> None:
    text = policy(
        "move(B) ⇌ reach(grasp) @ {retries = 1} → reach(carry) @ {timeout = 5 s}",
        "move(to) = H^<Base>φ(to)\nreach(goal) = H^<Manip>φ(goal) @ {timeout = 20 s}\n",
    )
    assert diagnostics(text) == []
    main = expand(parse_policy(text))
    assert isinstance(main, Sequence)
    first, second, third = main.steps
    assert isinstance(first, Controller)
    assert isinstance(second, AnnotatedStep) and isinstance(second.step, Controller)
    assert second.step.args[0].text == "grasp"
    assert step_settings(second) == {"timeout": 20.0, "retries": 1}
    assert isinstance(third, AnnotatedStep) and step_settings(third) == {"timeout": 5.0}
    assert isinstance(third.settings[0].value, Number)
