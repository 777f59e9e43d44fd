"""Building the frozen tree nodes from values the grammar has already checked.

Both parsers build their nodes here, so they build the same tree by
construction: the recursive-descent parser (:mod:`cbdsl.syntax.descent`, clean
input) and the callbacks lark's own parser runs (:mod:`cbdsl.syntax.parser`,
the error path and the reference). Each function takes the parts of one node
and its :class:`~cbdsl.source.Span` and returns the node, or raises
:class:`Rejected` for what the grammar accepts but the language does not (a
positional argument after a keyword, a number too large, nesting too deep).

Nodes are made without pydantic's validation (:func:`trusted`): a parse builds
thousands of them and their values are valid by construction (a ``NAME`` token
is a valid :class:`~cbdsl.syntax.ast.Name`, spans are 1-based …).
``tests/test_syntax_parser.py`` checks that parsed trees equal their fully
validated copies.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from pydantic import BaseModel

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
    "trusted",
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


# ---- making nodes ----------------------------------------------------------------------

_new = object.__new__
_new_tuple = tuple.__new__


def _slot_setter(name: str) -> Any:
    return BaseModel.__dict__[name].__set__


_set_dict = _slot_setter("__dict__")
_set_fields_set = _slot_setter("__pydantic_fields_set__")
_set_extra = _slot_setter("__pydantic_extra__")
_set_private = _slot_setter("__pydantic_private__")

#: One fields-set per node class, shared by the nodes the parser builds: sets are
#: tracked by the cyclic collector, and one per node made a third of the objects
#: it had to scan after a parse. pydantic copies it before changing it
#: (``model_copy(update=…)``), and frozen nodes never change it.
_FIELDS_SET: dict[type[Any], set[str]] = {}


def trusted(cls: type[Any], values: dict[str, Any]) -> Any:
    """A frozen model made from ``values`` (every field, in field order), unvalidated.

    What ``model_construct`` does, without its generic handling of defaults and
    aliases (which costs more than validating): the dict becomes the node's
    ``__dict__`` and pydantic's three other slots are written through their
    descriptors.
    """
    node = _new(cls)
    _set_dict(node, values)
    fields_set = _FIELDS_SET.get(cls)
    if fields_set is None:
        fields_set = _FIELDS_SET[cls] = set(values)
    _set_fields_set(node, fields_set)
    _set_extra(node, None)
    _set_private(node, None)
    return node


def span(file: str | None, line: int, column: int, end_line: int, end_column: int) -> Span:
    """A :class:`~cbdsl.source.Span` from positions the scanner counted (all ``>= 1``)."""
    return _new_tuple(Span, (file, line, column, end_line, end_column))


def cover(first: Span, last: Span) -> Span:
    """From where ``first`` starts to where ``last`` ends."""
    return _new_tuple(Span, (first[0], first[1], first[2], last[3], last[4]))


# ---- leaves ----------------------------------------------------------------------------


def name(text: str, at: Span) -> Name:
    return trusted(Name, {"span": at, "kind": "name", "text": text})


def number(text: str, at: Span) -> Number:
    """A ``NUMBER`` token's value: an ``int`` unless written with ``.`` or an exponent."""
    value: int | float
    if "." in text or "e" in text or "E" in text:
        value = float(text)
        if value in (float("inf"), float("-inf")):
            raise Rejected(f"the number {text} is too large", at)
    else:
        try:
            value = int(text)
        except ValueError:  # longer than Python's int-to-text limit
            raise Rejected(f"the number {text[:12]}… is too long", at) from None
    return trusted(Number, {"span": at, "kind": "number", "value": value})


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
    return trusted(String, {"span": at, "kind": "string", "value": body})


def symbols(names: Iterable[Name]) -> tuple[Symbol, ...]:
    """σ/τ symbols from their names: ``theta_1`` and ``θ_1`` are both ``(θ, 1)``."""
    out = []
    for n in names:
        canonical, index = resolve_symbol(n.text)
        out.append(
            trusted(Symbol, {"span": n.span, "kind": "symbol", "name": canonical, "index": index})
        )
    return tuple(out)


