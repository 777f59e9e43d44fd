"""Policy text into the tokens both parsers read, with line ends and comments sorted out.

The token patterns are those of ``grammar/cbdsl.lark`` (lark's own terminal
definitions, compiled here into one scanner in lark's priority order, with
keywords such as ``main`` and ``phi`` carved out of ``NAME`` as lark does). A
hand-driven scanner is three times faster than lark's general one, and it does
two jobs in the same pass:

* **Line ends.** A statement ends at the end of its line. A line end is dropped
  (the statement goes on) inside ``()``, ``[]``, ``<>`` and ``{}``, after an
  operator, ``@``, ``=``, ``,``, ``^`` or ``/``, and before a line that begins with an
  operator or ``@``, so a long
  sequence can be written one step per line::

      main = move(pickup, stow)
          ⇌ reach(grasp)
          → grip(close)

  Runs of line ends collapse into one, and the token list always ends with one.
* **Comments.** ``#`` to the end of the line. They are taken out of the token
  stream and returned apart, with whether they stand on a line of their own, so
  that the formatter can put them back.

Characters that match no token become ``$ERROR`` lexemes; the parser reports
them with the tokens that would have been valid there.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import Any, NamedTuple

__all__ = [
    "ARGS",
    "ERROR",
    "HEAD",
    "Lexeme",
    "OPERATORS",
    "RawComment",
    "Scan",
    "Scanner",
    "scan",
    "split_args",
    "split_head",
]

#: The type of a lexeme made of a character no token matches.
ERROR = "$ERROR"
#: The type of a controller's head written without spaces, ``M^<Base,Manip>φ``, scanned
#: as one token (7 grammar tokens in this case): the form ``cbdsl fmt`` writes, and so
#: the common one. Only the recursive-descent parser reads it; :meth:`Scan.lexemes`
#: gives lark the tokens it is made of.
HEAD = "_HEAD"
#: The type of an argument (or parameter) list of names written as ``fmt`` writes it,
#: ``(b0, hold=ee)``: ``(``, names or ``name=name`` items joined by ``,`` and at most one
#: space, ``)``; scanned as one token like :data:`HEAD` and expanded for lark alike.
ARGS = "_ARGS"

OPERATORS = frozenset({"SUBJECT_TO", "THEN", "RETRY", "_SEMICOLON"})
#: A line that begins with one of these goes on the statement before.
_LEADING = OPERATORS | {"AT"}
_OPENERS = frozenset({"LPAREN", "LSQUARE", "_LANGLE", "LBRACE"})
_CLOSERS = frozenset({"RPAREN", "RSQUARE", "_RANGLE", "RBRACE"})
#: After these a line end never ends the statement.
_CONTINUE_AFTER = _LEADING | _OPENERS | frozenset({"_EQUALS", "_COMMA", "_CARET", "SLASH"})
_CONTINUE_AFTER_OR_START = _CONTINUE_AFTER | {None}
#: What str.splitlines() breaks lines at, besides "\n" and "\r\n" (which the grammar reads).
_LINE_BREAKS = frozenset("\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029")


class Lexeme:
    """One token: its grammar terminal name, text and place (1-based line and columns, offsets).

    Tokens never span lines. The attribute names ``type``, ``value``, ``line``,
    ``column``, ``end_line``, ``end_column`` and ``start_pos`` are those lark
    reads from its own tokens.
    """

    __slots__ = ("column", "end_column", "end_pos", "line", "start_pos", "type", "value")

    def __init__(
        self, type: str, value: str, line: int, column: int, start_pos: int, end_pos: int
    ) -> None:
        self.type = type
        self.value = value
        self.line = line
        self.column = column
        self.end_column = column + (end_pos - start_pos)
        self.start_pos = start_pos
        self.end_pos = end_pos

    @property
    def end_line(self) -> int:
        return self.line

    def __repr__(self) -> str:
        return f"Lexeme({self.type}, {self.value!r}, {self.line}:{self.column})"


class RawComment(NamedTuple):
    """A comment as scanned: its text after ``#``, its place, whether it has a line of its own."""

    text: str
    line: int
    column: int
    end_column: int
    own_line: bool


