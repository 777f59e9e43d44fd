"""Inlining definitions into main."""

from __future__ import annotations

import pytest

from cbdsl.errors import CheckError
from cbdsl.syntax import (
    expand,
    expand_expression,
    format_expression,
    parse_expression,
    parse_policy,
)
from cbdsl.syntax.expand import MAX_EXPANDED_NODES


def test_calls_are_replaced_by_their_bodies_with_arguments_substituted() -> None:
    p = parse_policy(
        "move(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)\n"
        "grip(how) = G^<Gripper>φ(how, width=how)\n"
        "fetch(x) = move(x, stow) ⇌ H^<Manip>φ(grasp) → grip(close)\n"
        "main = fetch(pickup) → move(posture=carry, to=dropoff)\n",
        file="p.cb",
    )
    e = expand(p)
    assert format_expression(e) == (
        "(H^<Base>φ(pickup) ◁ H^<Manip>φ(stow) ⇌ H^<Manip>φ(grasp) → "
        "G^<Gripper>φ(close, width=close)) → H^<Base>φ(dropoff) ◁ H^<Manip>φ(carry)"
    )
    # the substituted target keeps the span of the call that named it
    first = e.steps[0].steps[0].subordinate
    assert first.args[0].text == "pickup" and first.args[0].span.line == 4
    assert first.span.line == 1  # the atom itself comes from the definition


def test_scoping_is_lexical() -> None:
    p = parse_policy("a(x) = H^<B>φ(x) ; b\nb = H^<B>φ(x)\nmain = a(A)\n")
    assert format_expression(expand(p)) == "H^<B>φ(A) ; H^<B>φ(x)"


def test_a_policy_that_does_not_check_is_not_expanded() -> None:
    with pytest.raises(CheckError) as info:
        expand(parse_policy("main = f\n"))
    assert "undefined name 'f'" in str(info.value)
    with pytest.raises(CheckError):
        expand(parse_policy("f = f\nmain = f\n"))
    with pytest.raises(CheckError) as info:
        expand(parse_policy("f = G^<G>φ\n"))
    assert "no main" in str(info.value)


def test_exponential_expansion_is_refused() -> None:
    defs = ["d0 = G^<G>φ"] + [f"d{i} = d{i - 1} ; d{i - 1}" for i in range(1, 25)]
    p = parse_policy("\n".join(defs) + "\nmain = d24\n")
    with pytest.raises(CheckError) as info:
        expand(p)
    assert str(MAX_EXPANDED_NODES) in str(info.value)


def test_expand_expression_with_definitions() -> None:
    defs = parse_policy("move(to) = H^<Base>φ(to)\n").definitions
    e = expand_expression(parse_expression("move(A) → move(B)"), defs)
    assert format_expression(e) == "H^<Base>φ(A) → H^<Base>φ(B)"
    with pytest.raises(CheckError):
        expand_expression(parse_expression("move"), defs)
