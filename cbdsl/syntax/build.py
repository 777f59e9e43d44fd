"""Building the frozen tree nodes from values the grammar has already checked.

The callbacks lark's parser runs on each reduction (:mod:`cbdsl.syntax.parser`)
build their nodes here. Each function takes the parts of one node and its
:class:`~cbdsl.source.Span` and returns the node, or raises :class:`Rejected`
for what the grammar accepts but the language does not (a positional argument
after a keyword, a number too large, nesting too deep).

Nodes are built by their pydantic constructors, so every parsed tree is
validated like any other. Spans are made from positions the scanner counted
(:func:`span`, :func:`cover`), without the checks of
:class:`~cbdsl.source.Span`'s constructor: they are ints of at least 1 by
construction.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable
from typing import Any

from cbdsl.source import Span
from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Concurrent,
    Controller,
    Definition,
    Expr,
    Keyword,
    MainDecl,
    Name,
    Number,
    OptionDecl,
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
from cbdsl.syntax.registry import resolve_symbol

__all__ = [
    "MAX_NESTING",
    "Nesting",
    "Rejected",
    "annotated",
    "arguments",
    "call",
    "concurrent",
    "controller",
    "cover",
    "definition",
    "keyword",
    "main",
    "name",
    "number",
    "option",
    "robot_or_world",
    "sequence",
    "setting",
    "signature",
    "span",
    "string",
    "subject_to",
]

#: The deepest expression tree accepted (operators nested inside operators).
MAX_NESTING = 100


class Rejected(Exception):  # noqa: N818 - turned into a Diagnostic by the parser
    """A construct the grammar accepts but the language does not."""

    def __init__(self, message: str, span: Span, hint: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.span = span
        self.hint = hint


# ---- spans ----------------------------------------------------------------------

_new_tuple = tuple.__new__


def span(file: str | None, line: int, column: int, end_line: int, end_column: int) -> Span:
    """A :class:`~cbdsl.source.Span` from positions the scanner counted (all ``>= 1``)."""
    return _new_tuple(Span, (file, line, column, end_line, end_column))


def cover(first: Span, last: Span) -> Span:
    """From where ``first`` starts to where ``last`` ends."""
    return _new_tuple(Span, (first[0], first[1], first[2], last[3], last[4]))


# ---- leaves ----------------------------------------------------------------------------


def name(text: str, at: Span) -> Name:
    return Name(span=at, text=text)


def _shown(text: str) -> str:
    return text if len(text) <= 24 else f"{text[:12]}…"


def number(text: str, at: Span) -> Number:
    """A ``NUMBER`` token's value: an ``int`` unless written with ``.`` or an exponent.

    Every number must be a finite float too (whatever reads it may compute in
    floats): ``1e999`` and a 400-digit integer are refused, as is an integer
    longer than Python converts from text (4,300 digits).
    """
    value: int | float
    if "." in text or "e" in text or "E" in text:
        value = float(text)
        if math.isinf(value):
            raise Rejected(f"the number {_shown(text)} is too large", at)
    else:
        try:
            value = int(text)
        except ValueError:  # longer than Python's int-to-text limit
            raise Rejected(f"the number {text[:12]}… is too long", at) from None
        if abs(value) > sys.float_info.max:
            raise Rejected(f"the number {_shown(text)} is too large", at)
    return Number(span=at, value=value)


def string(literal: str, at: Span) -> String:
    """A ``STRING`` token, quotes included: ``\\"`` and ``\\\\`` are escapes; other ``\\`` stay."""
    body = literal[1:-1]
    if "\\" in body:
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
        body = "".join(out)
    return String(span=at, value=body)


def symbols(names: Iterable[Name]) -> tuple[Symbol, ...]:
    """σ/τ symbols from their names: ``theta_1`` and ``θ_1`` are both ``(θ, 1)``."""
    out = []
    for n in names:
        canonical, index = resolve_symbol(n.text)
        out.append(Symbol(span=n.span, name=canonical, index=index))
    return tuple(out)


def signature(sigma: Iterable[Name], tau: Iterable[Name], at: Span) -> Signature:
    return Signature(span=at, sigma=symbols(sigma), tau=symbols(tau))


def keyword(key: Name, value: Any) -> Keyword:
    return Keyword(span=cover(key.span, value.span), name=key, value=value)


