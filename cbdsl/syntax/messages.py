"""Syntax-error messages in words: what the parser expected, and after what.

The LALR parser knows which terminals it could have accepted (``NAME``,
``RPAREN`` …). A user should read "expected a resource name" or "expected an
operator (◁, ;, → or ⇌) or ')' after 'H^<Base>φ'", so this module turns the
parser's state into words:

* each terminal has a word (``'('``, ``the end of the line``); the four
  operators read as one, "an operator";
* ``NAME`` is named by its role, which the parser's value stack tells: after
  ``<`` it is a resource, in ``[…/…]`` a σ/τ symbol, after ``(`` a value or a
  parameter, at the start of a line a statement;
* the "after" part is the source of the phrase the parser was in (from the
  last operator, ``=``, ``,`` or opening bracket to the last token read).

Operators are spelt in ASCII when the input is pure ASCII, else in Unicode.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any

from cbdsl.errors import words
from cbdsl.syntax.lexer import OPERATORS, Lexeme
from cbdsl.syntax.registry import symbol_names

__all__ = ["after_text", "describe_expected", "name_role", "statement_boundary"]

_UNICODE = {"SUBJECT_TO": "'◁'", "_SEMICOLON": "';'", "THEN": "'→'", "RETRY": "'⇌'"}
_ASCII = {"SUBJECT_TO": "'<|'", "_SEMICOLON": "';'", "THEN": "'->'", "RETRY": "'<->'"}
_OPERATOR_ORDER = ("SUBJECT_TO", "_SEMICOLON", "THEN", "RETRY")

_PLAIN = {
    "ROBOT": "'robot'",
    "WORLD": "'world'",
    "OPTION": "'option'",
    "MAIN": "'main'",
    "PHI": "'φ'",
    "_CARET": "'^'",
    "_LANGLE": "'<'",
    "_RANGLE": "'>'",
    "LSQUARE": "'['",
    "RSQUARE": "']'",
    "LPAREN": "'('",
    "RPAREN": "')'",
    "AT": "'@'",
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "_COMMA": "','",
    "SLASH": "'/'",
    "_EQUALS": "'='",
    "NUMBER": "a number",
    "STRING": "a quoted string",
    "_NL": "the end of the line",
    "$END": "the end of the input",
}

#: The order terminals are listed in (the rest follow alphabetically).
_ORDER = (
    "NAME",
    "NUMBER",
    "STRING",
    "ROBOT",
    "WORLD",
    "OPTION",
    "MAIN",
    "_CARET",
    "_LANGLE",
    "PHI",
    "LSQUARE",
    "LPAREN",
    "AT",
    "LBRACE",
    "SLASH",
    "_EQUALS",
    "_COMMA",
    "_RANGLE",
    "RSQUARE",
    "RPAREN",
    "RBRACE",
    "_NL",
    "$END",
)

_CLOSERS = {"RPAREN", "RSQUARE", "_RANGLE", "RBRACE"}
_OPENERS = ("_LANGLE", "LSQUARE", "LPAREN", "LBRACE")
_STATEMENT_KEYWORDS = {"ROBOT", "WORLD", "OPTION", "MAIN"}


def _is(item: Any, *types: str) -> bool:
    return isinstance(item, Lexeme) and item.type in types


def statement_boundary(item: Any) -> bool:
    """Whether a value-stack item (or ``None``, the bottom) ends the statements before.

    That is a line end, or the statements already read, which lark keeps as a
    ``__policy_…`` tree of its repetition helper until the file ends.
    """
    if item is None or _is(item, "_NL"):
        return True
    return str(getattr(item, "data", "")).startswith("__policy")


def _opener_role(stack: Sequence[Any], at: int) -> str:
    """The role of a name right after the opening bracket ``stack[at]``."""
    opener = stack[at]
    if opener.type == "_LANGLE":
        return "resource"
    if opener.type == "LBRACE":
        return "setting"
    if opener.type == "LSQUARE":
        return "symbol"
    below = stack[at - 1] if at >= 1 else None
    if _is(below, "PHI", "PHI_ASCII") or type(below).__name__ == "Signature":
        return "value"
    if type(below).__name__ == "Name":
        before = stack[at - 2] if at >= 2 else None
        return "parameter" if statement_boundary(before) else "value"
    return "composition"


def name_role(stack: Sequence[Any], start: str) -> str:
    """What a ``NAME`` would be at the top of the parser's value ``stack``.

    One of ``statement``, ``composition``, ``resource``, ``symbol``, ``value``,
    ``parameter``, ``robot``, ``world``, ``option``.
    """
    if not stack or statement_boundary(stack[-1]):
        return "statement" if start == "policy" else "composition"
    top = stack[-1]
    if type(top).__name__ == "Number":
        return "unit"  # only a step setting's number may be followed by a name
    if isinstance(top, Lexeme):
        kind = top.type
        if kind in ("ROBOT", "WORLD"):
            return kind.lower()
        if kind == "OPTION":
            return "option"
        if kind in OPERATORS:
            return "composition"
        if kind == "SLASH":
            return "symbol"
        if kind in _OPENERS:
            return _opener_role(stack, len(stack) - 1)
        if kind == "_EQUALS":
            below = stack[-2] if len(stack) >= 2 else None
            if _is(below, "MAIN") or isinstance(below, tuple):
                return "composition"
            before = stack[-3] if len(stack) >= 3 else None
            if _is(before, "OPTION"):
                return "value"
            return "composition" if statement_boundary(before) else "value"
        if kind == "_COMMA":
            depth = 0
            for at in range(len(stack) - 1, -1, -1):
                item = stack[at]
                if _is(item, *_CLOSERS):
                    depth += 1
                elif _is(item, *_OPENERS):
                    if depth == 0:
                        return _opener_role(stack, at)
                    depth -= 1
    return "composition"


def _name_words(role: str, expected: Collection[str], ascii: bool) -> str:
    """The phrase for NAME (merged with the terminals that go with it in that role)."""
    if role == "statement":
        return "a statement (robot, world, option, main or a definition)"
    if role == "composition":
        example = "H^<Base>phi" if ascii else "H^<Base>φ"
        return f"a composition (a controller such as {example}, a definition's name, or '(')"
    if role == "resource":
        return "a resource name"
    if role == "symbol":
        return f"a σ/τ symbol ({words(symbol_names())})"
    if role == "parameter":
        return "a parameter name"
    if role in ("robot", "world"):
        return f"a {role} name or a quoted path"
    if role == "option":
        return "an option name"
    if role == "setting":
        return "a step setting (timeout or retries)"
    if role == "unit":
        return "a unit (s, ms or min)"
    return "a value (a name, a number or a quoted string)"


def describe_expected(
    expected: Collection[str], role: str, ascii: bool
) -> tuple[list[str], list[str]]:
    """``(headline phrases, expected items)`` for the terminals the parser would accept.

    The headline keeps what a user most likely meant (operators, closing
    brackets, the end of the line) and leaves optional suffixes such as ``(`` of
    an argument list to the full list.
    """
    spell = _ASCII if ascii else _UNICODE
    expected = set(expected)
    if "PHI_ASCII" in expected:
        expected.discard("PHI_ASCII")
        expected.add("PHI")
    ops = [op for op in _OPERATOR_ORDER if op in expected]
    absorbed: Collection[str] = ()
    items: list[str] = []
    headline: list[str] = []
    if "NAME" in expected:
        phrase = _name_words(role, expected, ascii)
        absorbed = {
            "statement": _STATEMENT_KEYWORDS,
            "composition": {"LPAREN"},
            "robot": {"STRING"},
            "world": {"STRING"},
            "value": {"NUMBER", "STRING"},
        }.get(role, set())
        items.append(phrase)
        headline.append(phrase)
    if ops:
        items.extend(spell[op] for op in ops)
        if len(ops) == len(_OPERATOR_ORDER):
            bare = [spell[op].strip("'") for op in ops]
            headline.append(f"an operator ({words(bare)})")
        else:
            headline.extend(spell[op] for op in ops)
    rest = sorted(
        (t for t in expected if t not in OPERATORS and t not in absorbed and t != "NAME"),
        key=lambda t: (_ORDER.index(t) if t in _ORDER else len(_ORDER), t),
    )
    for t in rest:
        word = "'phi'" if (t == "PHI" and ascii) else _PLAIN.get(t, t.lower())
        items.append(word)
        optional_suffix = t in ("LPAREN", "LSQUARE", "_CARET", "AT") and bool(ops)
        if not optional_suffix:
            headline.append(word)
    return headline or items, items


def _start_offset(item: Any, line_starts: Sequence[int]) -> int:
    if isinstance(item, Lexeme):
        return item.start_pos
    if isinstance(item, list):
        return _start_offset(item[0], line_starts) if item else -1
    if isinstance(item, tuple):
        return _start_offset(item[0], line_starts) if item else -1
    span = getattr(item, "span", None)
    if span is None or span.line > len(line_starts):
        return -1
    return line_starts[span.line - 1] + span.column - 1


def _end_offset(item: Any, line_starts: Sequence[int]) -> int:
    if isinstance(item, Lexeme):
        return item.end_pos
    if isinstance(item, list):
        return _end_offset(item[-1], line_starts) if item else -1
    if isinstance(item, tuple):
        return _end_offset(item[-1], line_starts) if item else -1
    span = getattr(item, "span", None)
    if span is None or span.end_line > len(line_starts):
        return -1
    return line_starts[span.end_line - 1] + span.end_column - 1


_BOUNDARIES = OPERATORS | {"_EQUALS", "_COMMA", "_NL", "ROBOT", "WORLD", "OPTION", "MAIN"}


def after_text(stack: Sequence[Any], text: str, limit: int = 40) -> str:
    """The source of the phrase just read: from the last operator, ``=``, ``,`` or open bracket.

    When the phrase is empty (the last token was an operator), that token.
    Long phrases keep their end, ``…H^<Manip>φ``.
    """
    if not stack:
        return ""
    # lines as splitlines() counts them, as the lexer does
    line_starts = [0]
    for line in text.splitlines(keepends=True):
        line_starts.append(line_starts[-1] + len(line))
    first = len(stack)
    depth = 0
    for at in range(len(stack) - 1, -1, -1):
        item = stack[at]
        if statement_boundary(item):
            break
        if isinstance(item, Lexeme):
            if item.type in _CLOSERS:
                depth += 1
            elif item.type in _OPENERS:
                if depth == 0:
                    break
                depth -= 1
            elif item.type in _BOUNDARIES and depth == 0:
                break
        first = at
    if first == len(stack):
        first = len(stack) - 1
    start = _start_offset(stack[first], line_starts)
    end = _end_offset(stack[-1], line_starts)
    if start < 0 or end <= start:
        return ""
    phrase = " ".join(text[start:end].split())
    return phrase if len(phrase) <= limit else "…" + phrase[-(limit - 8) :]
