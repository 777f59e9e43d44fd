"""The parser: every construct, the thesis's formulas, precedence, spans, line ends, errors."""

from __future__ import annotations

import pytest

from cbdsl.errors import CbdslError, CbdslSyntaxError
from cbdsl.syntax import (
    Call,
    Concurrent,
    Controller,
    Definition,
    MainDecl,
    Name,
    Number,
    OptionDecl,
    RobotDecl,
    SeqOp,
    Sequence,
    String,
    SubjectTo,
    WorldDecl,
    iter_expressions,
    parse_expression,
    parse_policy,
    same_shape,
)
from cbdsl.syntax.parser import MAX_NESTING


def tree(expr) -> object:
    """A compact picture of an expression: atoms by type and resources, operators as tuples."""
    if isinstance(expr, Controller):
        return f"{expr.type.text}<{','.join(r.text for r in expr.resources)}>"
    if isinstance(expr, Call):
        return expr.name.text
    if isinstance(expr, SubjectTo):
        return ("◁", tree(expr.subordinate), tree(expr.dominant))
    if isinstance(expr, Concurrent):
        return (";", *(tree(m) for m in expr.members))
    assert isinstance(expr, Sequence)
    out: list[object] = [tree(expr.steps[0])]
    for link, step in zip(expr.links, expr.steps[1:], strict=True):
        out += [link.op.symbol, tree(step)]
    return ("seq", *out)


def sig(expr: Controller) -> tuple[list[str], list[str]]:
    assert expr.signature is not None
    spell = [
        [s.name + (f"_{s.index}" if s.index else "") for s in side]
        for side in (expr.signature.sigma, expr.signature.tau)
    ]
    return spell[0], spell[1]


# ---- precedence and associativity ---------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a ◁ b ◁ c", ("◁", "a", ("◁", "b", "c"))),
        ("(a ◁ b) ◁ c", ("◁", ("◁", "a", "b"), "c")),
        ("a ; b ; c", (";", "a", "b", "c")),
        ("(a ; b) ; c", (";", (";", "a", "b"), "c")),
        ("a ◁ b ; c", (";", ("◁", "a", "b"), "c")),
        ("a ; b ◁ c", (";", "a", ("◁", "b", "c"))),
        ("a ◁ (b ; c)", ("◁", "a", (";", "b", "c"))),
        ("a → b ⇌ c → d", ("seq", "a", "→", "b", "⇌", "c", "→", "d")),
        ("a → (b → c)", ("seq", "a", "→", ("seq", "b", "→", "c"))),
        ("a ; b → c ◁ d", ("seq", (";", "a", "b"), "→", ("◁", "c", "d"))),
        ("a ◁ b → c", ("seq", ("◁", "a", "b"), "→", "c")),
        ("(a → b) ◁ c", ("◁", ("seq", "a", "→", "b"), "c")),
        ("((a))", "a"),
    ],
)
def test_precedence_and_associativity(text: str, expected: object) -> None:
    assert tree(parse_expression(text)) == expected


def test_ascii_spelling_gives_the_identical_tree() -> None:
    unicode = "M^<Base,Manip>φ[θ_i,x/Θ,X] ◁ H^<Base>φ(B) ◁ H^<Manip>φ[θg/] → a ⇌ b ; c"
    ascii = (
        "M^<Base,Manip>phi[theta_i,x/Theta,X] <| H^<Base>phi(B) <| H^<Manip>phi[theta_g/] "
        "-> a <-> b ; c"
    )
    u, a = parse_expression(unicode), parse_expression(ascii)
    assert same_shape(u, a)
    assert u.model_dump(exclude={"span"}) != {}


# ---- the thesis's formulas, transcribed ----------------------------------------------


