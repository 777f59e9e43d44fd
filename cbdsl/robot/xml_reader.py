"""The one XML reader of robot description files (URDF, SRDF): expat, refusing any DTD.

No DOCTYPE is read, so no entity, internal or external, is ever expanded. A
handler refuses content by raising :class:`RefusedError` (message, 1-based line and
column); :func:`read_xml` turns that, malformed XML and too-deep nesting into the
caller's located error.
"""

from __future__ import annotations

from collections.abc import Callable
from xml.parsers import expat

__all__ = ["RefusedError", "read_xml"]


class RefusedError(Exception):
    """Content a handler refuses, at ``line``, ``column`` (1-based)."""

    def __init__(self, message: str, line: int, column: int) -> None:
        super().__init__(message)
        self.line, self.column = line, column


def read_xml(
    text: str,
    kind: str,
    noun: str,
    start: Callable[[str, dict[str, str], int, int], None],
    end: Callable[[str], None],
    error: Callable[[str, int, int], Exception],
) -> None:
    """Parse ``text``, calling ``start(name, attrs, line, column)`` and ``end(name)``.

    ``kind`` names the format in messages ("URDF"), ``noun`` with its article ("a
    URDF"); ``error(message, line, column)`` builds the located error raised.
    """
    parser = expat.ParserCreate()

    def where() -> tuple[int, int]:
        return parser.CurrentLineNumber, parser.CurrentColumnNumber + 1

    def refuse(*_: object) -> None:
        raise RefusedError(f"{noun} may not declare a DOCTYPE (entities are not read)", *where())

    def started(name: str, attrs: dict[str, str]) -> None:
        start(name, attrs, *where())

    parser.StartDoctypeDeclHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.StartElementHandler = started
    parser.EndElementHandler = end
    try:
        parser.Parse(text, True)
    except RefusedError as exc:
        raise error(f"{kind}: {exc}", exc.line, exc.column) from None
    except expat.ExpatError as exc:
        message = expat.ErrorString(exc.code)
        raise error(f"malformed {kind} XML: {message}", exc.lineno, exc.offset + 1) from None
    except RecursionError:
        raise error(f"the {kind}'s XML is nested too deeply", 1, 1) from None
