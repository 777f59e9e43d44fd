"""Parsing policy files and bare expressions into the typed tree, with errors in words.

The pipeline: :func:`cbdsl.syntax.lexer.scan` (tokens, line ends, comments) →
lark's LALR parser for ``grammar/cbdsl.lark`` (its tables shipped with the
grammar, see :mod:`cbdsl.syntax.grammar`), fed those tokens one by one and
calling the rule callbacks of :class:`_TreeBuilder` as it reduces, which build
the frozen :mod:`cbdsl.syntax.ast` nodes directly (:mod:`cbdsl.syntax.build`),
with no intermediate parse tree.

Errors. Lark's ``UnexpectedToken`` and unknown characters never leave this
module: each becomes a :class:`~cbdsl.errors.Diagnostic` at the offending
token, saying what was expected in words (:mod:`cbdsl.syntax.messages`). In a
policy file the parser then skips to the end of the statement and goes on, so
one run reports every statement that does not parse; the
:class:`~cbdsl.errors.CbdslSyntaxError` raised at the end holds them all.

Trees deeper than :data:`MAX_NESTING` operators are refused (the formatter,
checker and JSON output recurse over the tree).

Parses may run on several threads at once: the one parser object is shared,
and what belongs to one parse (the file name in spans, the nesting table) is
kept per thread.
"""

from __future__ import annotations

import functools
import threading
from typing import Any, NamedTuple

from cbdsl.errors import CbdslSyntaxError, Diagnostic, words
from cbdsl.source import Span
from cbdsl.syntax import build
from cbdsl.syntax.ast import Comment, Expr, Keyword, Name, Policy, Signature, StepSetting
from cbdsl.syntax.build import MAX_NESTING, Nesting, Rejected, cover
from cbdsl.syntax.grammar import lark_parser
from cbdsl.syntax.lexer import ERROR, Lexeme, Scanner, scan
from cbdsl.syntax.messages import after_text, describe_expected, name_role, statement_boundary

__all__ = ["MAX_NESTING", "MAX_SYNTAX_ERRORS", "lark_terminals", "parse_expression", "parse_policy"]

#: A file with more syntax errors than this reports only the first ones.
MAX_SYNTAX_ERRORS = 50


class _SkipError(Exception):
    """Internal: the token was reported; skip to the end of the statement."""


class _Arguments(NamedTuple):
    """``(args, key=value)`` while it is being built into a controller or call."""

    args: tuple[Any, ...]
    kwargs: tuple[Keyword, ...]
    end: Lexeme | None


_NO_ARGUMENTS = _Arguments((), (), None)


class _ParseState(threading.local):
    """What belongs to the parse running on this thread: its file name and nesting table."""

    def __init__(self) -> None:
        self.file: str | None = None
        self.nesting = Nesting()


