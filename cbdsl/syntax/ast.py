"""The typed syntax tree of a cbdsl policy: frozen pydantic models, each with its ``span``.

The tree mirrors the notation, not its spelling: Unicode and ASCII (``◁``/``<|``,
``φ``/``phi``, ``θ``/``theta``) give identical trees, parentheses leave no node
behind (they only shape the tree), and numbers hold their value, not their text.

Expressions (:data:`Expr`):

* :class:`Controller`, ``TYPE^<R1,R2>φ[σ/τ](args, key=value)``, an atom;
* :class:`Call`, ``name`` or ``name(args)``, a use of a :class:`Definition`;
* :class:`SubjectTo`, ``subordinate ◁ dominant`` (binary, right-associative:
  ``a ◁ b ◁ c`` is ``a ◁ (b ◁ c)`` and ``c`` is the most dominant);
* :class:`Concurrent`, ``a ; b ; c`` (n-ary, at least two members);
* :class:`Sequence`, ``a → b ⇌ c`` (n-ary, at least two steps), whose
  :class:`SeqLink` between steps ``i`` and ``i+1`` carries its operator;
* :class:`AnnotatedStep`, ``step @ {timeout = 30 s, retries = 2}``, a sequence
  step with its own settings (:class:`StepSetting`).

A :class:`Policy` is the statements of a file in source order (robot and world
headers, options, definitions, ``main``) and its comments. Nothing here checks
names against each other; that is :mod:`cbdsl.syntax.checker`'s job.

Spans are 1-based (:class:`cbdsl.source.Span`). To compare trees while ignoring
where they were written, use :func:`same_shape` (or compare :func:`shape`\\ s);
plain ``==`` compares spans too.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from enum import StrEnum
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, StrictInt, model_validator

from cbdsl.source import Span
from cbdsl.syntax.registry import resolve_symbol, symbol_spelling

__all__ = [
    "AnnotatedStep",
    "Call",
    "Comment",
    "Concurrent",
    "Controller",
    "Definition",
    "Expr",
    "Keyword",
    "MainDecl",
    "Name",
    "Node",
    "Number",
    "OptionDecl",
    "Policy",
    "RobotDecl",
    "SeqLink",
    "SeqOp",
    "Sequence",
    "Signature",
    "Statement",
    "StepSetting",
    "String",
    "SubjectTo",
    "Symbol",
    "Value",
    "WorldDecl",
    "iter_expressions",
    "same_shape",
    "shape",
]

#: A name as the grammar's NAME terminal reads it (letters, digits, underscores).
NAME_PATTERN = r"^[^\W\d]\w*$"


class Node(BaseModel):
    """Base of every tree node: frozen, no extra fields, and a span.

    Patterns are matched by Python's ``re``, as the scanner matches the grammar's
    terminals (its ``\\w`` takes subscript digits such as ``x₁₂``; the default
    engine's does not).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", regex_engine="python-re")

    span: Span


# ---- leaves -----------------------------------------------------------------------


class Name(Node):
    """An identifier where it was written: a type, resource, goal, parameter or definition."""

    kind: Literal["name"] = "name"
    text: str = Field(pattern=NAME_PATTERN)


class Number(Node):
    """A number, ``3``, ``-0.02``, ``1e-3``: an ``int`` unless written with ``.`` or ``e``."""

    kind: Literal["number"] = "number"
    value: StrictInt | Annotated[float, Field(allow_inf_nan=False)]


class String(Node):
    """A quoted string (its value, unescaped). It holds no line breaks."""

    kind: Literal["string"] = "string"
    value: str = Field(pattern=r"^[^\r\n\x0b\x0c\x1c-\x1e\x85\u2028\u2029]*$")


Value = Annotated[Union[Name, Number, String], Field(discriminator="kind")]  # noqa: UP007


class Symbol(Node):
    """A σ/τ symbol: its canonical (Unicode) name and optional subscript, ``θ_i`` → (θ, i)."""

    kind: Literal["symbol"] = "symbol"
    name: str = Field(min_length=1)
    index: str | None = None

    @model_validator(mode="after")
    def _reads_back(self) -> Symbol:
        for ascii in (False, True):
            written = symbol_spelling(self.name, self.index, ascii=ascii)
            if resolve_symbol(written) != (self.name, self.index):
                raise ValueError(
                    f"symbol {self.name!r} with subscript {self.index!r} is written "
                    f"{written!r}, which reads back as {resolve_symbol(written)!r}"
                )
        return self


class Signature(Node):
    """``[σ/τ]``: the input (σ) and output (τ) resource symbols of a controller."""

    kind: Literal["signature"] = "signature"
    sigma: tuple[Symbol, ...] = ()
    tau: tuple[Symbol, ...] = ()


class Keyword(Node):
    """``name=value`` in an argument list, e.g. ``hold=ee`` or ``width=0.02``."""

    kind: Literal["keyword"] = "keyword"
    name: Name
    value: Value


# ---- expressions -------------------------------------------------------------------


class Controller(Node):
    """``TYPE^<R1,…>φ[σ/τ](args, key=value)``: a controller type bound to resources."""

    kind: Literal["controller"] = "controller"
    type: Name
    resources: tuple[Name, ...] = Field(min_length=1)
    signature: Signature | None = None
    args: tuple[Value, ...] = ()
    kwargs: tuple[Keyword, ...] = ()


class Call(Node):
    """``name`` or ``name(args, key=value)``: a use of a definition."""

    kind: Literal["call"] = "call"
    name: Name
    args: tuple[Value, ...] = ()
    kwargs: tuple[Keyword, ...] = ()


class SubjectTo(Node):
    """``subordinate ◁ dominant``: the subordinate may not counteract the dominant."""

    kind: Literal["subject_to"] = "subject_to"
    subordinate: Expr
    dominant: Expr
    op_span: Span


class Concurrent(Node):
    """``a ; b ; …``: members active together, none subject to another."""

    kind: Literal["concurrent"] = "concurrent"
    members: tuple[Expr, ...] = Field(min_length=2)


class SeqOp(StrEnum):
    """The operator of a sequence link."""

    THEN = "then"
    """``→`` (ASCII ``->``): on convergence of the step before, start the next."""
    RETRY = "retry"
    """``⇌`` (ASCII ``<->``): as ``→``, and if the next step fails, redo the step before."""

    @property
    def symbol(self) -> str:
        return "→" if self is SeqOp.THEN else "⇌"

    @property
    def ascii(self) -> str:
        return "->" if self is SeqOp.THEN else "<->"


class SeqLink(Node):
    """The operator between two steps of a :class:`Sequence`, where it was written."""

    kind: Literal["link"] = "link"
    op: SeqOp


class Sequence(Node):
    """``s0 → s1 ⇌ s2 …``: steps in order; ``links[i]`` joins ``steps[i]`` and ``steps[i+1]``."""

    kind: Literal["sequence"] = "sequence"
    steps: tuple[Expr, ...] = Field(min_length=2)
    links: tuple[SeqLink, ...]

    @model_validator(mode="after")
    def _one_link_between_steps(self) -> Sequence:
        if len(self.links) != len(self.steps) - 1:
            raise ValueError(
                f"a sequence of {len(self.steps)} steps needs {len(self.steps) - 1} links, "
                f"not {len(self.links)}"
            )
        return self


class StepSetting(Node):
    """``key = value [unit]`` in a step's settings: ``timeout = 30 s``, ``retries = 2``."""

    kind: Literal["setting"] = "setting"
    key: Name
    value: Value
    unit: Name | None = None


class AnnotatedStep(Node):
    """``step @ {key = value unit, …}``: a sequence step with settings of its own.

    The settings (``timeout`` [s], ``retries``) override the file-wide options
    for this step; ``op_span`` is where the ``@`` was written.
    """

    kind: Literal["annotated"] = "annotated"
    step: Expr
    settings: tuple[StepSetting, ...] = ()
    op_span: Span

    def setting(self, key: str) -> StepSetting | None:
        """The (last) setting ``key``."""
        return next((s for s in reversed(self.settings) if s.key.text == key), None)


Expr = Annotated[
    Union[Controller, Call, SubjectTo, Concurrent, Sequence, AnnotatedStep],  # noqa: UP007
    Field(discriminator="kind"),
]


# ---- statements --------------------------------------------------------------------


class RobotDecl(Node):
    """``robot NAME`` (resolved later in ``robots/``) or ``robot "path.toml"``."""

    kind: Literal["robot"] = "robot"
    target: Annotated[Union[Name, String], Field(discriminator="kind")]  # noqa: UP007


class WorldDecl(Node):
    """``world NAME`` (resolved later as ``policies/worlds/NAME.toml``) or ``world "path"``."""

    kind: Literal["world"] = "world"
    target: Annotated[Union[Name, String], Field(discriminator="kind")]  # noqa: UP007


class OptionDecl(Node):
    """``option key = value``: a setting the later stages read (``subject_to``, ``timeout`` …)."""

    kind: Literal["option"] = "option"
    key: Name
    value: Value


class Definition(Node):
    """``name(p1, p2) = body`` or ``name = body``: a reusable composition."""

    kind: Literal["definition"] = "definition"
    name: Name
    params: tuple[Name, ...] = ()
    body: Expr


class MainDecl(Node):
    """``main = body``: the policy the robot runs."""

    kind: Literal["main"] = "main"
    body: Expr


Statement = Annotated[
    Union[RobotDecl, WorldDecl, OptionDecl, Definition, MainDecl],  # noqa: UP007
    Field(discriminator="kind"),
]


class Comment(Node):
    """``# text`` to the end of a line; ``own_line`` when nothing but blanks precede it."""

    kind: Literal["comment"] = "comment"
    text: str = Field(pattern=r"^[^\r\n\x0b\x0c\x1c-\x1e\x85\u2028\u2029]*$")
    own_line: bool


class Policy(Node):
    """A policy file: its statements in source order and its comments."""

    kind: Literal["policy"] = "policy"
    statements: tuple[Statement, ...] = ()
    comments: tuple[Comment, ...] = ()
    file: str | None = None

    def _all(self, cls: type[Node]) -> tuple[Any, ...]:
        return tuple(s for s in self.statements if isinstance(s, cls))

    @property
    def robots(self) -> tuple[RobotDecl, ...]:
        return self._all(RobotDecl)

    @property
    def worlds(self) -> tuple[WorldDecl, ...]:
        return self._all(WorldDecl)

    @property
    def options(self) -> tuple[OptionDecl, ...]:
        return self._all(OptionDecl)

    @property
    def definitions(self) -> tuple[Definition, ...]:
        return self._all(Definition)

    @property
    def mains(self) -> tuple[MainDecl, ...]:
        return self._all(MainDecl)

    @property
    def robot(self) -> RobotDecl | None:
        """The (first) robot declaration."""
        return next(iter(self.robots), None)

    @property
    def world(self) -> WorldDecl | None:
        """The (first) world declaration."""
        return next(iter(self.worlds), None)

    @property
    def main(self) -> MainDecl | None:
        """The (first) ``main``."""
        return next(iter(self.mains), None)

    def definition(self, name: str) -> Definition | None:
        """The (first) definition called ``name``."""
        return next((d for d in self.definitions if d.name.text == name), None)

    def option(self, key: str) -> OptionDecl | None:
        """The (first) option ``key``."""
        return next((o for o in self.options if o.key.text == key), None)


for _model in (SubjectTo, Concurrent, Sequence, AnnotatedStep, Definition, MainDecl, Policy):
    _model.model_rebuild()


# ---- walking and comparing ---------------------------------------------------------


def iter_expressions(expr: Expr) -> Iterator[Expr]:
    """``expr`` and every expression inside it, parents before children, left to right."""
    # exact type tests: the node classes are final, and the checker walks every tree
    # several times
    stack: list[Expr] = [expr]
    pop, push, extend = stack.pop, stack.append, stack.extend
    while stack:
        node = pop()
        yield node
        kind = type(node)
        if kind is Controller or kind is Call:
            continue
        if kind is SubjectTo:
            push(node.dominant)  # type: ignore[union-attr]
            push(node.subordinate)  # type: ignore[union-attr]
        elif kind is Sequence:
            extend(reversed(node.steps))  # type: ignore[union-attr]
        elif kind is Concurrent:
            extend(reversed(node.members))  # type: ignore[union-attr]
        elif kind is AnnotatedStep:
            push(node.step)  # type: ignore[union-attr]


#: Fields that say where, not what.
_LAYOUT_FIELDS = frozenset({"span", "op_span", "file"})


def shape(value: Any) -> Any:
    """The tree as plain data without spans or file names: what :func:`same_shape` compares.

    Models become dicts of their fields; numbers keep their type (``1`` and
    ``1.0`` differ), so a round trip that turns an int into a float is caught.
    """
    if isinstance(value, BaseModel):
        return {
            field: shape(getattr(value, field))
            for field in type(value).model_fields
            if field not in _LAYOUT_FIELDS
        }
    if isinstance(value, tuple):
        return tuple(shape(v) for v in value)
    if isinstance(value, bool | int | float) and not isinstance(value, StrEnum):
        return (type(value).__name__, value, math.copysign(1.0, value) if value == 0 else 0)
    return value


def same_shape(a: Any, b: Any) -> bool:
    """Whether two trees (or tuples of them) are equal when spans and file names are ignored."""
    return shape(a) == shape(b)