def test_thesis_4_1_3_1_hierarchical_parallel_composition() -> None:
    text = (
        "M^<Base,Manipulator>φ[θ_i,x_j/Θ_i,X_j] ◁ H^<Base>φ[x_j/X_j] ◁ "
        "(H^<Manipulator>φ[θ_i/θ_i] ; M^<Manipulator>φ[θ_i/θ_i])"
    )
    e = parse_expression(text)
    assert tree(e) == (
        "◁",
        "M<Base,Manipulator>",
        ("◁", "H<Base>", (";", "H<Manipulator>", "M<Manipulator>")),
    )
    assert sig(e.subordinate) == (["θ_i", "x_j"], ["Θ_i", "X_j"])
    assert sig(e.dominant.subordinate) == (["x_j"], ["X_j"])


def test_thesis_4_1_3_2_sequential_composition() -> None:
    text = (
        "(H^<Base>φ[x_j/X_j] ◁ H^<Manipulator>φ[θ_i/θ_i]) ⇌ H^<Manipulator>φ[θ_i/Θ_i] "
        "→ G^<Gripper>φ[θ_g/θ_g]"
    )
    e = parse_expression(text)
    assert tree(e) == (
        "seq",
        ("◁", "H<Base>", "H<Manipulator>"),
        "⇌",
        "H<Manipulator>",
        "→",
        "G<Gripper>",
    )
    assert [link.op for link in e.links] == [SeqOp.RETRY, SeqOp.THEN]
    assert sig(e.steps[2]) == (["θg"], ["θg"])  # θ_g is the gripper symbol θg


def test_thesis_4_3_composition_with_its_double_parentheses() -> None:
    text = (
        "M^<Base,Manipulator>φ[θ_i,x_j/θ_i,X_j] ◁ H^<Base>φ[x_j/X_j] ◁ "
        "((H^<Manipulator>φ[θ_i/θ_i] ; M^<Manipulator>φ[θ_i/θ_i]))"
    )
    assert tree(parse_expression(text)) == (
        "◁",
        "M<Base,Manipulator>",
        ("◁", "H<Base>", (";", "H<Manipulator>", "M<Manipulator>")),
    )


def test_thesis_experiment_1_with_sigma_and_tau() -> None:
    # 5.2.2: σ only; the thesis leaves τ empty
    e = parse_expression(
        "M^<Base,Manipulator>φ[θ_i,X_j/] ◁ H^<Base>φ[X_j/] ◁ H^<Manipulator>φ[θ_i/]"
    )
    assert tree(e) == ("◁", "M<Base,Manipulator>", ("◁", "H<Base>", "H<Manipulator>"))
    assert sig(e.subordinate) == (["θ_i", "X_j"], [])
    assert sig(e.dominant.dominant) == (["θ_i"], [])


# As the thesis sets it: three lines, each but the last ending with an operator.
EXPERIMENT_2 = (
    "(H^<Base>φ[X_j/] ◁ H^<Manipulator>φ[θ_i/]) ⇌ H^<Manipulator>φ[θ_i/] → G^<Gripper>φ[θ_g/] →\n"
    "H^<Manipulator>φ[θ_i/] → (H^<Base>φ[X_j/] ◁ H^<Manipulator>φ[θ_i/]) ⇌ "
    "H^<Manipulator>φ[θ_i/] → G^<Gripper>φ[θ_g/] →\n"
    "H^<Manipulator>φ[θ_i/] → (H^<Base>φ[X_j/] ◁ H^<Manipulator>φ[θ_i/])\n"
)


def test_thesis_experiment_2_the_long_sequence_over_three_lines() -> None:
    e = parse_expression(EXPERIMENT_2)
    move = ("◁", "H<Base>", "H<Manipulator>")
    assert tree(e) == (
        "seq",
        move,
        "⇌",
        "H<Manipulator>",
        "→",
        "G<Gripper>",
        "→",
        "H<Manipulator>",
        "→",
        move,
        "⇌",
        "H<Manipulator>",
        "→",
        "G<Gripper>",
        "→",
        "H<Manipulator>",
        "→",
        move,
    )
    assert e.span.line == 1 and e.span.end_line == 3