class _TreeBuilder:
    """The callbacks lark's parser calls on each reduction; one method per grammar rule.

    Children arrive as lark passes them (filtered of ``_``-named tokens); the
    nodes are made by :mod:`cbdsl.syntax.build`. The file name and nesting
    table of the parse are read from :data:`_STATE`, this thread's.
    """

    @property
    def nesting(self) -> Nesting:
        return _STATE.nesting

    # -- spans --------------------------------------------------------------------
    def _at(self, item: Any) -> Span:
        if isinstance(item, Lexeme):
            return build.span(_STATE.file, item.line, item.column, item.line, item.end_column)
        return item.span

    def _span(self, first: Any, last: Any) -> Span:
        return cover(self._at(first), self._at(last))

    # -- leaves: terminal callbacks, applied as the parser shifts each token ---------
    def NAME(self, t: Lexeme) -> Name:
        return build.name(t.value, self._at(t))

    def NUMBER(self, t: Lexeme) -> Any:
        return build.number(t.value, self._at(t))

    def STRING(self, t: Lexeme) -> Any:
        return build.string(t.value, self._at(t))

    def symbols(self, c: list[Name]) -> tuple[Name, ...]:
        return tuple(c)

    def resources(self, c: list[Any]) -> tuple[Name, ...]:
        return tuple(c)

    def params(self, c: list[Any]) -> tuple[Name, ...]:
        return tuple(c[1:-1])

    def signature(self, c: list[Any]) -> Signature:
        slash = next(i for i, x in enumerate(c) if isinstance(x, Lexeme) and x.type == "SLASH")
        sigma = c[1] if slash == 2 else ()
        tau = c[slash + 1] if slash + 2 < len(c) else ()
        return build.signature(sigma, tau, self._span(c[0], c[-1]))

    def keyword(self, c: list[Any]) -> Keyword:
        return build.keyword(c[0], c[1])

    def arguments(self, c: list[Any]) -> _Arguments:
        args, kwargs = build.arguments(c[1:-1])
        return _Arguments(args, kwargs, c[-1])

    # -- expressions ----------------------------------------------------------------
    def controller(self, c: list[Any]) -> Any:
        type_, resources, phi = c[0], c[1], c[2]
        signature = None
        arguments = _NO_ARGUMENTS
        last: Any = phi
        for item in c[3:]:
            if isinstance(item, Signature):
                signature = last = item
            else:
                arguments = item
                last = item.end
        at = self._span(type_, last)
        return build.controller(type_, resources, signature, arguments.args, arguments.kwargs, at)

    def call(self, c: list[Any]) -> Any:
        name = c[0]
        if len(c) == 1:
            return build.call(name, (), (), name.span)
        arguments = c[1]
        at = self._span(name, arguments.end)
        return build.call(name, arguments.args, arguments.kwargs, at)

    def group(self, c: list[Any]) -> Expr:
        return self.nesting.regroup(c[1], self._span(c[0], c[2]))

    def subject_to(self, c: list[Any]) -> Any:
        sub, op, dom = c
        return build.subject_to(self.nesting, sub, dom, self._at(op))

    def concurrent(self, c: list[Any]) -> Any:
        return build.concurrent(self.nesting, tuple(c))

    def setting(self, c: list[Any]) -> StepSetting:
        return build.setting(c[0], c[1], c[2] if len(c) == 3 else None)

    def settings(self, c: list[Any]) -> tuple[tuple[StepSetting, ...], Lexeme]:
        return tuple(c[1:-1]), c[-1]

    def step(self, c: list[Any]) -> Any:
        inner, at, (settings, end) = c
        return build.annotated(self.nesting, inner, settings, self._at(at), self._at(end))

    def sequence(self, c: list[Any]) -> Any:
        links = [(t.type == "RETRY", self._at(t)) for t in c[1::2]]
        return build.sequence(self.nesting, tuple(c[0::2]), links)

    # -- statements -------------------------------------------------------------------
    def robot_decl(self, c: list[Any]) -> Any:
        return build.robot_or_world(True, c[1], self._at(c[0]))

    def world_decl(self, c: list[Any]) -> Any:
        return build.robot_or_world(False, c[1], self._at(c[0]))

    def option_decl(self, c: list[Any]) -> Any:
        return build.option(c[1], c[2], self._at(c[0]))

    def definition(self, c: list[Any]) -> Any:
        return build.definition(c[0], c[1] if len(c) == 3 else (), c[-1])

    def main_decl(self, c: list[Any]) -> Any:
        return build.main(c[1], self._at(c[0]))

    def policy(self, c: list[Any]) -> list[Any]:
        return c

    def expression(self, c: list[Any]) -> Any:
        return c[0]


_STATE = _ParseState()
_BUILDER = _TreeBuilder()


def _lark(shipped: bool = True) -> Any:
    return lark_parser(_BUILDER, shipped)


def lark_terminals() -> tuple[list[Any], list[str]]:
    """The grammar's terminal definitions and the ignored ones, as lark compiled them."""
    parser = _lark()
    return list(parser.terminals), list(parser.lexer_conf.ignore)


@functools.cache
def _scanner() -> Scanner:
    return Scanner.build(*lark_terminals())


def _end_span(text: str, file: str | None) -> Span:
    lines = text.split("\n")
    if len(lines) > 1 and lines[-1] == "":
        lines.pop()
    last = lines[-1] if lines else ""
    return Span(file=file, line=1, column=1, end_line=max(len(lines), 1), end_column=len(last) + 1)


def _token_span(tok: Lexeme, file: str | None) -> Span:
    """Where an unexpected token is; a line end or the end of the input is one column wide."""
    width = 1 if tok.type in ("_NL", "$END") else max(tok.end_column - tok.column, 1)
    return Span.point(tok.line, tok.column, file=file, width=width)


def _character_message(ch: str) -> str:
    if ch == '"':
        return "unterminated string: a string ends with '\"' on the same line"
    if ch == "#":
        return (
            "this comment holds a line break other than a line end "
            "(a form feed, vertical tab, U+2028 …), which is not allowed"
        )
    if ch.isprintable() and not ch.isspace():
        return f"unexpected character {ch!r}"
    import unicodedata

    name = unicodedata.name(ch, "")
    code = f"U+{ord(ch):04X}"
    return f"unexpected character {code}" + (f" ({name.lower()})" if name else "")


def _lone_name(stack: list[Any]) -> bool:
    """Whether the statement read so far is one bare name (a line that was meant to go on)."""
    if not stack or type(stack[-1]).__name__ != "Name":
        return False
    return statement_boundary(stack[-2] if len(stack) >= 2 else None)