class Scan(NamedTuple):
    """The tokens the parser reads (ending with a line end, unless empty) and the comments.

    Token ``i`` is ``kinds[i]`` (its grammar terminal name), ``values[i]`` (its
    text), at 1-based ``lines[i]``:``columns[i]`` and character offset
    ``starts[i]``; tokens never span lines, so it ends at ``columns[i] +
    len(values[i])``. Parallel lists rather than one object per token: the
    recursive-descent parser reads them by index, and only the error path
    (lark's parser) needs :class:`Lexeme`\\ s (:meth:`lexemes`).
    """

    kinds: list[str]
    values: list[str]
    lines: list[int]
    columns: list[int]
    starts: list[int]
    comments: list[RawComment]

    def lexemes(self) -> list[Lexeme]:
        """The tokens as lark reads them (a :data:`HEAD` becomes the tokens it is made of)."""
        out = []
        for k, v, line, col, start in zip(
            self.kinds, self.values, self.lines, self.columns, self.starts, strict=True
        ):
            if k == HEAD:
                out.extend(_head_lexemes(v, line, col, start))
            elif k == ARGS:
                out.extend(_args_lexemes(v, line, col, start))
            else:
                out.append(Lexeme(k, v, line, col, start, start + len(v)))
        return out


def split_head(value: str) -> tuple[list[tuple[str, int]], int]:
    """A :data:`HEAD`'s names with their offsets in it (type first, then the resources),
    and the offset of its ``φ``/``phi``."""
    names = []
    at = value.index("^")
    names.append((value[:at], 0))
    close = value.index(">", at)
    offset = at + 2
    for resource in value[offset:close].split(","):
        names.append((resource, offset))
        offset += len(resource) + 1
    return names, close + 1


def split_args(value: str) -> list[tuple[str, int, str | None, int]]:
    """An :data:`ARGS` token's items: ``(name, offset, value or None, value's offset)``.

    A plain name has no value (offset ``-1``); ``key=value`` has both (offsets in the
    token's text).
    """
    items: list[tuple[str, int, str | None, int]] = []
    if len(value) == 2:
        return items
    at = 1
    for part in value[1:-1].split(","):
        if part[0] == " ":
            part = part[1:]
            at += 1
        key, eq, val = part.partition("=")
        items.append((key, at, val, at + len(key) + 1) if eq else (key, at, None, -1))
        at += len(part) + 1
    return items


def _args_lexemes(value: str, line: int, column: int, start: int) -> list[Lexeme]:
    def lexeme(kind: str, text: str, at: int) -> Lexeme:
        return Lexeme(kind, text, line, column + at, start + at, start + at + len(text))

    out = [lexeme("LPAREN", "(", 0)]
    for n, (name, at, val, val_at) in enumerate(split_args(value)):
        if n:
            out.append(lexeme("_COMMA", ",", value.rindex(",", 0, at)))
        out.append(lexeme("NAME", name, at))
        if val is not None:
            out.append(lexeme("_EQUALS", "=", val_at - 1))
            out.append(lexeme("NAME", val, val_at))
    out.append(lexeme("RPAREN", ")", len(value) - 1))
    return out


def _head_lexemes(value: str, line: int, column: int, start: int) -> list[Lexeme]:
    names, phi = split_head(value)
    (type_, _), resources = names[0], names[1:]
    out = [Lexeme("NAME", type_, line, column, start, start + len(type_))]
    for kind, text, at in (("_CARET", "^", len(type_)), ("_LANGLE", "<", len(type_) + 1)):
        out.append(Lexeme(kind, text, line, column + at, start + at, start + at + 1))
    for n, (text, at) in enumerate(resources):
        if n:
            out.append(Lexeme("_COMMA", ",", line, column + at - 1, start + at - 1, start + at))
        out.append(Lexeme("NAME", text, line, column + at, start + at, start + at + len(text)))
    out.append(Lexeme("_RANGLE", ">", line, column + phi - 1, start + phi - 1, start + phi))
    kind = "PHI" if value[phi:] == "φ" else "PHI_ASCII"
    out.append(Lexeme(kind, value[phi:], line, column + phi, start + phi, start + len(value)))
    return out