def signature(sigma: Iterable[Name], tau: Iterable[Name], at: Span) -> Signature:
    return trusted(
        Signature,
        {"span": at, "kind": "signature", "sigma": symbols(sigma), "tau": symbols(tau)},
    )


def keyword(key: Name, value: Any) -> Keyword:
    return trusted(
        Keyword,
        {"span": cover(key.span, value.span), "kind": "keyword", "name": key, "value": value},
    )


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
    return trusted(
        StepSetting,
        {
            "span": cover(key.span, last.span),
            "kind": "setting",
            "key": key,
            "value": value,
            "unit": unit,
        },
    )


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
        wider = trusted(type(inner), {**inner.__dict__, "span": at})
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
    return trusted(
        Controller,
        {
            "span": at,
            "kind": "controller",
            "type": type_,
            "resources": resources,
            "signature": signature,
            "args": args,
            "kwargs": kwargs,
        },
    )


def call(name: Name, args: tuple[Any, ...], kwargs: tuple[Keyword, ...], at: Span) -> Call:
    return trusted(Call, {"span": at, "kind": "call", "name": name, "args": args, "kwargs": kwargs})


def subject_to(nesting: Nesting, sub: Expr, dom: Expr, op: Span) -> SubjectTo:
    node = trusted(
        SubjectTo,
        {
            "span": cover(sub.span, dom.span),
            "kind": "subject_to",
            "subordinate": sub,
            "dominant": dom,
            "op_span": op,
        },
    )
    return nesting.nest(node, (sub, dom))


def concurrent(nesting: Nesting, members: tuple[Expr, ...]) -> Concurrent:
    node = trusted(
        Concurrent,
        {
            "span": cover(members[0].span, members[-1].span),
            "kind": "concurrent",
            "members": members,
        },
    )
    return nesting.nest(node, members)


def annotated(
    nesting: Nesting, step: Expr, settings: tuple[StepSetting, ...], op: Span, end: Span
) -> AnnotatedStep:
    """``step @ {settings}``; ``op`` is the ``@`` and ``end`` the closing brace."""
    node = trusted(
        AnnotatedStep,
        {
            "span": cover(step.span, end),
            "kind": "annotated",
            "step": step,
            "settings": settings,
            "op_span": op,
        },
    )
    return nesting.nest(node, (step,))


def sequence(
    nesting: Nesting, steps: tuple[Expr, ...], links: Iterable[tuple[bool, Span]]
) -> Sequence:
    """Steps joined by ``links``: ``(retry, where)`` per operator, ``→`` or ``⇌``."""
    made = tuple(
        trusted(
            SeqLink,
            {"span": at, "kind": "link", "op": SeqOp.RETRY if retry else SeqOp.THEN},
        )
        for retry, at in links
    )
    node = trusted(
        Sequence,
        {
            "span": cover(steps[0].span, steps[-1].span),
            "kind": "sequence",
            "steps": steps,
            "links": made,
        },
    )
    return nesting.nest(node, steps)


# ---- statements ------------------------------------------------------------------------


def robot_or_world(robot: bool, target: Any, keyword_at: Span) -> RobotDecl | WorldDecl:
    cls, kind = (RobotDecl, "robot") if robot else (WorldDecl, "world")
    return trusted(cls, {"span": cover(keyword_at, target.span), "kind": kind, "target": target})


def option(key: Name, value: Any, keyword_at: Span) -> OptionDecl:
    return trusted(
        OptionDecl,
        {"span": cover(keyword_at, value.span), "kind": "option", "key": key, "value": value},
    )


def definition(name: Name, params: tuple[Name, ...], body: Expr) -> Definition:
    return trusted(
        Definition,
        {
            "span": cover(name.span, body.span),
            "kind": "definition",
            "name": name,
            "params": params,
            "body": body,
        },
    )


def main(body: Expr, keyword_at: Span) -> MainDecl:
    return trusted(MainDecl, {"span": cover(keyword_at, body.span), "kind": "main", "body": body})
