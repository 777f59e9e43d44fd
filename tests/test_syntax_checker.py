"""The checker: each kind of problem, all of them at once, and passes added by later stages."""

from __future__ import annotations

import pytest

from cbdsl.errors import CheckError, Diagnostic, Severity
from cbdsl.syntax import (
    DEFAULT_PASSES,
    Policy,
    check_expression,
    check_policy,
    errors_only,
    parse_expression,
    parse_policy,
    raise_for_errors,
)

HEADER = "robot r\nworld w\n"


def problems(body: str, header: str = HEADER) -> list[tuple[str, str, int | None, int | None]]:
    policy = parse_policy(header + body, file="p.cb")
    return [
        (
            d.severity.value,
            d.message,
            d.span.line if d.span else None,
            d.span.column if d.span else None,
        )
        for d in check_policy(policy)
    ]


def errors(body: str, header: str = HEADER) -> list[str]:
    return [m for sev, m, _l, _c in problems(body, header) if sev == "error"]


def test_a_good_policy_has_no_problems() -> None:
    body = (
        "move(to) = H^<Base>φ(to) ◁ H^<Manip>φ\nmain = move(A) → move(to=B) ⇌ G^<Gripper>φ(close)\n"
    )
    assert problems(body) == []


@pytest.mark.parametrize(
    ("header", "body", "message"),
    [
        ("world w\n", "main = a", "the policy names no robot"),
        ("robot r\n", "main = a", "the policy names no world"),
        (HEADER, "", "the policy names no main"),
        (HEADER + "robot q\n", "main = G^<G>φ", "a second robot declaration; the first is at 1:1"),
        (HEADER + "world q\n", "main = G^<G>φ", "a second world declaration; the first is at 2:1"),
        (HEADER, "main = G^<G>φ\nmain = G^<G>φ", "a second main declaration; the first is at 3:1"),
        (
            HEADER,
            "option a = 1\noption a = 2\nmain = G^<G>φ",
            "option 'a' is set twice; first at 3:8",
        ),
    ],
)
def test_header_problems(header: str, body: str, message: str) -> None:
    assert message in " | ".join(errors(body, header))


def test_missing_parts_are_reported_at_the_first_statement() -> None:
    text = "# header\n\nrobot r\nmain = G^<G>φ"
    (d,) = [d for d in check_policy(parse_policy(text, file="q.cb"))]
    assert (d.span.line, d.span.column) == (3, 1) and d.hint and "world" in d.hint
    assert d.render().startswith("q.cb:3:1: error: the policy names no world")
    # an empty policy is the one case with nothing to point at
    (only,) = {d.span.line for d in check_policy(parse_policy("\n# nothing\n", file="c.cb"))}
    assert only == 2  # a policy of comments: at its first comment
    empty = list(check_policy(parse_policy("\n\n", file="e.cb")))
    assert len(empty) == 3 and all(d.span is None for d in empty)


def test_definition_problems() -> None:
    body = "f(a, a) = H^<B>φ(a)\nf = G^<G>φ\nmain = f(1, 2)\n"
    got = problems(body)
    assert ("error", "parameter 'a' is listed twice", 3, 6) in got
    assert ("error", "'f' is defined twice; first at 3:1", 4, 1) in got


def test_unused_definitions_and_parameters_are_warnings() -> None:
    body = "f(a, b) = H^<B>φ(a)\ng = G^<G>φ\nmain = f(1, 2)\n"
    got = problems(body)
    assert ("warning", "parameter 'b' of 'f' is never used", 3, 6) in got
    assert ("warning", "definition 'g' is never used by main", 4, 1) in got
    assert errors(body) == []


def test_undefined_names_list_the_definitions_and_suggest_one() -> None:
    policy = parse_policy(HEADER + "move = G^<G>φ\nmain = mvoe → grab", file="p.cb")
    found = [d for d in check_policy(policy) if d.severity is Severity.ERROR]
    assert [d.message for d in found] == ["undefined name 'mvoe'", "undefined name 'grab'"]
    assert found[0].choices == ("move",) and found[0].hint == "did you mean 'move'?"
    assert found[1].hint is None


def test_parameters_and_controller_types_are_not_compositions() -> None:
    body = "f(to) = to → H\nmain = f(A)\n"
    assert errors(body) == [
        "'to' is a parameter of 'f' (a value such as a target name), not a composition",
        "'H' is a controller type; a controller is written H^<Resource>φ",
    ]


