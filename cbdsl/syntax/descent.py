"""A recursive-descent parser for clean policy text: the fast path from tokens to the tree.

``grammar/cbdsl.lark`` is the language's definition. lark's own LALR parser,
generated from it, is the reference and the error path (:mod:`cbdsl.syntax.parser`):
it says what was expected where input goes wrong. This module parses the same
grammar by hand, one function per rule, over the scanner's parallel token lists
(:class:`~cbdsl.syntax.lexer.Scan`), building nodes with the same functions the
lark callbacks use (:mod:`cbdsl.syntax.build`). With the scanner's one-token
heads and argument lists it is some three times faster than lark's own parse:
no per-token objects, no state stack, no child lists.

It only parses input that is correct. On any token it does not expect, and on
a construct :mod:`~cbdsl.syntax.build` rejects, it raises :class:`Fallback`,
and the parser parses the text again with lark's, which produces the messages.
Parentheses nested deeper than :data:`~cbdsl.syntax.build.MAX_NESTING` fall
back too (each level costs the recursion five frames), and so does a
``RecursionError`` when the caller's own stack is already deep: lark's parser
does not recurse.

``tests/test_syntax_properties.py`` checks that this parser and lark's build
the same tree (spans included) on random policies and expressions, and that on
mutated ones this parser either builds lark's tree or falls back.

The rules, loosest first (as in the grammar file)::

    policy     := (statement _NL)*
    statement  := robot (NAME|STRING) | world (NAME|STRING) | option NAME = value
                | NAME [( [NAME, …] )] = sequence | main = sequence
    sequence   := step ((→|⇌) step)*
    step       := concurrent [@ {setting, …}]
    concurrent := subject_to (; subject_to)*
    subject_to := primary [◁ subject_to]          (right-associative)
    primary    := controller | call | ( sequence )
    controller := NAME ^ < NAME, … > φ [[symbols / symbols]] [arguments]
    call       := NAME [arguments]
    arguments  := ( [argument, …] )   with argument := value | NAME = value
"""

from __future__ import annotations

from typing import Any

from cbdsl.source import Span
from cbdsl.syntax import build
from cbdsl.syntax.ast import Expr, Name
from cbdsl.syntax.build import MAX_NESTING, Nesting, Rejected, cover
from cbdsl.syntax.lexer import ARGS, HEAD, Scan, split_args, split_head

__all__ = ["Fallback", "descend"]

_new_tuple = tuple.__new__
#: :func:`~cbdsl.syntax.lexer.split_head` of each head text met so far (a policy names
#: few distinct controllers, many times).
_HEADS: dict[str, tuple[list[tuple[str, int]], int]] = {}
_MAX_HEADS = 4096
_STEP_ENDS = frozenset({"THEN", "RETRY"})


def _name_at(text: str, file: str | None, line: int, column: int) -> Name:
    """A name written at ``line:column`` (inside a one-token head or argument list)."""
    return build.name(text, _new_tuple(Span, (file, line, column, line, column + len(text))))


class Fallback(Exception):  # noqa: N818 - a signal, not an error the user sees
    """The input is not a clean parse: let lark's own parser do it (and report why)."""


