"""Parsing policy files and bare expressions into the typed tree, with errors in words.

The pipeline: :func:`cbdsl.syntax.lexer.scan` (tokens, line ends, comments) →
lark's LALR parser (tables built once per process, cached on disk; see
:mod:`cbdsl.syntax.grammar`) → the rule callbacks of :class:`_TreeBuilder`,
which build the frozen :mod:`cbdsl.syntax.ast` nodes as the parser reduces,
with no intermediate parse tree.

Errors. Lark's ``UnexpectedToken`` and unknown characters never leave this
module: each becomes a :class:`~cbdsl.errors.Diagnostic` at the offending
token, saying what was expected in words (:mod:`cbdsl.syntax.messages`). In a
policy file the parser then skips to the end of the statement and goes on, so
one run reports every statement that does not parse; the
:class:`~cbdsl.errors.CbdslSyntaxError` raised at the end holds them all.

Trees deeper than :data:`MAX_NESTING` operators are refused (the formatter,
checker and JSON output recurse over the tree).
"""

from __future__ import annotations

import functools
import gc
import threading
from typing import Any, NamedTuple

from cbdsl.errors import CbdslSyntaxError, Diagnostic, words
from cbdsl.source import Span
from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Comment,
    Concurrent,
    Controller,
    Definition,
    Expr,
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
)
from cbdsl.syntax.driver import Fallback, Table, compile_table, drive
from cbdsl.syntax.grammar import lark_parser
from cbdsl.syntax.lexer import ERROR, Lexeme, Scanner, scan
from cbdsl.syntax.messages import after_text, describe_expected, name_role, statement_boundary
from cbdsl.syntax.registry import resolve_symbol

__all__ = ["MAX_NESTING", "MAX_SYNTAX_ERRORS", "lark_terminals", "parse_expression", "parse_policy"]

#: The deepest expression tree accepted (operators nested inside operators).
MAX_NESTING = 100
#: A file with more syntax errors than this reports only the first ones.
MAX_SYNTAX_ERRORS = 50


class _RejectedError(Exception):
    """A construct the grammar accepts but the language does not (raised from a callback)."""

    def __init__(self, message: str, span: Span, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.span = span
        self.hint = hint


class _SkipError(Exception):
    """Internal: the token was reported; skip to the end of the statement."""


class _Arguments(NamedTuple):
    """``(args, key=value)`` while it is being built into a controller or call."""

    args: tuple[Any, ...]
    kwargs: tuple[Keyword, ...]
    end: Lexeme | None


_NO_ARGUMENTS = _Arguments((), (), None)


def _unescape(body: str) -> str:
    """A string literal's value: ``\\"`` and ``\\\\`` are escapes; any other backslash is kept."""
    if "\\" not in body:
        return body
    out = []
    i = 0
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body) and body[i + 1] in '"\\':
            out.append(body[i + 1])
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


def _slot_setter(name: str) -> Any:
    from pydantic import BaseModel

    return BaseModel.__dict__[name].__set__


_new = object.__new__
_set_fields_set = _slot_setter("__pydantic_fields_set__")
_set_extra = _slot_setter("__pydantic_extra__")
_set_private = _slot_setter("__pydantic_private__")


#: One fields-set per node class, shared by the nodes the parser builds: sets are
#: tracked by the cyclic collector, and one per node made a third of the objects
#: it had to scan after a parse. pydantic copies it before changing it
#: (``model_copy(update=…)``), and frozen nodes never change it.
_FIELDS_SET: dict[type[Any], set[str]] = {}