class _Parse:
    """One run of the parser over one text."""

    def __init__(self, text: str, file: str | None, start: str, shipped: bool = True) -> None:
        self.shipped = shipped
        self.text = text
        self.file = file
        self.start = start
        self.ascii = text.isascii()
        self.diagnostics: list[Diagnostic] = []

    def _diagnose(self, tok: Lexeme, interactive: Any) -> Diagnostic:
        stack = interactive.parser_state.value_stack
        expected = interactive.accepts()
        headline, items = describe_expected(expected, name_role(stack, self.start), self.ascii)
        after = after_text(stack, self.text)
        span = _token_span(tok, self.file)
        hint = None
        if tok.type == ERROR:
            message = _character_message(tok.value)
            if headline:
                message += f"; expected {words(headline)}"
        else:
            found = "the end of the line" if tok.type in ("_NL", "$END") else repr(tok.value)
            if after:
                message = f"expected {words(headline)} after {after!r}"
                if tok.type not in ("_NL", "$END"):
                    message += f", not {found}"
            else:
                message = f"expected {words(headline)}, not {found}"
            operators = any(op in expected for op in ("THEN", "SUBJECT_TO"))
            if tok.type == "NAME" and operators:
                hint = (
                    "compositions are joined by an operator: ◁ (subject to), ; (concurrent), "
                    "→ (then) or ⇌ (then, retrying the step before on failure)"
                )
            elif tok.type == "_LANGLE" and operators:
                hint = "in ASCII, subject to is '<|', then is '->' and retry is '<->'"
            elif tok.type in ("_NL", "$END") and _lone_name(stack):
                hint = (
                    "a statement goes on to the next line only after an operator, '=' or ',', "
                    "inside brackets, or when the next line starts with an operator"
                )
        return Diagnostic(message=message, span=span, file=self.file, expected=items, hint=hint)

    def run(self) -> tuple[Any, list[Any]]:
        """The tree and the comments; raises the syntax errors."""
        scanned = scan(self.text, _scanner())
        return self.parse_tokens(scanned.tokens), scanned.comments

    def parse_tokens(self, tokens: list[Lexeme]) -> Any:
        """The tree by lark's parser, recovering at statement ends; raises the errors."""
        from lark.exceptions import UnexpectedToken

        last = tokens[-1] if tokens else Lexeme("$END", "", 1, 1, 0, 0)
        end = Lexeme("$END", "", last.line, last.end_column, last.end_pos, last.end_pos)
        _STATE.nesting = Nesting()

        interactive = _lark(self.shipped).parse_interactive(None, self.start)
        state = interactive.parser_state
        checkpoint = (list(state.state_stack), list(state.value_stack))
        recover = self.start == "policy"
        n = len(tokens)
        i = 0
        while i < n:
            tok = tokens[i]
            try:
                if tok.type == ERROR:
                    self.diagnostics.append(self._diagnose(tok, interactive))
                    raise _SkipError
                state.feed_token(tok)
            except UnexpectedToken:
                self.diagnostics.append(self._diagnose(tok, interactive))
            except Rejected as exc:
                self.diagnostics.append(
                    Diagnostic(message=exc.message, span=exc.span, file=self.file, hint=exc.hint)
                )
            except _SkipError:
                pass
            else:
                if tok.type == "_NL":
                    checkpoint = (list(state.state_stack), list(state.value_stack))
                i += 1
                continue
            if not recover or len(self.diagnostics) >= MAX_SYNTAX_ERRORS:
                break
            state.state_stack[:] = checkpoint[0]
            state.value_stack[:] = checkpoint[1]
            _STATE.nesting = Nesting()
            while i < n and tokens[i].type != "_NL":
                i += 1
            i += 1
        if self.diagnostics:
            raise CbdslSyntaxError.from_diagnostics(self.diagnostics)
        try:
            return state.feed_token(end, True)
        except UnexpectedToken:
            diagnostic = self._diagnose(end, interactive)
            raise CbdslSyntaxError.from_diagnostics([diagnostic]) from None


def _run(text: str, file: str | None, start: str, shipped: bool = True) -> tuple[Any, list[Any]]:
    """Tree and comments; ``shipped=False`` parses with tables built from the grammar."""
    _STATE.file = file
    try:
        return _Parse(text, file, start, shipped).run()
    finally:
        _STATE.file = None
        _STATE.nesting = Nesting()


def parse_policy(text: str, file: str | None = None) -> Policy:
    """Parse a policy file's text; ``file`` names it in spans and messages.

    Raises :class:`~cbdsl.errors.CbdslSyntaxError` holding one diagnostic per
    statement that does not parse.
    """
    statements, raw_comments = _run(text, file, "policy")
    comments = tuple(
        Comment(
            text=c.text,
            own_line=c.own_line,
            span=Span(
                file=file, line=c.line, column=c.column, end_line=c.line, end_column=c.end_column
            ),
        )
        for c in raw_comments
    )
    return Policy(
        statements=tuple(statements), comments=comments, file=file, span=_end_span(text, file)
    )


def parse_expression(text: str, file: str | None = None) -> Expr:
    """Parse one bare composition expression (no header, no ``main =``); comments are dropped."""
    expr, _comments = _run(text, file, "expression")
    return expr