class _Descent:
    """One parse: the token lists, the position ``i`` and the nesting of what is built."""

    __slots__ = ("columns", "file", "i", "kinds", "lines", "nesting", "parens", "values")

    def __init__(self, tokens: Scan, file: str | None) -> None:
        self.kinds = [*tokens.kinds, "$END"]
        self.values = tokens.values
        self.lines = tokens.lines
        self.columns = tokens.columns
        self.file = file
        self.i = 0
        self.nesting = Nesting()
        self.parens = 0

    # -- tokens ------------------------------------------------------------------------
    def _at(self, i: int) -> Span:
        """The span of token ``i``."""
        line = self.lines[i]
        column = self.columns[i]
        return _new_tuple(Span, (self.file, line, column, line, column + len(self.values[i])))

    def _expect(self, kind: str) -> int:
        i = self.i
        if self.kinds[i] != kind:
            raise Fallback
        self.i = i + 1
        return i

    def _name(self) -> Name:
        i = self.i
        if self.kinds[i] != "NAME":
            raise Fallback
        self.i = i + 1
        return build.name(self.values[i], self._at(i))

    def _names(self) -> tuple[Name, ...]:
        """``NAME (, NAME)*``"""
        out = [self._name()]
        kinds = self.kinds
        while kinds[self.i] == "_COMMA":
            self.i += 1
            out.append(self._name())
        return tuple(out)

    def _value(self) -> Any:
        """``NAME | NUMBER | STRING``"""
        i = self.i
        kind = self.kinds[i]
        if kind == "NAME":
            return self._name()
        if kind == "NUMBER":
            self.i = i + 1
            return build.number(self.values[i], self._at(i))
        if kind == "STRING":
            self.i = i + 1
            return build.string(self.values[i], self._at(i))
        raise Fallback

    # -- statements --------------------------------------------------------------------
    def policy(self) -> list[Any]:
        kinds = self.kinds
        out = []
        while kinds[self.i] != "$END":
            out.append(self._statement())
            self._expect("_NL")
        return out

    def expression(self) -> Expr:
        expr = self._sequence()
        self._expect("_NL")
        self._expect("$END")
        return expr

    def _statement(self) -> Any:
        i = self.i
        kind = self.kinds[i]
        if kind == "MAIN":
            self.i = i + 1
            self._expect("_EQUALS")
            return build.main(self._sequence(), self._at(i))
        if kind == "NAME":
            name = self._name()
            params: tuple[Name, ...] = ()
            if self.kinds[self.i] == "LPAREN":
                self.i += 1
                if self.kinds[self.i] == "NAME":
                    params = self._names()
                self._expect("RPAREN")
            elif self.kinds[self.i] == ARGS:
                items, _end = self._args_token()
                if any(type(item) is not Name for item in items):
                    raise Fallback  # a parameter is a name: lark says so
                params = tuple(items)
            self._expect("_EQUALS")
            return build.definition(name, params, self._sequence())
        if kind == "ROBOT" or kind == "WORLD":
            self.i = i + 1
            if self.kinds[self.i] not in ("NAME", "STRING"):
                raise Fallback
            return build.robot_or_world(kind == "ROBOT", self._value(), self._at(i))
        if kind == "OPTION":
            self.i = i + 1
            key = self._name()
            self._expect("_EQUALS")
            return build.option(key, self._value(), self._at(i))
        raise Fallback

    # -- compositions ------------------------------------------------------------------
    def _sequence(self) -> Expr:
        first = self._step()
        kinds = self.kinds
        if kinds[self.i] not in _STEP_ENDS:
            return first
        steps = [first]
        links = []
        while kinds[self.i] in _STEP_ENDS:
            i = self.i
            links.append((kinds[i] == "RETRY", self._at(i)))
            self.i = i + 1
            steps.append(self._step())
        return build.sequence(self.nesting, tuple(steps), links)

    def _step(self) -> Expr:
        inner = self._concurrent()
        if self.kinds[self.i] != "AT":
            return inner
        at = self._at(self.i)
        self.i += 1
        self._expect("LBRACE")
        settings = []
        if self.kinds[self.i] == "NAME":
            settings.append(self._setting())
            while self.kinds[self.i] == "_COMMA":
                self.i += 1
                settings.append(self._setting())
        end = self._at(self._expect("RBRACE"))
        return build.annotated(self.nesting, inner, tuple(settings), at, end)

    def _setting(self) -> Any:
        """``NAME = (NAME | STRING | NUMBER [NAME])``"""
        key = self._name()
        self._expect("_EQUALS")
        number = self.kinds[self.i] == "NUMBER"
        value = self._value()
        unit = self._name() if number and self.kinds[self.i] == "NAME" else None
        return build.setting(key, value, unit)

    def _concurrent(self) -> Expr:
        first = self._subject_to()
        kinds = self.kinds
        if kinds[self.i] != "_SEMICOLON":
            return first
        members = [first]
        while kinds[self.i] == "_SEMICOLON":
            self.i += 1
            members.append(self._subject_to())
        return build.concurrent(self.nesting, tuple(members))

    def _subject_to(self) -> Expr:
        # right-associative, folded from the right without recursion: a ◁ (b ◁ c)
        operands = [self._primary()]
        ops = []
        kinds = self.kinds
        while kinds[self.i] == "SUBJECT_TO":
            ops.append(self._at(self.i))
            self.i += 1
            operands.append(self._primary())
        expr = operands[-1]
        for k in range(len(ops) - 1, -1, -1):
            expr = build.subject_to(self.nesting, operands[k], expr, ops[k])
        return expr

    def _primary(self) -> Expr:
        kinds = self.kinds
        i = self.i
        if kinds[i] == "LPAREN":
            self.parens += 1
            if self.parens > MAX_NESTING:
                raise Fallback
            self.i = i + 1
            inner = self._sequence()
            close = self._at(self._expect("RPAREN"))
            self.parens -= 1
            return self.nesting.regroup(inner, cover(self._at(i), close))
        if kinds[i] == HEAD:
            return self._controller_after(*self._head(i))
        if kinds[i] == ARGS:  # "(a)": a group holding one call
            at = self._at(i)
            items, _end = self._args_token()
            if len(items) != 1 or type(items[0]) is not Name:
                raise Fallback
            name = items[0]
            return self.nesting.regroup(build.call(name, (), (), name.span), at)
        name = self._name()
        if kinds[self.i] == "_CARET":
            return self._controller(name)
        if kinds[self.i] != "LPAREN" and kinds[self.i] != ARGS:
            return build.call(name, (), (), name.span)
        args, kwargs, end = self._arguments()
        return build.call(name, args, kwargs, cover(name.span, end))

    def _head(self, i: int) -> tuple[Name, tuple[Name, ...], Span]:
        """Token ``i``, a :data:`~cbdsl.syntax.lexer.HEAD`: the type, resources and ``φ``."""
        self.i = i + 1
        value = self.values[i]
        file, line, column = self.file, self.lines[i], self.columns[i]
        layout = _HEADS.get(value)
        if layout is None:
            if len(_HEADS) >= _MAX_HEADS:
                _HEADS.clear()
            layout = _HEADS[value] = split_head(value)
        names, phi = layout
        made = [_name_at(t, file, line, column + at) for t, at in names]
        phi_at = _new_tuple(Span, (file, line, column + phi, line, column + len(value)))
        return made[0], tuple(made[1:]), phi_at

    def _controller(self, type_: Name) -> Expr:
        """After ``TYPE``: ``^<R1, …>φ[σ/τ](args)``."""
        self.i += 1
        self._expect("_LANGLE")
        resources = self._names()
        self._expect("_RANGLE")
        i = self.i
        kind = self.kinds[i]
        if kind != "PHI" and kind != "PHI_ASCII":
            raise Fallback
        self.i = i + 1
        return self._controller_after(type_, resources, self._at(i))

    def _controller_after(self, type_: Name, resources: tuple[Name, ...], last: Span) -> Expr:
        """After ``TYPE^<R1, …>φ`` (``last``, its span): ``[σ/τ](args)``."""
        kinds = self.kinds
        signature = None
        if kinds[self.i] == "LSQUARE":
            signature = self._signature()
            last = signature.span
        args: tuple[Any, ...] = ()
        kwargs: tuple[Any, ...] = ()
        if kinds[self.i] == "LPAREN" or kinds[self.i] == ARGS:
            args, kwargs, last = self._arguments()
        return build.controller(type_, resources, signature, args, kwargs, cover(type_.span, last))

    def _signature(self) -> Any:
        """``[symbols / symbols]``, either side may be empty."""
        start = self._at(self.i)
        self.i += 1
        sigma = self._names() if self.kinds[self.i] == "NAME" else ()
        self._expect("SLASH")
        tau = self._names() if self.kinds[self.i] == "NAME" else ()
        end = self._at(self._expect("RSQUARE"))
        return build.signature(sigma, tau, cover(start, end))

    def _args_token(self) -> tuple[list[Any], Span]:
        """Token ``i``, an :data:`~cbdsl.syntax.lexer.ARGS`: its items (names and
        keywords, in order) and the span of its ``)``."""
        i = self.i
        self.i = i + 1
        value = self.values[i]
        file, line, column = self.file, self.lines[i], self.columns[i]
        items: list[Any] = []
        for key, at, val, val_at in split_args(value):
            name = _name_at(key, file, line, column + at)
            if val is not None:
                name = build.keyword(name, _name_at(val, file, line, column + val_at))
            items.append(name)
        end = column + len(value) - 1
        return items, _new_tuple(Span, (file, line, end, line, end + 1))

    def _arguments(self) -> tuple[tuple[Any, ...], tuple[Any, ...], Span]:
        """``( [argument (, argument)*] )``: positional, keyword, and the span of ``)``."""
        if self.kinds[self.i] == ARGS:
            items, end = self._args_token()
            args, kwargs = build.arguments(items)
            return args, kwargs, end
        self.i += 1
        kinds = self.kinds
        items = []
        if kinds[self.i] != "RPAREN":
            while True:
                if kinds[self.i] == "NAME" and kinds[self.i + 1] == "_EQUALS":
                    key = self._name()
                    self.i += 1
                    items.append(build.keyword(key, self._value()))
                else:
                    items.append(self._value())
                if kinds[self.i] != "_COMMA":
                    break
                self.i += 1
        end = self._at(self._expect("RPAREN"))
        args, kwargs = build.arguments(items)
        return args, kwargs, end


def descend(tokens: Scan, file: str | None, start: str) -> Any:
    """The statements of a policy (``start="policy"``) or one expression (``"expression"``).

    Raises :class:`Fallback` wherever the text is not a clean parse.
    """
    if start not in ("policy", "expression"):
        raise ValueError(f"no start rule {start!r}; the choices are 'policy' and 'expression'")
    parse = _Descent(tokens, file)
    try:
        return parse.policy() if start == "policy" else parse.expression()
    except (Rejected, RecursionError):
        raise Fallback from None