class Scanner(NamedTuple):
    """The compiled token patterns of the grammar: one regex and the keyword tables."""

    pattern: re.Pattern[str]
    keywords: dict[str, dict[str, str]]

    @classmethod
    def build(cls, terminals: Iterable[Any], ignore: Iterable[str]) -> Scanner:
        """Compile lark ``TerminalDef``\\ s (``name``, ``pattern``, ``priority``) in lark's order.

        String terminals that ``NAME`` also matches (``main``, ``phi``, ``φ`` …)
        become keywords: ``NAME`` matches them and the table renames the token,
        exactly as lark's own lexer does.
        """
        terminals = list(terminals)
        ignore = set(ignore)
        regexes = [t for t in terminals if t.pattern.type == "re" and t.name not in ignore]
        keywords: dict[str, dict[str, str]] = {}
        embedded = set()
        for t in terminals:
            if t.pattern.type != "str" or t.name in ignore:
                continue
            for r in regexes:
                if t.priority == r.priority and re.fullmatch(
                    r.pattern.to_regexp(), t.pattern.value
                ):
                    keywords.setdefault(r.name, {})[t.pattern.value] = t.name
                    embedded.add(t.name)
                    break
        kept = [t for t in terminals if t.name not in embedded and t.name not in ignore]
        kept.sort(key=lambda t: (-t.priority, -t.pattern.max_width, -len(t.pattern.value), t.name))
        skip = "|".join(t.pattern.to_regexp() for t in terminals if t.name in ignore)
        groups = "|".join(f"(?P<{t.name}>{t.pattern.to_regexp()})" for t in kept)
        by_name = {t.name: t for t in terminals}
        reserved = keywords.get("NAME", {})
        for kind, made in ((ARGS, _args_pattern), (HEAD, _head_pattern)):
            extra = made(by_name, reserved)
            if extra is not None:
                groups = f"(?P<{kind}>{extra})|{groups}"
        # A character no terminal matches is caught by the last group, so that
        # finditer never skips input silently.
        pattern = re.compile(f"(?:{skip})?(?:{groups}|(?P<_BAD>[\\s\\S]))")
        return cls(pattern, keywords)


def _plain_name(terminals: dict[str, Any], keywords: dict[str, str]) -> str:
    """The regex of a ``NAME`` that is not a keyword (so that it is one in lark's scan too)."""
    name_re = terminals["NAME"].pattern.to_regexp()
    reserved = "|".join(re.escape(k) for k in sorted(keywords, key=len, reverse=True))
    return f"(?!(?:{reserved})(?!\\w)){name_re}" if reserved else name_re


def _args_pattern(terminals: dict[str, Any], keywords: dict[str, str]) -> str | None:
    """The regex of an :data:`ARGS` token (``None`` if a terminal it is made of is gone)."""
    parts = ("NAME", "LPAREN", "RPAREN", "_COMMA", "_EQUALS")
    if not all(p in terminals for p in parts):
        return None
    lparen, rparen, comma, equals = (terminals[p].pattern.to_regexp() for p in parts[1:])
    name = _plain_name(terminals, keywords)
    item = f"{name}(?:{equals}{name})?"
    return f"{lparen}(?:{item}(?:{comma} ?{item})*)?{rparen}"


