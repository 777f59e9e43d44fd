"""Properties of the language: round trips, idempotence, and no input that breaks the parser.

* ``parse(fmt(tree)) == tree`` (spans aside) for random trees, in Unicode and ASCII;
* ``fmt`` is idempotent;
* random text and mutated shipped policies either parse (and then format and
  check cleanly) or raise a :class:`~cbdsl.errors.CbdslError` whose every
  diagnostic lies inside the input and renders.
"""

from __future__ import annotations

from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from cbdsl.errors import CbdslError
from cbdsl.source import Span
from cbdsl.syntax import (
    AnnotatedStep,
    Call,
    Concurrent,
    Controller,
    Definition,
    Keyword,
    MainDecl,
    Name,
    Number,
    OptionDecl,
    Policy,
    RobotDecl,
    SeqLink,
    SeqOp,
    Sequence,
    Signature,
    StepSetting,
    String,
    SubjectTo,
    Symbol,
    WorldDecl,
    check_policy,
    format_expression,
    format_policy,
    parse_expression,
    parse_policy,
    same_shape,
    symbol_names,
)

HERE = Span(line=1, column=1, end_line=1, end_column=2)
KEYWORDS = {"robot", "world", "option", "main", "phi", "φ"}
POLICY_TEXTS = [
    p.read_text(encoding="utf-8")
    for p in sorted((Path(__file__).resolve().parent.parent / "policies").glob("*.cb"))
] + [
    "robot pioneer2_edubot\nworld experiment2\noption retries = 3\n"
    "reach(goal) = H^<Manip>φ(goal) @ {timeout = 20 s}\n"
    "main = H^<Base>φ(B) ◁ H^<Manip>φ(stow) @ {timeout = 90}\n"
    "    ⇌ reach(grasp) @ {timeout = 1.5 min, retries = 2}\n"
    "    → G^<Gripper>φ(close)\n"
]
BREAKS = "\r\n\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"

# ---- random trees --------------------------------------------------------------------

identifiers = st.from_regex(r"[A-Za-zθΔé_][A-Za-z0-9_θé]{0,5}", fullmatch=True).filter(
    lambda s: s not in KEYWORDS
)
names = identifiers.map(lambda t: Name(text=t, span=HERE))
numbers = st.one_of(
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=False, allow_infinity=False),
).map(lambda v: Number(value=v, span=HERE))
strings = st.text(
    st.characters(blacklist_characters=BREAKS, blacklist_categories=("Cs",)), max_size=8
).map(lambda v: String(value=v, span=HERE))
values = st.one_of(names, numbers, strings)
keywords = st.builds(lambda n, v: Keyword(name=n, value=v, span=HERE), names, values)


@st.composite
def symbols(draw: st.DrawFn) -> Symbol:
    name = draw(st.one_of(st.sampled_from(symbol_names()), st.sampled_from(["q", "ξ", "foo"])))
    index = draw(st.one_of(st.none(), st.from_regex(r"[a-z0-9]{1,2}", fullmatch=True)))
    try:
        return Symbol(name=name, index=index, span=HERE)
    except ValueError:  # θ with subscript g reads back as θg: not a tree the text can hold
        return Symbol(name=name, span=HERE)


signatures = st.builds(
    lambda s, t: Signature(sigma=tuple(s), tau=tuple(t), span=HERE),
    st.lists(symbols(), max_size=3),
    st.lists(symbols(), max_size=3),
)
controllers = st.builds(
    lambda ty, rs, sig, args, kws: Controller(
        type=ty, resources=tuple(rs), signature=sig, args=tuple(args), kwargs=tuple(kws), span=HERE
    ),
    names,
    st.lists(names, min_size=1, max_size=3),
    st.one_of(st.none(), signatures),
    st.lists(values, max_size=3),
    st.lists(keywords, max_size=2),
)
calls = st.builds(
    lambda n, args, kws: Call(name=n, args=tuple(args), kwargs=tuple(kws), span=HERE),
    names,
    st.lists(values, max_size=2),
    st.lists(keywords, max_size=2),
)


units = st.one_of(st.none(), names)
step_settings = st.builds(
    lambda k, v, u: StepSetting(
        key=k, value=v, unit=u if isinstance(v, Number) else None, span=HERE
    ),
    names,
    values,
    units,
)


def _annotated(step) -> AnnotatedStep:
    return st.lists(step_settings, max_size=3).map(
        lambda ss: AnnotatedStep(step=step, settings=tuple(ss), op_span=HERE, span=HERE)
    )


def _sequence(steps: list, ops: list[SeqOp]) -> Sequence:
    links = tuple(SeqLink(op=op, span=HERE) for op in ops)
    return Sequence(steps=tuple(steps), links=links, span=HERE)


def _composites(children: st.SearchStrategy) -> st.SearchStrategy:
    return st.one_of(
        st.builds(
            lambda a, b: SubjectTo(subordinate=a, dominant=b, op_span=HERE, span=HERE),
            children,
            children,
        ),
        st.lists(children, min_size=2, max_size=3).map(
            lambda ms: Concurrent(members=tuple(ms), span=HERE)
        ),
        children.flatmap(_annotated),
        st.lists(children, min_size=2, max_size=4).flatmap(
            lambda steps: st.lists(
                st.sampled_from(SeqOp), min_size=len(steps) - 1, max_size=len(steps) - 1
            ).map(lambda ops: _sequence(steps, ops))
        ),
    )


expressions = st.recursive(st.one_of(controllers, calls), _composites, max_leaves=10)