def test_design_card_example() -> None:
    e = parse_expression("H^<Base>φ ◁ (H^<Manip>φ ; M^<Manip>φ) → G^<Gripper>φ(close)")
    assert tree(e) == ("seq", ("◁", "H<Base>", (";", "H<Manip>", "M<Manip>")), "→", "G<Gripper>")


# ---- atoms -----------------------------------------------------------------------------


def test_controller_atom_parts() -> None:
    e = parse_expression('G^<Gripper>φ[θg/θg](close, width=0.02, force=-3, note="a \\"b\\"", n=+2)')
    assert isinstance(e, Controller)
    assert e.type.text == "G" and [r.text for r in e.resources] == ["Gripper"]
    assert [type(a) for a in e.args] == [Name] and e.args[0].text == "close"
    values = {k.name.text: k.value for k in e.kwargs}
    assert values["width"] == Number(value=0.02, span=values["width"].span)
    assert isinstance(values["force"].value, int) and values["force"].value == -3
    assert isinstance(values["note"], String) and values["note"].value == 'a "b"'
    assert values["n"].value == 2


def test_numbers_keep_int_and_float_apart() -> None:
    e = parse_expression("H^<B>φ(1, 1.0, 1e3, .5, -0.25, 7.)")
    got = [(type(a.value), a.value) for a in e.args]
    assert got == [
        (int, 1),
        (float, 1.0),
        (float, 1000.0),
        (float, 0.5),
        (float, -0.25),
        (float, 7.0),
    ]


def test_string_escapes_and_backslashes() -> None:
    e = parse_expression(r'H^<B>φ("C:\robots\x.toml", "q\"q", "b\\s")')
    assert [a.value for a in e.args] == [r"C:\robots\x.toml", 'q"q', "b\\s"]


def test_calls_with_and_without_arguments() -> None:
    e = parse_expression("move(A, posture=stow) → grasp → stow()")
    steps = e.steps
    assert [s.name.text for s in steps] == ["move", "grasp", "stow"]
    assert steps[0].args[0].text == "A" and steps[0].kwargs[0].name.text == "posture"
    assert steps[1].args == () and steps[2].args == ()


def test_hold_keyword_is_parsed_as_an_ordinary_keyword() -> None:
    e = parse_expression("H^<Base>φ(B, hold=ee)")
    assert e.kwargs[0].name.text == "hold" and e.kwargs[0].value.text == "ee"


@pytest.mark.parametrize(
    ("written", "name", "index"),
    [
        ("θ", "θ", None),
        ("theta", "θ", None),
        ("Θ", "Θ", None),
        ("Theta", "Θ", None),
        ("θ_i", "θ", "i"),
        ("theta_2", "θ", "2"),
        ("θg", "θg", None),
        ("θ_g", "θg", None),
        ("theta_g", "θg", None),
        ("theta_g_1", "θg", "1"),
        ("x_j", "x", "j"),
        ("X", "X", None),
        ("q", "q", None),
        ("θ_", "θ_", None),
        ("θᵢ", "θ", "i"),
        ("x₁₂", "x", "12"),
        ("qᵢ", "qᵢ", None),
    ],
)
def test_symbols_resolve_to_canonical_names(written: str, name: str, index: str | None) -> None:
    e = parse_expression(f"H^<B>φ[{written}/]")
    (s,) = e.signature.sigma
    assert (s.name, s.index) == (name, index)


def test_signature_sides_may_be_empty() -> None:
    for text, sides in [("[θ/]", (1, 0)), ("[/Θ]", (0, 1)), ("[/]", (0, 0)), ("[θ,x/Θ,X]", (2, 2))]:
        e = parse_expression(f"M^<Base>φ{text}")
        assert (len(e.signature.sigma), len(e.signature.tau)) == sides


# ---- policies ----------------------------------------------------------------------------

POLICY = """\
# a header comment
robot pioneer2_edubot
world "worlds/my world.toml"  # a path
option subject_to = projection
option timeout = 30.5
move(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)
grasp = G^<Gripper>φ(close)

main = move(A, stow)
    ⇌ grasp
"""


