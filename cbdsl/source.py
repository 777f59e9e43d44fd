"""Source positions: where in which file a thing was written.

Every AST node, every robot or world file value that can be wrong, and every
user-facing error carries a :class:`Span`. Lines and columns are 1-based, as
editors and compilers print them; ``end_column`` is exclusive.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["Span", "excerpt", "offsets"]


class Span(BaseModel):
    """A region of source text, 1-based; ``end_column`` points one past the last character."""

    model_config = ConfigDict(frozen=True)

    file: str | None = None
    line: int = Field(ge=1)
    column: int = Field(ge=1)
    end_line: int = Field(ge=1)
    end_column: int = Field(ge=1)

    @classmethod
    def point(cls, line: int, column: int, file: str | None = None, width: int = 1) -> Span:
        """A span of ``width`` characters starting at ``line:column``."""
        return cls(
            file=file, line=line, column=column, end_line=line, end_column=column + max(width, 1)
        )

    def cover(self, other: Span) -> Span:
        """The smallest span holding both ``self`` and ``other`` (same file)."""
        start = min((self.line, self.column), (other.line, other.column))
        end = max((self.end_line, self.end_column), (other.end_line, other.end_column))
        return Span(
            file=self.file, line=start[0], column=start[1], end_line=end[0], end_column=end[1]
        )

    def in_file(self, file: str | None) -> Span:
        """The same region, attributed to ``file``."""
        return self.model_copy(update={"file": file})

    def location(self) -> str:
        """``file:line:col`` as compilers print it (``line:col`` without a file)."""
        where = f"{self.line}:{self.column}"
        return f"{self.file}:{where}" if self.file else where


def excerpt(text: str, span: Span) -> str:
    """The source line that ``span`` starts on, with a caret line under the region.

    Tabs are kept in the caret line so that the caret stays under the right
    character in a terminal. Returns ``""`` when the line is not in ``text``.
    """
    lines = text.splitlines()
    if not 1 <= span.line <= len(lines):
        return ""
    line = lines[span.line - 1]
    start = min(span.column - 1, len(line))
    stop = span.end_column - 1 if span.end_line == span.line else len(line)
    stop = max(start + 1, min(stop, max(len(line), start + 1)))
    pad = "".join(ch if ch == "\t" else " " for ch in line[:start])
    return f"    {line}\n    {pad}^{'~' * (stop - start - 1)}"


def offsets(text: str, span: Span) -> tuple[int, int]:
    """The character offsets ``[start, end)`` of ``span`` in ``text``."""
    lines = text.splitlines(keepends=True)
    start = sum(len(line) for line in lines[: span.line - 1]) + span.column - 1
    end = sum(len(line) for line in lines[: span.end_line - 1]) + span.end_column - 1
    return start, end