def _trusted(cls: type[Any], values: dict[str, Any]) -> Any:
    """A frozen model made from values the grammar has already validated, in field order.

    What ``model_construct`` does, without its generic handling of defaults and
    aliases (which costs more than validating), writing pydantic's four slots
    through their descriptors: the parser builds thousands of nodes per file
    and the values are valid by construction (a ``NAME`` token is a valid
    :class:`Name`, spans are 1-based …). ``values`` must hold every field.
    ``tests/test_syntax_parser.py`` checks that parsed trees equal their fully
    validated copies.
    """
    node = _new(cls)
    node.__dict__.update(values)
    fields_set = _FIELDS_SET.get(cls)
    if fields_set is None:
        fields_set = _FIELDS_SET[cls] = set(values)
    _set_fields_set(node, fields_set)
    _set_extra(node, None)
    _set_private(node, None)
    return node


class _TreeBuilder:
    """The rule callbacks lark calls on each reduction; one method per grammar rule.

    Children arrive as lark passes them (filtered of ``_``-named tokens).
    ``file`` is set for each parse (under :data:`_LOCK`); ``depth`` maps the id
    of each composite expression built so far to its nesting depth.
    """

    def __init__(self) -> None:
        self.file: str | None = None
        self.depth: dict[int, int] = {}

    # -- spans --------------------------------------------------------------------
    def _span(self, first: Any, last: Any) -> Span:
        if isinstance(first, Lexeme):
            line, column = first.line, first.column
        else:
            line, column = first.span.line, first.span.column
        if isinstance(last, Lexeme):
            end_line, end_column = last.line, last.end_column
        else:
            end_line, end_column = last.span.end_line, last.span.end_column
        return _trusted(
            Span,
            {
                "file": self.file,
                "line": line,
                "column": column,
                "end_line": end_line,
                "end_column": end_column,
            },
        )

    def _token_span(self, t: Lexeme) -> Span:
        return _trusted(
            Span,
            {
                "file": self.file,
                "line": t.line,
                "column": t.column,
                "end_line": t.line,
                "end_column": t.end_column,
            },
        )

    def _nest(self, node: Expr, children: Any) -> Expr:
        depth = self.depth
        level = 1
        for child in children:
            below = depth.get(id(child), 1)
            if below >= level:
                level = below + 1
        if level > MAX_NESTING:
            raise _RejectedError(
                f"this composition nests more than {MAX_NESTING} operators deep",
                node.span,
                hint="split it into definitions",
            )
        depth[id(node)] = level
        return node

    # -- leaves: terminal callbacks, applied as the parser shifts each token ---------
    def NAME(self, t: Lexeme) -> Name:
        return _trusted(Name, {"span": self._token_span(t), "kind": "name", "text": t.value})

    def NUMBER(self, t: Lexeme) -> Number:
        text = t.value
        value: int | float
        if "." in text or "e" in text or "E" in text:
            value = float(text)
            if value in (float("inf"), float("-inf")):
                raise _RejectedError(f"the number {text} is too large", self._token_span(t))
        else:
            try:
                value = int(text)
            except ValueError:  # longer than Python's int-to-text limit
                raise _RejectedError(
                    f"the number {text[:12]}… is too long", self._token_span(t)
                ) from None
        return _trusted(Number, {"span": self._token_span(t), "kind": "number", "value": value})

    def STRING(self, t: Lexeme) -> String:
        value = _unescape(t.value[1:-1])
        return _trusted(String, {"span": self._token_span(t), "kind": "string", "value": value})

    def symbols(self, c: list[Name]) -> tuple[Symbol, ...]:
        out = []
        for name in c:
            canonical, index = resolve_symbol(name.text)
            out.append(
                _trusted(
                    Symbol,
                    {"span": name.span, "kind": "symbol", "name": canonical, "index": index},
                )
            )
        return tuple(out)

    def resources(self, c: list[Any]) -> tuple[Name, ...]:
        return tuple(c)

    def params(self, c: list[Any]) -> tuple[Name, ...]:
        return tuple(c[1:-1])

    def signature(self, c: list[Any]) -> Signature:
        slash = next(i for i, x in enumerate(c) if isinstance(x, Lexeme) and x.type == "SLASH")
        sigma = c[1] if slash == 2 else ()
        tau = c[slash + 1] if slash + 2 < len(c) else ()
        return _trusted(
            Signature,
            {"span": self._span(c[0], c[-1]), "kind": "signature", "sigma": sigma, "tau": tau},
        )

    def keyword(self, c: list[Any]) -> Keyword:
        return _trusted(
            Keyword,
            {"span": self._span(c[0], c[1]), "kind": "keyword", "name": c[0], "value": c[1]},
        )

    def arguments(self, c: list[Any]) -> _Arguments:
        args: list[Any] = []
        kwargs: list[Keyword] = []
        for item in c[1:-1]:
            if isinstance(item, Keyword):
                kwargs.append(item)
            elif kwargs:
                raise _RejectedError(
                    "a positional argument cannot follow a keyword argument",
                    item.span,
                    hint="put the positional arguments first",
                )
            else:
                args.append(item)
        return _Arguments(tuple(args), tuple(kwargs), c[-1])

    # -- expressions ----------------------------------------------------------------
    def controller(self, c: list[Any]) -> Controller:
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
        return _trusted(
            Controller,
            {
                "span": self._span(type_, last),
                "kind": "controller",
                "type": type_,
                "resources": resources,
                "signature": signature,
                "args": arguments.args,
                "kwargs": arguments.kwargs,
            },
        )

    def call(self, c: list[Any]) -> Call:
        name = c[0]
        arguments = c[1] if len(c) == 2 else _NO_ARGUMENTS
        span = name.span if len(c) == 1 else self._span(name, arguments.end)
        return _trusted(
            Call,
            {
                "span": span,
                "kind": "call",
                "name": name,
                "args": arguments.args,
                "kwargs": arguments.kwargs,
            },
        )

    def group(self, c: list[Any]) -> Expr:
        inner = c[1]
        wider = inner.model_copy(update={"span": self._span(c[0], c[2])})
        level = self.depth.pop(id(inner), None)
        if level is not None:
            self.depth[id(wider)] = level
        return wider

    def subject_to(self, c: list[Any]) -> SubjectTo:
        sub, op, dom = c
        node = _trusted(
            SubjectTo,
            {
                "span": self._span(sub, dom),
                "kind": "subject_to",
                "subordinate": sub,
                "dominant": dom,
                "op_span": self._token_span(op),
            },
        )
        return self._nest(node, (sub, dom))  # type: ignore[return-value]

    def concurrent(self, c: list[Any]) -> Concurrent:
        node = _trusted(
            Concurrent,
            {"span": self._span(c[0], c[-1]), "kind": "concurrent", "members": tuple(c)},
        )
        return self._nest(node, c)  # type: ignore[return-value]

    def setting(self, c: list[Any]) -> StepSetting:
        unit = c[2] if len(c) == 3 else None
        return _trusted(
            StepSetting,
            {
                "span": self._span(c[0], c[-1]),
                "kind": "setting",
                "key": c[0],
                "value": c[1],
                "unit": unit,
            },
        )

    def settings(self, c: list[Any]) -> tuple[tuple[StepSetting, ...], Lexeme]:
        return tuple(c[1:-1]), c[-1]

    def step(self, c: list[Any]) -> AnnotatedStep:
        inner, at, (settings, end) = c
        node = _trusted(
            AnnotatedStep,
            {
                "span": self._span(inner, end),
                "kind": "annotated",
                "step": inner,
                "settings": settings,
                "op_span": self._token_span(at),
            },
        )
        return self._nest(node, (inner,))  # type: ignore[return-value]

    def sequence(self, c: list[Any]) -> Sequence:
        steps = tuple(c[0::2])
        links = tuple(
            _trusted(
                SeqLink,
                {
                    "span": self._token_span(t),
                    "kind": "link",
                    "op": SeqOp.THEN if t.type == "THEN" else SeqOp.RETRY,
                },
            )
            for t in c[1::2]
        )
        node = _trusted(
            Sequence,
            {"span": self._span(c[0], c[-1]), "kind": "sequence", "steps": steps, "links": links},
        )
        return self._nest(node, steps)  # type: ignore[return-value]

    # -- statements -------------------------------------------------------------------
    def robot_decl(self, c: list[Any]) -> RobotDecl:
        return _trusted(
            RobotDecl, {"span": self._span(c[0], c[1]), "kind": "robot", "target": c[1]}
        )

    def world_decl(self, c: list[Any]) -> WorldDecl:
        return _trusted(
            WorldDecl, {"span": self._span(c[0], c[1]), "kind": "world", "target": c[1]}
        )

    def option_decl(self, c: list[Any]) -> OptionDecl:
        return _trusted(
            OptionDecl,
            {"span": self._span(c[0], c[2]), "kind": "option", "key": c[1], "value": c[2]},
        )

    def definition(self, c: list[Any]) -> Definition:
        params = c[1] if len(c) == 3 else ()
        return _trusted(
            Definition,
            {
                "span": self._span(c[0], c[-1]),
                "kind": "definition",
                "name": c[0],
                "params": params,
                "body": c[-1],
            },
        )

    def main_decl(self, c: list[Any]) -> MainDecl:
        return _trusted(MainDecl, {"span": self._span(c[0], c[1]), "kind": "main", "body": c[1]})

    def policy(self, c: list[Any]) -> list[Any]:
        return c

    def expression(self, c: list[Any]) -> Any:
        return c[0]