def test_policy_statements_in_order() -> None:
    p = parse_policy(POLICY, file="p.cb")
    kinds = [type(s) for s in p.statements]
    assert kinds == [RobotDecl, WorldDecl, OptionDecl, OptionDecl, Definition, Definition, MainDecl]
    assert p.robot.target.text == "pioneer2_edubot"
    assert isinstance(p.world.target, String) and p.world.target.value == "worlds/my world.toml"
    assert p.option("timeout").value.value == 30.5
    move = p.definition("move")
    assert [q.text for q in move.params] == ["to", "posture"]
    assert p.definition("grasp").params == ()
    assert tree(p.main.body) == ("seq", "move", "⇌", "grasp")
    assert p.file == "p.cb" and p.definition("nope") is None and p.option("nope") is None


def test_comments_are_kept_with_their_place() -> None:
    p = parse_policy(POLICY)
    assert [(c.text, c.own_line, c.span.line, c.span.column) for c in p.comments] == [
        (" a header comment", True, 1, 1),
        (" a path", False, 3, 31),
    ]


def test_spans_are_one_based_and_name_the_file() -> None:
    p = parse_policy("robot r\nmain = H^<Base,Manip>φ(B)\n", file="x.cb")
    atom = p.main.body
    assert (atom.span.line, atom.span.column, atom.span.end_line, atom.span.end_column) == (
        2,
        8,
        2,
        26,
    )
    base, manip = atom.resources
    assert (base.span.column, base.span.end_column, manip.span.column) == (11, 15, 16)
    assert all(n.span.file == "x.cb" for n in (atom, base, manip, p.robot))
    assert p.span.line == 1 and p.span.end_line == 2


def test_parenthesised_expression_span_covers_the_parentheses() -> None:
    e = parse_expression("(a ; b) ◁ c")
    assert (e.subordinate.span.column, e.subordinate.span.end_column) == (1, 8)
    assert (e.op_span.column, e.op_span.end_column) == (9, 10)


def test_every_node_carries_a_span_inside_the_text() -> None:
    text = EXPERIMENT_2
    e = parse_expression(text)
    lines = text.splitlines()
    for node in iter_expressions(e):
        s = node.span
        assert 1 <= s.line <= s.end_line <= len(lines)
        assert 1 <= s.column <= len(lines[s.line - 1]) + 1


# ---- line ends ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "main = a →\n  b",
        "main = a\n  → b",
        "main = a\n\n  # between\n  → b",
        "main = H^<Base,\n  Manip>φ(\n A) → b",
        "main =\n a → b",
        "\n\n# lead\n\nmain = a → b\n\n\n",
        "main = a → b  # trailing, no newline at the end",
        "main = a → b\r\n",
    ],
)
def test_a_statement_goes_on_across_lines_where_it_must(text: str) -> None:
    p = parse_policy(text)
    assert len(p.statements) == 1 and tree(p.main.body)[0] == "seq"


def test_a_line_end_ends_a_statement() -> None:
    p = parse_policy("robot r\nworld w\nmain = a\nb = c")
    assert [type(s) for s in p.statements] == [RobotDecl, WorldDecl, MainDecl, Definition]


def test_keywords_are_not_names_but_phi_is_only_a_keyword() -> None:
    p = parse_policy("robots = a\nmainly = b\nphix = c\nmain = robots ; mainly ; phix")
    assert [d.name.text for d in p.definitions] == ["robots", "mainly", "phix"]
    with pytest.raises(CbdslSyntaxError):
        parse_policy("main = main")


def test_empty_and_comment_only_policies_parse() -> None:
    assert parse_policy("").statements == ()
    p = parse_policy("# nothing here\n\n   \n")
    assert p.statements == () and len(p.comments) == 1


# ---- errors --------------------------------------------------------------------------------