def _head_pattern(terminals: dict[str, Any], keywords: dict[str, str]) -> str | None:
    """The regex of a :data:`HEAD`, from the grammar's own terminals (``None`` if one is gone).

    Each name is a ``NAME`` that is not a keyword, and the ``φ`` or ``phi`` must
    not run on into a longer name (``φx`` is a ``NAME``), so that a ``HEAD`` is
    exactly the tokens the general scan would give.
    """
    parts = ("NAME", "_CARET", "_LANGLE", "_COMMA", "_RANGLE", "PHI", "PHI_ASCII")
    if not all(p in terminals for p in parts):
        return None
    caret, langle, comma, rangle, phi, phi_ascii = (
        terminals[p].pattern.to_regexp() for p in parts[1:]
    )
    name = _plain_name(terminals, keywords)
    return f"{name}{caret}{langle}{name}(?:{comma}{name})*{rangle}(?:{phi}|{phi_ascii})(?!\\w)"


def scan(text: str, scanner: Scanner) -> Scan:
    """Tokens and comments of ``text``; see the module docstring for the line-end rules."""
    pattern, keywords = scanner
    if not text.endswith("\n"):
        text += "\n"
    kinds: list[str] = []
    values: list[str] = []
    lines: list[int] = []
    columns: list[int] = []
    starts: list[int] = []
    comments: list[RawComment] = []
    add_kind, add_value, add_line = kinds.append, values.append, lines.append
    add_column, add_start = columns.append, starts.append
    line, line_start, depth = 1, 0, 0
    line_has_token = False
    # a line end waiting to see whether an operator follows: (text, line, column, offset)
    pending: tuple[str, int, int, int] | None = None
    last_type: str | None = None  # no token yet: line ends before the first are dropped
    name_keywords = keywords.get("NAME", {})
    other_keywords = {k: v for k, v in keywords.items() if k != "NAME"}
    openers, closers, operators = _OPENERS, _CLOSERS, _LEADING
    for m in pattern.finditer(text):
        kind: Any = m.lastgroup
        start, end = m.span(kind)  # the group ends the match
        value = text[start:end]
        if kind == "NAME":
            kind = name_keywords.get(value, "NAME")
        elif kind == "_NL":
            if value[0] == "#":
                body = value.rstrip("\r\n")
                col = start - line_start + 1
                comments.append(
                    RawComment(body[1:].rstrip(), line, col, col + len(body), not line_has_token)
                )
            if pending is None and depth == 0 and last_type not in _CONTINUE_AFTER_OR_START:
                # the line end sits where the line's text stops: at "\r\n" or "\n"
                at = end - 2 if end >= 2 and text[end - 2] == "\r" else end - 1
                pending = (text[at:end], line, at - line_start + 1, at)
            line += 1
            line_start = end
            line_has_token = False
            continue
        elif kind == "_BAD":
            kind = ERROR
        elif other_keywords:
            table = other_keywords.get(kind)
            if table is not None:
                kind = table.get(value, kind)
        if pending is not None:
            if kind not in operators:
                add_kind("_NL")
                add_value(pending[0])
                add_line(pending[1])
                add_column(pending[2])
                add_start(pending[3])
            pending = None
        if kind in openers:
            depth += 1
        elif depth and kind in closers:
            depth -= 1
        add_kind(kind)
        add_value(value)
        add_line(line)
        add_column(start - line_start + 1)
        add_start(start)
        last_type = kind
        if kind == ERROR and value in _LINE_BREAKS:
            # not a line end of the language, but splitlines() (and so every
            # excerpt and editor) counts one: keep line numbers in step.
            line += 1
            line_start = end
            line_has_token = False
        else:
            line_has_token = True
    if pending is not None:
        add_kind("_NL")
        add_value(pending[0])
        add_line(pending[1])
        add_column(pending[2])
        add_start(pending[3])
    elif kinds and kinds[-1] != "_NL":
        width = len(values[-1])  # a line end of no width, where the last token ends
        add_kind("_NL")
        add_value("")
        add_line(lines[-1])
        add_column(columns[-1] + width)
        add_start(starts[-1] + width)
    return Scan(kinds, values, lines, columns, starts, comments)
