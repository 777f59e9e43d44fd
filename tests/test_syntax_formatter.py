"""The formatter: minimal parentheses, canonical spacing, ASCII, layout, comments, idempotence."""

from __future__ import annotations

from pathlib import Path

import pytest

from cbdsl.syntax import (
    format_expression,
    format_policy,
    parse_expression,
    parse_policy,
    same_shape,
)
from cbdsl.syntax.formatter import LINE_WIDTH

POLICIES = sorted((Path(__file__).resolve().parent.parent / "policies").glob("*.cb"))


@pytest.mark.parametrize(
    ("text", "canonical"),
    [
        ("a ◁ (b ◁ c)", "a ◁ b ◁ c"),
        ("(a ◁ b) ◁ c", "(a ◁ b) ◁ c"),
        ("((a ; b)) ; c", "(a ; b) ; c"),
        ("a ; (b ; c)", "a ; (b ; c)"),
        ("(a ◁ b) ; c", "a ◁ b ; c"),
        ("a ◁ (b ; c)", "a ◁ (b ; c)"),
        ("(a ; b) ◁ c", "(a ; b) ◁ c"),
        ("(a → b) → c", "(a → b) → c"),
        ("a → (b ⇌ c)", "a → (b ⇌ c)"),
        ("(a ◁ b) → (c ; d)", "a ◁ b → c ; d"),
        ("(a → b) ◁ c", "(a → b) ◁ c"),
        ("a ◁ (b → c)", "a ◁ (b → c)"),
        ("(a → b) ; c", "(a → b) ; c"),
        ("(((a)))", "a"),
        ("a->b<->c<|d;e", "a → b ⇌ c ◁ d ; e"),
    ],
)
def test_minimal_parentheses(text: str, canonical: str) -> None:
    e = parse_expression(text)
    assert format_expression(e) == canonical
    assert same_shape(parse_expression(canonical), e)


def test_atoms_are_written_tight_and_arguments_spaced() -> None:
    e = parse_expression(
        'M ^ < Base , Manip > φ [ θ_i , x / Θ , X ] ( B ,hold = ee,w=+0.50, s="q\\"" )'
    )
    assert format_expression(e) == 'M^<Base,Manip>φ[θ_i,x/Θ,X](B, hold=ee, w=0.5, s="q\\"")'
    assert format_expression(parse_expression("H^<B>φ()")) == "H^<B>φ"
    assert format_expression(parse_expression("move()")) == "move"


def test_ascii_spelling() -> None:
    e = parse_expression("M^<Base>φ[θ,θg/Θ] ◁ H^<Base>φ ⇌ a → b")
    assert (
        format_expression(e, ascii=True)
        == "M^<Base>phi[theta,theta_g/Theta] <| H^<Base>phi <-> a -> b"
    )
    assert format_expression(e, ascii=True).isascii()
    assert same_shape(parse_expression(format_expression(e, ascii=True)), e)


def test_numbers_and_strings_have_one_spelling() -> None:
    e = parse_expression(r'H^<B>φ(+1, 1., 1e3, 0.000001, "a\b", "\\")')
    assert format_expression(e) == r'H^<B>φ(1, 1.0, 1000.0, 1e-06, "a\\b", "\\")'


@pytest.mark.parametrize("path", POLICIES, ids=lambda p: p.name)
def test_shipped_policies_are_canonical_in_both_scripts(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    policy = parse_policy(text, file=str(path))
    assert format_policy(policy) == text
    ascii = format_policy(policy, ascii=True)
    assert same_shape(parse_policy(ascii), policy)
    assert format_policy(parse_policy(ascii)) == text


def test_layout_keeps_one_blank_line_and_drops_the_rest() -> None:
    text = "\n\n# top\n\n\n\nrobot r\nworld w\n\n\n\nmain = a\n\n\n"
    assert format_policy(parse_policy(text)) == "# top\n\nrobot r\nworld w\n\nmain = a\n"
    assert format_policy(parse_policy("")) == ""


def test_a_long_sequence_goes_one_step_per_line() -> None:
    steps = [f"move(target_number_{i}, posture)" for i in range(5)]
    text = "main = " + " → ".join(steps) + "\n"
    assert len(text) > LINE_WIDTH
    out = format_policy(parse_policy(text))
    assert out.splitlines() == [
        "main = move(target_number_0, posture)",
        *(f"    → move(target_number_{i}, posture)" for i in range(1, 5)),
    ]
    assert format_policy(parse_policy(out)) == out
    short = "main = a\n    → b\n"
    assert format_policy(parse_policy(short)) == "main = a → b\n"


def test_comments_between_steps_keep_their_steps() -> None:
    text = """\
move(to) = H^<Base>φ(to) ◁ H^<Manip>φ  # the base, subject to the arm
main = move(pickup)   # first
  # then the arm
  ⇌ H^<Manip>φ(grasp)
  → G^<Gripper>φ(close)   # and close
"""
    out = format_policy(parse_policy(text))
    assert (
        out
        == """\
move(to) = H^<Base>φ(to) ◁ H^<Manip>φ  # the base, subject to the arm
main = move(pickup)  # first
    # then the arm
    ⇌ H^<Manip>φ(grasp)
    → G^<Gripper>φ(close)  # and close
"""
    )
    assert format_policy(parse_policy(out)) == out


def test_comments_inside_a_one_line_statement_move_around_it() -> None:
    text = "main = (a  # one\n  # two\n  ; b)  # three\nrobot r\n"
    out = format_policy(parse_policy(text))
    assert out == "# two\nmain = a ; b  # one\n# three\nrobot r\n"
    assert format_policy(parse_policy(out)) == out
    p, q = parse_policy(text), parse_policy(out)
    assert [c.text for c in p.comments] != [] and sorted(c.text for c in p.comments) == sorted(
        c.text for c in q.comments
    )


def test_formatting_is_idempotent_on_awkward_layouts() -> None:
    text = """\
robot r   # robot
   world w
main =
  # what follows
  a ◁ (b
  # inside
  ; c)   # after c
  → d # d
  ⇌ ( e
  → f )
# trailing
"""
    once = format_policy(parse_policy(text))
    assert format_policy(parse_policy(once)) == once
    assert same_shape(parse_policy(once).statements, parse_policy(text).statements)
    assert sorted(c.text for c in parse_policy(once).comments) == sorted(
        c.text for c in parse_policy(text).comments
    )
