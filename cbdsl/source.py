"""Source positions: where in which file a thing was written.

Every AST node, every robot or world file value that can be wrong, and every
user-facing error carries a :class:`Span`. Lines and columns are 1-based, as
editors and compilers print them; ``end_column`` is exclusive.
"""

from __future__ import annotations

from typing import Any, NamedTuple

__all__ = ["Span", "excerpt", "offsets"]


class _Place(NamedTuple):
    file: str | None
    line: int
    column: int
    end_line: int
    end_column: int


class Span(_Place):
    """A region of source text, 1-based; ``end_column`` points one past the last character.

    An immutable value (a named tuple), not a pydantic model: a parse makes one
    per token and per node, and a tuple costs a fifth of a model to build. It is
    still a first-class field type in the frozen models that hold it: pydantic
    takes a ``Span`` as it is or validates one from a dict (``model_validate``),
    and serialises it as a dict with the five fields (``model_dump``, JSON).
    Building one checks that every position is an ``int`` of at least 1.
    """

    __slots__ = ()

    def __new__(
        cls,
        file: str | None = None,
        line: int = 0,
        column: int = 0,
        end_line: int = 0,
        end_column: int = 0,
    ) -> Span:
        for name, value in (
            ("line", line),
            ("column", column),
            ("end_line", end_line),
            ("end_column", end_column),
        ):
            if type(value) is not int or value < 1:
                raise ValueError(f"a span's {name} must be an int of at least 1, not {value!r}")
        if file is not None and not isinstance(file, str):
            raise ValueError(f"a span's file must be a string or None, not {file!r}")
        return tuple.__new__(cls, (file, line, column, end_line, end_column))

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
        return Span(file, self.line, self.column, self.end_line, self.end_column)

    def location(self) -> str:
        """``file:line:col`` as compilers print it (``line:col`` without a file)."""
        where = f"{self.line}:{self.column}"
        return f"{self.file}:{where}" if self.file else where

    def as_dict(self) -> dict[str, Any]:
        """The five fields by name, as a model's ``model_dump`` would give them."""
        return self._asdict()

    @classmethod
    def __get_pydantic_core_schema__(cls, source: Any, handler: Any) -> Any:
        from pydantic_core import core_schema as cs

        position = cs.int_schema(ge=1, strict=True)
        fields = cs.typed_dict_schema(
            {
                "file": cs.typed_dict_field(cs.nullable_schema(cs.str_schema()), required=False),
                "line": cs.typed_dict_field(position),
                "column": cs.typed_dict_field(position),
                "end_line": cs.typed_dict_field(position),
                "end_column": cs.typed_dict_field(position),
            },
            extra_behavior="forbid",
        )
        from_dict = cs.no_info_after_validator_function(lambda d: cls(**d), fields)
        return cs.json_or_python_schema(
            json_schema=from_dict,
            python_schema=cs.union_schema([cs.is_instance_schema(cls), from_dict]),
            serialization=cs.plain_serializer_function_ser_schema(cls.as_dict),
        )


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
