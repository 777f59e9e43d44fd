"""Policy text into the tokens lark's parser reads, with line ends and comments sorted out.

The token patterns are those of ``grammar/cbdsl.lark`` (lark's own terminal
definitions, compiled here into one scanner in lark's priority order, with
keywords such as ``main`` and ``phi`` carved out of ``NAME`` as lark does). The
scanner does two jobs lark's own lexer cannot, in the same pass:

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

__all__ = ["ERROR", "Lexeme", "OPERATORS", "RawComment", "Scan", "Scanner", "scan"]

#: The type of a lexeme made of a character no token matches.
ERROR = "$ERROR"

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
    """The tokens the parser reads (ending with a line end, unless empty) and the comments."""

    tokens: list[Lexeme]
    comments: list[RawComment]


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
        # A character no terminal matches is caught by the last group, so that
        # finditer never skips input silently.
        pattern = re.compile(f"(?:{skip})?(?:{groups}|(?P<_BAD>[\\s\\S]))")
        return cls(pattern, keywords)


def scan(text: str, scanner: Scanner) -> Scan:
    """Tokens and comments of ``text``; see the module docstring for the line-end rules."""
    pattern, keywords = scanner
    if not text.endswith("\n"):
        text += "\n"
    tokens: list[Lexeme] = []
    comments: list[RawComment] = []
    add = tokens.append
    line, line_start, depth = 1, 0, 0
    line_has_token = False
    # a line end waiting to see whether an operator follows
    pending: Lexeme | None = None
    last_type: str | None = None  # no token yet: line ends before the first are dropped
    name_keywords = keywords.get("NAME", {})
    other_keywords = {k: v for k, v in keywords.items() if k != "NAME"}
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
                pending = Lexeme("_NL", text[at:end], line, at - line_start + 1, at, end)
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
            if kind not in _LEADING:
                add(pending)
            pending = None
        if kind in _OPENERS:
            depth += 1
        elif depth and kind in _CLOSERS:
            depth -= 1
        add(Lexeme(kind, value, line, start - line_start + 1, start, end))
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
        add(pending)
    elif tokens and tokens[-1].type != "_NL":
        last = tokens[-1]  # a line end of no width, where the last token ends
        add(Lexeme("_NL", "", last.line, last.end_column, last.end_pos, last.end_pos))
    return Scan(tokens, comments)