def error(text: str, start: str = "policy") -> CbdslSyntaxError:
    with pytest.raises(CbdslSyntaxError) as info:
        if start == "policy":
            parse_policy(text, file="p.cb")
        else:
            parse_expression(text, file="<expr>")
    return info.value


def test_missing_operator_names_the_operators_in_words() -> None:
    err = error("main = H^<Base>φ H^<Manip>φ")
    (d,) = err.diagnostics
    assert d.message.startswith("expected an operator (◁, ;, → or ⇌) or the end of the line")
    assert "after 'H^<Base>φ'" in d.message and "not 'H'" in d.message
    assert (d.span.line, d.span.column) == (1, 18)
    assert {"'◁'", "';'", "'→'", "'⇌'"} <= set(d.expected)
    text = err.render({"p.cb": "main = H^<Base>φ H^<Manip>φ"})
    assert text.splitlines()[:3] == [
        "p.cb:1:18: error: " + d.message,
        "    main = H^<Base>φ H^<Manip>φ",
        "                     ^",
    ]


def test_every_terminal_of_the_grammar_has_words() -> None:
    from cbdsl.syntax.messages import describe_expected
    from cbdsl.syntax.parser import lark_terminals

    terminals, _ignored = lark_terminals()
    for t in [*(t.name for t in terminals), "$END"]:
        for ascii in (False, True):
            _headline, items = describe_expected({t}, "value", ascii)
            assert items and all(t not in word for word in items), (t, items)
    assert describe_expected({"PHI_ASCII", "PHI"}, "value", True)[1] == ["'phi'"]


def test_hints_for_likely_slips() -> None:
    (d,) = error("main = a <- b").diagnostics
    assert d.hint and "'<->'" in d.hint
    (d,) = error("robot r\nworld w\nmain = a\n  b\n").diagnostics
    assert (d.span.line, d.hint is not None) == (4, True) and "next line" in d.hint


def test_ascii_input_gets_ascii_operators_in_messages() -> None:
    (d,) = error("main = a b").diagnostics
    assert "(<|, ;, -> or <->)" in d.message


@pytest.mark.parametrize(
    ("text", "words", "column"),
    [
        ("main = H^<>φ", "expected a resource name after '<'", 11),
        ("main = H^<Base φ", "expected ',' or '>'", 16),
        ("main = a ◁", "expected a composition", 11),
        ("main = (a ; b", "expected ')' after 'a ; b'", 14),
        ("robot", "expected a robot name or a quoted path after 'robot'", 6),
        ("world 3", "expected a world name or a quoted path after 'world', not '3'", 7),
        ("main = H^<B>φ[θ", "expected '/' or ',' after 'θ'", 16),
        ("main = H^<B>φ(x=)", "expected a value (a name, a number or a quoted string)", 17),
        ("f(a b) = x", "expected ',' or ')'", 5),
        ("main = a $ b", "unexpected character '$'", 10),
        ("main = a @ b", "expected '{' after 'a @', not 'b'", 12),
        ('robot "abc', "unterminated string", 7),
        ("main = a\u00a0b", "unexpected character U+00A0 (no-break space)", 9),
        ("main ?", "unexpected character '?'; expected '='", 6),
        ("→ a", "expected a statement (robot, world, option, main or a definition)", 1),
        ("main = f(a=1, b)", "a positional argument cannot follow a keyword argument", 15),
        ("main = f(" + "9" * 5000 + ")", "is too long", 10),
        ("main = f(1e999)", "the number 1e999 is too large", 10),
    ],
)
def test_syntax_errors_in_words(text: str, words: str, column: int) -> None:
    (d,) = error(text).diagnostics
    assert words in d.message
    assert d.span.column == column and d.span.line == 1
    for term in ("NAME", "RPAREN", "_NL", "$END", "LSQUARE", "SUBJECT_TO"):
        assert term not in d.message and all(term not in e for e in d.expected)


