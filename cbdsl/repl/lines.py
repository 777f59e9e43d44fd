"""What one REPL input is: a statement (and its buffer key), unfinished, or a reply's text.

The line rules are the policy file's (:mod:`cbdsl.syntax.lexer`), so a file and the
REPL join lines the same way.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["REPL_FILE", "Reply", "begins_with_operator", "needs_more", "statement_key"]

#: The name diagnostics give the session's policy.
REPL_FILE = "<repl>"

_STATEMENT = re.compile(
    r"\s*(?:(?P<kw>robot|world|main)\b"
    r"|option\s+(?P<option>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)\s*(?:\([^()]*\))?\s*=(?!=))"
)


def statement_key(text: str) -> str | None:
    """The buffer key ``text`` sets if it is a statement (``def:move`` …), else ``None``."""
    m = _STATEMENT.match(text)
    if m is None:
        return None
    if m["kw"]:
        return m["kw"]
    if m["option"]:
        return f"option:{m['option']}"
    return f"def:{m['name']}"


def needs_more(text: str) -> bool:
    """Whether ``text`` is an unfinished statement, by the line rules of a policy file.

    The policy scanner decides, exactly as for a file: a line end inside brackets
    (``( [ < {``) or after an operator, ``=``, ``,``, ``^``, ``/`` or a step's ``@``
    does not end the statement (:mod:`cbdsl.syntax.lexer`).
    """
    from cbdsl.syntax.lexer import scan
    from cbdsl.syntax.parser import _scanner

    tokens = scan(text, _scanner()).tokens
    return bool(tokens) and tokens[-1].type == "_NL" and tokens[-1].value == ""


def begins_with_operator(line: str) -> bool:
    """Whether ``line`` begins with an operator or ``@``: in a file it goes on the statement
    before it."""
    from cbdsl.syntax.lexer import OPERATORS, scan
    from cbdsl.syntax.parser import _scanner

    if not line.strip():
        return False
    tokens = scan(line, _scanner()).tokens
    return bool(tokens) and (tokens[0].type in OPERATORS or tokens[0].type == "AT")


@dataclass(frozen=True)
class Reply:
    """What the session says back: text to print, whether the input was accepted, quit."""

    text: str = ""
    ok: bool = True
    quit: bool = False