def arguments(items: Iterable[Any]) -> tuple[tuple[Any, ...], tuple[Keyword, ...]]:
    """Positional and keyword arguments, in order; a positional one after a keyword is refused."""
    args: list[Any] = []
    kwargs: list[Keyword] = []
    for item in items:
        if type(item) is Keyword:
            kwargs.append(item)
        elif kwargs:
            raise Rejected(
                "a positional argument cannot follow a keyword argument",
                item.span,
                hint="put the positional arguments first",
            )
        else:
            args.append(item)
    return tuple(args), tuple(kwargs)


def setting(key: Name, value: Any, unit: Name | None) -> StepSetting:
    last = value if unit is None else unit
    return StepSetting(span=cover(key.span, last.span), key=key, value=value, unit=unit)


# ---- expressions -----------------------------------------------------------------------


class Nesting:
    """How deep each composite expression built so far nests operators (by node id).

    One per parse: :meth:`nest` refuses a node deeper than :data:`MAX_NESTING`
    (the formatter, checker and JSON output recurse over the tree).
    """

    __slots__ = ("levels",)

    def __init__(self) -> None:
        self.levels: dict[int, int] = {}

    def nest(self, node: Any, children: Iterable[Any]) -> Any:
        levels = self.levels
        level = 1
        for child in children:
            below = levels.get(id(child), 1)
            if below >= level:
                level = below + 1
        if level > MAX_NESTING:
            raise Rejected(
                f"this composition nests more than {MAX_NESTING} operators deep",
                node.span,
                hint="split it into definitions",
            )
        levels[id(node)] = level
        return node

    def regroup(self, inner: Expr, at: Span) -> Expr:
        """``( inner )``: the same node, its span widened to the parentheses."""
        wider = inner.model_copy(update={"span": at})
        level = self.levels.pop(id(inner), None)
        if level is not None:
            self.levels[id(wider)] = level
        return wider


def controller(
    type_: Name,
    resources: tuple[Name, ...],
    signature: Signature | None,
    args: tuple[Any, ...],
    kwargs: tuple[Keyword, ...],
    at: Span,
) -> Controller:
    return Controller(
        span=at, type=type_, resources=resources, signature=signature, args=args, kwargs=kwargs
    )


def call(name: Name, args: tuple[Any, ...], kwargs: tuple[Keyword, ...], at: Span) -> Call:
    return Call(span=at, name=name, args=args, kwargs=kwargs)


def subject_to(nesting: Nesting, sub: Expr, dom: Expr, op: Span) -> SubjectTo:
    node = SubjectTo(span=cover(sub.span, dom.span), subordinate=sub, dominant=dom, op_span=op)
    return nesting.nest(node, (sub, dom))


def concurrent(nesting: Nesting, members: tuple[Expr, ...]) -> Concurrent:
    node = Concurrent(span=cover(members[0].span, members[-1].span), members=members)
    return nesting.nest(node, members)


def annotated(
    nesting: Nesting, step: Expr, settings: tuple[StepSetting, ...], op: Span, end: Span
) -> AnnotatedStep:
    """``step @ {settings}``; ``op`` is the ``@`` and ``end`` the closing brace."""
    node = AnnotatedStep(span=cover(step.span, end), step=step, settings=settings, op_span=op)
    return nesting.nest(node, (step,))


def sequence(
    nesting: Nesting, steps: tuple[Expr, ...], links: Iterable[tuple[bool, Span]]
) -> Sequence:
    """Steps joined by ``links``: ``(retry, where)`` per operator, ``→`` or ``⇌``."""
    made = tuple(SeqLink(span=at, op=SeqOp.RETRY if retry else SeqOp.THEN) for retry, at in links)
    node = Sequence(span=cover(steps[0].span, steps[-1].span), steps=steps, links=made)
    return nesting.nest(node, steps)


# ---- statements ------------------------------------------------------------------------


def robot_or_world(robot: bool, target: Any, keyword_at: Span) -> RobotDecl | WorldDecl:
    cls = RobotDecl if robot else WorldDecl
    return cls(span=cover(keyword_at, target.span), target=target)


def option(key: Name, value: Any, keyword_at: Span) -> OptionDecl:
    return OptionDecl(span=cover(keyword_at, value.span), key=key, value=value)


def definition(name: Name, params: tuple[Name, ...], body: Expr) -> Definition:
    return Definition(span=cover(name.span, body.span), name=name, params=params, body=body)


def main(body: Expr, keyword_at: Span) -> MainDecl:
    return MainDecl(span=cover(keyword_at, body.span), body=body)