statements = st.one_of(
    st.builds(lambda t: RobotDecl(target=t, span=HERE), st.one_of(names, strings)),
    st.builds(lambda t: WorldDecl(target=t, span=HERE), st.one_of(names, strings)),
    st.builds(lambda k, v: OptionDecl(key=k, value=v, span=HERE), names, values),
    st.builds(
        lambda n, ps, b: Definition(name=n, params=tuple(ps), body=b, span=HERE),
        names,
        st.lists(names, max_size=3),
        expressions,
    ),
    st.builds(lambda b: MainDecl(body=b, span=HERE), expressions),
)
policies = st.lists(statements, max_size=6).map(lambda ss: Policy(statements=tuple(ss), span=HERE))


@given(expressions, st.booleans())
def test_expression_round_trip(expr, ascii: bool) -> None:
    text = format_expression(expr, ascii=ascii)
    assert same_shape(parse_expression(text), expr)
    assert format_expression(parse_expression(text), ascii=ascii) == text


@given(policies, st.booleans())
def test_policy_round_trip_and_idempotence(policy: Policy, ascii: bool) -> None:
    text = format_policy(policy, ascii=ascii)
    again = parse_policy(text)
    assert same_shape(again, policy)
    assert format_policy(again, ascii=ascii) == text


# ---- no input breaks the parser ---------------------------------------------------------

ALPHABET = '()[]<>^,/;=#"\\\n\n  \tφθΘ◁→⇌|-+._0123456789abcxXHMGmainrobotworldoption'
noise = st.one_of(st.sampled_from(ALPHABET), st.characters())


def assert_parses_or_fails_inside(text: str) -> None:
    lines = text.splitlines() or [""]
    try:
        policy = parse_policy(text, file="fuzz.cb")
    except CbdslError as err:
        assert err.diagnostics
        for d in err.diagnostics:
            s = d.span
            assert s is not None, d
            assert 1 <= s.line <= s.end_line <= len(lines), (d, lines)
            assert 1 <= s.column <= len(lines[s.line - 1]) + 1, (d, lines[s.line - 1])
            assert s.end_column <= len(lines[s.end_line - 1]) + 2, d
            assert d.render(text)
        return
    check_policy(policy)
    formatted = format_policy(policy)
    reparsed = parse_policy(formatted)
    assert same_shape(reparsed.statements, policy.statements)
    assert format_policy(reparsed) == formatted


@settings(max_examples=1000)
@given(st.text(noise, max_size=60))
def test_random_text_only_raises_positioned_cbdsl_errors(text: str) -> None:
    assert_parses_or_fails_inside(text)


@st.composite
def mutated_policies(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(POLICY_TEXTS))
    for _ in range(draw(st.integers(1, 4))):
        at = draw(st.integers(0, len(text)))
        kind = draw(st.sampled_from(["insert", "delete", "replace"]))
        char = draw(noise)
        if kind == "insert":
            text = text[:at] + char + text[at:]
        elif kind == "delete":
            text = text[:at] + text[at + 1 :]
        else:
            text = text[:at] + char + text[at + 1 :]
    return text


@settings(max_examples=1000)
@given(mutated_policies())
def test_mutated_policies_only_raise_positioned_cbdsl_errors(text: str) -> None:
    assert_parses_or_fails_inside(text)


@given(st.text(noise, max_size=40))
def test_random_expressions_only_raise_cbdsl_errors(text: str) -> None:
    try:
        expr = parse_expression(text)
    except CbdslError as err:
        assert all(d.span is not None for d in err.diagnostics)
        return
    assert same_shape(parse_expression(format_expression(expr)), expr)


# ---- the shipped parser tables and tables built from the grammar agree ---------------------


def _both_ways(text: str, start: str) -> tuple[object, object]:
    """The result with the shipped tables and with tables built now (or the errors of each).

    The parser falls back to building tables when the shipped ones are stale, which
    would compare built tables with built ones: the shipped tables must be current."""
    from cbdsl.syntax.grammar import _shipped
    from cbdsl.syntax.parser import _run

    assert _shipped() is not None, (
        "the shipped tables are stale: run cbdsl.syntax.grammar's rewrite"
    )
    out = []
    for shipped in (True, False):
        try:
            out.append(_run(text, "x.cb", start, shipped=shipped))
        except CbdslError as err:
            out.append(("error", [d.render(text) for d in err.diagnostics]))
    return out[0], out[1]


@given(policies, st.booleans())
def test_shipped_tables_build_the_tree_built_tables_build(policy: Policy, ascii: bool) -> None:
    text = format_policy(policy, ascii=ascii)
    shipped, built = _both_ways(text, "policy")
    assert shipped == built  # spans included: the very same tree, and the same comments
    assert shipped[0] != "error"


@given(expressions, st.booleans())
def test_shipped_tables_agree_with_built_ones_on_expressions(expr, ascii: bool) -> None:
    text = format_expression(expr, ascii=ascii)
    shipped, built = _both_ways(text, "expression")
    assert shipped == built and shipped[0] != "error"


@settings(max_examples=300)
@given(mutated_policies())
def test_shipped_tables_agree_with_built_ones_on_mutated_policies(text: str) -> None:
    # the same tree, or the same messages: the expected tokens come from the tables
    shipped, built = _both_ways(text, "policy")
    assert shipped == built


def test_shipped_tables_agree_with_built_ones_on_every_shipped_policy() -> None:
    for text in POLICY_TEXTS:
        shipped, built = _both_ways(text, "policy")
        assert shipped == built and shipped[0] != "error"