_BUILDER = _TreeBuilder()
#: The end of the input, for the lean driver (which reads only its type).
_END = Lexeme("$END", "", 1, 1, 0, 0)
#: Parses share the builder (its file name and depth table); one at a time.
_LOCK = threading.Lock()


def _lark() -> Any:
    return lark_parser(_BUILDER)


def lark_terminals() -> tuple[list[Any], list[str]]:
    """The grammar's terminal definitions and the ignored ones, as lark compiled them."""
    parser = _lark()
    return list(parser.terminals), list(parser.lexer_conf.ignore)


@functools.cache
def _scanner() -> Scanner:
    return Scanner.build(*lark_terminals())


@functools.cache
def _table() -> Table:
    return compile_table(_lark(), _BUILDER)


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

    def __init__(self, text: str, file: str | None, start: str) -> None:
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

    def run(self, lean: bool = True) -> tuple[Any, list[Any]]:
        """The tree and comments, by the lean driver; lark's parser where that gives up.

        ``lean=False`` goes straight to lark's parser (tests compare the two).
        """
        if lean:
            tokens, comments = scan(self.text, _scanner(), places=False)
            try:
                return drive(_table(), tokens, self.start, _END), comments
            except (Fallback, _RejectedError):
                _BUILDER.depth.clear()
        tokens, comments = scan(self.text, _scanner())
        last = tokens[-1] if tokens else Lexeme("$END", "", 1, 1, 0, 0)
        end = Lexeme("$END", "", last.line, last.end_column, last.end_pos, last.end_pos)
        return self.run_lark(tokens, end), comments

    def run_lark(self, tokens: list[Lexeme], end: Lexeme) -> Any:
        """The tree by lark's own parser, recovering at statement ends; raises the errors."""
        from lark.exceptions import UnexpectedToken

        interactive = _lark().parse_interactive(None, self.start)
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
            except _RejectedError as exc:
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
            _BUILDER.depth.clear()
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


def _run(text: str, file: str | None, start: str, lean: bool = True) -> tuple[Any, list[Any]]:
    # A parse allocates tens of thousands of small objects and no reference
    # cycles; pausing the cyclic collector meanwhile saves it from scanning them
    # over and over (a tenth to a fifth of the parse time).
    collecting = gc.isenabled()
    with _LOCK:
        _BUILDER.file = file
        _BUILDER.depth = {}
        gc.disable()
        try:
            return _Parse(text, file, start).run(lean)
        finally:
            if collecting:
                gc.enable()
            _BUILDER.depth = {}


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