@pytest.mark.parametrize(
    ("call", "message"),
    [
        ("move(A, B, C)", "'move' takes 2 arguments (to, posture), not 3"),
        ("move(A)", "'move' is missing argument 'posture'; 'move' takes 2 arguments (to, posture)"),
        ("move", "'move' is missing arguments 'to' and 'posture'"),
        ("move(A, to=B)", "argument 'to' of 'move' is given twice"),
        ("move(A, speed=1)", "'move' has no parameter 'speed'"),
        ("stop(1)", "'stop' takes 0 arguments, not 1"),
    ],
)
def test_wrong_arity(call: str, message: str) -> None:
    body = (
        "move(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)\n"
        f"stop = G^<G>φ\nmain = {call} → stop\n"
    )
    assert any(message in e for e in errors(body))


def test_keyword_for_an_unknown_parameter_lists_the_parameters() -> None:
    policy = parse_policy(HEADER + "f(x) = H^<B>φ(x)\nmain = f(y=1)\n")
    (found,) = [d for d in errors_only(check_policy(policy)) if "no parameter" in d.message]
    assert found.choices == ("x",) and found.message == "'f' has no parameter 'y'"


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("f = f → G^<G>φ\nmain = f", "definition 'f' uses itself"),
        ("a = b\nb = c ; G^<G>φ\nc = a\nmain = a", "recursive definitions: 'a' → 'b' → 'c' → 'a'"),
        ("a = b\nb = a\nmain = a", "recursive definitions: 'a' → 'b' → 'a'"),
    ],
)
def test_recursion_direct_and_mutual(body: str, message: str) -> None:
    assert message in errors(body)


def test_each_cycle_is_reported_once() -> None:
    body = "a = b\nb = a\nc = d\nd = c\ne = e\nmain = a ; c ; e"
    found = [m for m in errors(body) if "recursive" in m or "uses itself" in m]
    assert len(found) == 3


def test_controller_problems() -> None:
    body = (
        "main = Q^<Base>φ ; H^<Base,Manip>φ ; M^<Base,Base>φ ; G^<G>φ(close, w=1, w=2) ; "
        "M^<B>φ[q,θ/θ_1,θ_1]"
    )
    got = errors(body)
    assert got == [
        "unknown controller type 'Q'",
        "H binds exactly one resource, not 2",
        "resource 'Base' is listed twice",
        "keyword argument 'w' is given twice",
        "unknown σ/τ symbol 'q'",
        "symbol 'θ_1' appears twice in τ",
    ]
    policy = parse_policy(HEADER + body)
    unknown = next(d for d in check_policy(policy) if "unknown controller" in d.message)
    assert unknown.choices == ("G", "H", "M")


def test_all_problems_of_a_file_at_once_sorted_by_position() -> None:
    body = "f = f\nmain = g → Q^<B>φ\nmain = h\n"
    found = check_policy(parse_policy("robot r\n" + body, file="p.cb"))
    assert len(found) >= 6
    positions = [(d.span.line, d.span.column) if d.span else (0, 0) for d in found]
    assert positions == sorted(positions)


def test_extra_passes_run_after_the_default_ones() -> None:
    def no_foo(policy: Policy):
        for d in policy.definitions:
            if d.name.text == "foo":
                yield Diagnostic(message="foo is banned", span=d.name.span, file=policy.file)

    policy = parse_policy(HEADER + "foo = G^<G>φ\nmain = foo\n")
    assert check_policy(policy) == []
    (d,) = check_policy(policy, passes=(*DEFAULT_PASSES, no_foo))
    assert d.message == "foo is banned"


def test_check_expression_against_given_definitions() -> None:
    defs = parse_policy("move(to) = H^<Base>φ(to)\n").definitions
    assert check_expression(parse_expression("move(A) → H^<B>φ"), defs) == []
    assert [d.message for d in check_expression(parse_expression("move(A)"))] == [
        "undefined name 'move'"
    ]
    found = [d.message for d in check_expression(parse_expression("move(A) → Q^<B>φ ; x"), defs)]
    assert found == ["unknown controller type 'Q'", "undefined name 'x'"]


def test_raise_for_errors_keeps_warnings_quiet() -> None:
    warning = Diagnostic(severity=Severity.WARNING, message="w")
    raise_for_errors([warning])
    with pytest.raises(CheckError) as info:
        raise_for_errors([warning, Diagnostic(message="e")])
    assert [d.message for d in info.value.diagnostics] == ["e"]