def test_names_are_described_by_their_role_after_earlier_statements_too() -> None:
    (d,) = error("robot r\nworld w\nf(a b) = x\n").diagnostics
    assert d.message.startswith("expected ',' or ')' after 'a'")
    (d,) = error("robot r\nworld w\nf(a, ) = x\n").diagnostics
    assert d.message.startswith("expected a parameter name")
    (d,) = error("robot r\nworld w\n)\n").diagnostics
    assert d.message.startswith("expected a statement")


def test_every_bad_statement_is_reported_and_the_rest_parsed() -> None:
    err = error("robot r\nmain = a b\nx = (\n  c d)\nworld w w\ny = ok\nz = @\n")
    assert [(d.span.line, d.span.column) for d in err.diagnostics] == [
        (2, 10),
        (4, 5),
        (5, 9),
        (7, 5),
    ]


def test_expression_errors() -> None:
    assert "expected a composition" in error("", "expression").diagnostics[0].message
    (d,) = error("a\nb", "expression").diagnostics
    assert (d.span.line, d.span.column) == (2, 1) and "the end of the input" in d.message


def test_nesting_deeper_than_the_limit_is_refused() -> None:
    deep = " ◁ ".join(["a"] * (MAX_NESTING + 2))
    (d,) = error(deep, "expression").diagnostics
    assert "nests more than" in d.message
    ok = " ◁ ".join(["a"] * MAX_NESTING)
    assert tree(parse_expression(ok))[0] == "◁"
    wide = " → ".join(["a"] * 5000)  # long sequences are flat, not deep
    assert len(parse_expression(wide).steps) == 5000


def test_line_breaks_python_counts_keep_positions_in_step() -> None:
    text = "a = b\x0bc\nmain = @"
    err = error(text)
    lines = text.splitlines()
    for d in err.diagnostics:
        assert 1 <= d.span.line <= len(lines)
        assert d.span.column <= len(lines[d.span.line - 1]) + 1
    assert err.diagnostics[-1].span.line == 3


def test_after_text_counts_lines_as_the_lexer_does() -> None:
    d = error("\r\rrobot r\nmain =( a ⇌ b\n").diagnostics[-1]  # after the two lone \r
    assert (d.span.line, d.message) == (4, "expected ')' after 'a ⇌ b'")


def test_a_line_break_inside_a_comment_is_named() -> None:
    err = error("main = a  # note\x0cmore\nrobot r\n")
    assert "comment holds a line break" in err.diagnostics[0].message
    assert err.diagnostics[0].span.line == 1


def test_errors_are_cbdsl_errors_with_exit_code_one() -> None:
    err = error("main = (")
    assert isinstance(err, CbdslError) and err.exit_code == 1


# ---- parsed trees are fully valid models ------------------------------------------------


def test_parsed_nodes_equal_their_validated_copies() -> None:
    # Every parsed node is one pydantic builds from the same data, and dumps back to it.
    p = parse_policy(POLICY + 'option s = "a\\"b"\nq = M^<B>φ[θ_i,x/Θ,X](-1, 2.5e-3, k=v)\n')
    again = type(p).model_validate(p.model_dump())
    assert again == p and repr(again) == repr(p)
    assert again.model_dump_json() == p.model_dump_json()
    copy = p.main.body.model_copy(update={"links": p.main.body.links})
    assert copy == p.main.body
    with pytest.raises(ValueError):
        p.main.body.steps = ()  # frozen


# ---- tokens, threads and deep callers --------------------------------------------------


def _same_both_ways(text: str, start: str) -> None:
    """The shipped parser tables and tables built from the grammar: the same tree or messages."""
    from cbdsl.syntax.parser import _run

    results = []
    for shipped in (True, False):
        try:
            results.append(_run(text, "h.cb", start, shipped=shipped))
        except CbdslError as err:
            results.append([d.render(text) for d in err.diagnostics])
    assert results[0] == results[1]


_TOKEN_CASES = [
    "M^<Base,Manip>φ",  # the head fmt writes
    "M^<Base,Manip>phi(B)",
    "H^<Base>φ[x/X](B, hold=ee)",
    "H^< Base , Manip >φ",
    "H^<Base>φx",  # φx is a name: not a controller
    "main^<Base>φ",  # a keyword as the type
    "H^<phi>φ",  # a keyword as a resource
    "H^<Base>φφ",
    "H^<Base,>φ",
    "H^<>φ",
    "H^<Base>φ ◁ G^<Gripper>phi(close) ; M^<Base,Manip>φ",
    "move(t1, stow) ⇌ H^<Base>φ(b0, hold=ee)",
    "f() ; g(x,y) ; h(a=b,c=d, e)",
    "h(a=b, c)",  # a positional argument after a keyword: refused
    "(a) ; (a, b) ; () ; (a=b)",  # in place of a composition: a group of one call, else errors
    "h(main) ; k(x=1) ; m(x,  y) ; n( x)",
    "H^<Base>φ(b0)(c)",
]


@pytest.mark.parametrize("text", _TOKEN_CASES)
def test_every_token_sits_where_its_text_is(text: str) -> None:
    from cbdsl.syntax.lexer import scan
    from cbdsl.syntax.parser import _scanner

    tokens = [t for t in scan(text, _scanner()).tokens if t.type != "_NL"]
    assert "".join(t.value for t in tokens) == text.replace(" ", "")
    for t in tokens:
        assert text[t.start_pos : t.end_pos] == t.value
        assert text[t.column - 1 : t.end_column - 1] == t.value
    _same_both_ways(text, "expression")


def test_keywords_are_carved_out_of_names() -> None:
    from cbdsl.syntax.lexer import scan
    from cbdsl.syntax.parser import _scanner

    kinds = [t.type for t in scan("M^<Base,Manip>φ ◁ H^<Base>phi(B)", _scanner()).tokens]
    assert kinds[:8] == ["NAME", "_CARET", "_LANGLE", "NAME", "_COMMA", "NAME", "_RANGLE", "PHI"]
    assert "PHI_ASCII" in kinds
    assert scan("H^<Base>φx", _scanner()).tokens[3].type == "NAME"
    assert scan("main^<Base>φ", _scanner()).tokens[0].type == "MAIN"


def test_parses_on_several_threads_keep_their_own_file_names() -> None:
    import threading

    body = "main = " + " → ".join(f"H^<Base>φ(g{i})" for i in range(300)) + "\n"
    texts = {f"t{k}.cb": f"robot r{k}\nworld w\n{body}" for k in range(4)}
    expected = {name: parse_policy(text, file=name) for name, text in texts.items()}
    results: dict[str, list[object]] = {name: [] for name in texts}

    def work(name: str) -> None:
        for _ in range(5):
            results[name].append(parse_policy(texts[name], file=name))

    threads = [threading.Thread(target=work, args=(name,)) for name in texts]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for name, got in results.items():
        assert len(got) == 5 and all(r == expected[name] for r in got)
        assert got[0].main.body.steps[-1].span.file == name


def test_a_parse_needs_no_room_on_the_callers_stack() -> None:
    import sys

    from cbdsl.syntax.parser import _run

    text = "(" * MAX_NESTING + "a" + ")" * MAX_NESTING
    expected = _run(text, None, "expression")

    def at_depth(n: int) -> object:
        return at_depth(n - 1) if n else _run(text, None, "expression")

    # lark's parser does not recurse: a parse works with little stack left
    depth = sys.getrecursionlimit() - 3 * MAX_NESTING
    assert at_depth(depth - 50) == expected


@pytest.mark.parametrize(
    "text",
    [
        "robot r\nworld w\nmove(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)\n"
        "main = move(a, b)\n",
        "robot r\nworld w\nf() = a\nmain = f\n",
        "robot r\nworld w\nf(a=b) = a\nmain = f\n",
        "robot r\nworld w\nmain = (a)\n",
    ],
)
def test_argument_lists_as_parameters_and_groups(text: str) -> None:
    _same_both_ways(text, "policy")
