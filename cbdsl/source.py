"""Source positions and source text: where in which file a thing was written.

Every AST node, every robot or world file value that can be wrong, and every
user-facing error carries a :class:`Span`. Lines and columns are 1-based, as
editors and compilers print them; ``end_column`` is exclusive. Lines are those
:meth:`str.splitlines` counts, as the policy scanner counts them.

:class:`SourceLines` indexes a text's lines once (:func:`source_lines` keeps
the last few), so that finding a span's line or offsets costs no more than the
line itself, however many diagnostics a large file has. :func:`read_source`
is the one way a policy file is read: regular files only, at most
:data:`MAX_SOURCE_BYTES`, UTF-8, every failure a
:class:`~cbdsl.errors.CbdslIOError`.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path
from typing import Any, NamedTuple

__all__ = [
    "MAX_SOURCE_BYTES",
    "SourceLines",
    "Span",
    "offsets",
    "read_bytes",
    "read_source",
    "source_lines",
]

#: The largest policy file read [bytes] (16 MiB): far beyond any real policy.
MAX_SOURCE_BYTES = 16 * 1024 * 1024

#: What :meth:`str.splitlines` ends a line at.
_LINE_BREAK = re.compile("\r\n|[\n\r\x0b\x0c\x1c-\x1e\x85\u2028\u2029]")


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


class SourceLines:
    """A text's lines, indexed once: line ``n`` (1-based) is ``text[starts[n-1]:ends[n-1]]``.

    The same lines as ``text.splitlines()`` (a final line break starts no line).
    """

    __slots__ = ("ends", "starts", "text")

    def __init__(self, text: str) -> None:
        starts = [0]
        ends = []
        for m in _LINE_BREAK.finditer(text):
            ends.append(m.start())
            starts.append(m.end())
        if starts[-1] == len(text):
            starts.pop()  # nothing after the last line break
        else:
            ends.append(len(text))
        self.text = text
        self.starts = starts
        self.ends = ends

    def __len__(self) -> int:
        return len(self.starts)

    def line(self, number: int) -> str | None:
        """Line ``number`` (1-based) without its line break; ``None`` past the last line."""
        if not 1 <= number <= len(self.starts):
            return None
        return self.text[self.starts[number - 1] : self.ends[number - 1]]

    def offset(self, line: int, column: int) -> int:
        """The character offset of ``line:column`` (a line past the last starts at the end)."""
        start = self.starts[line - 1] if line <= len(self.starts) else len(self.text)
        return start + column - 1


@functools.lru_cache(maxsize=8)
def source_lines(text: str) -> SourceLines:
    """The line index of ``text``, made once for the last few texts asked about."""
    return SourceLines(text)


def offsets(text: str, span: Span) -> tuple[int, int]:
    """The character offsets ``[start, end)`` of ``span`` in ``text``."""
    lines = source_lines(text)
    return lines.offset(span.line, span.column), lines.offset(span.end_line, span.end_column)


def _refusal(name: str, info: Any, what: str, limit: int) -> str | None:
    """Why the file ``os.stat`` described as ``info`` is not read as a ``what``, if it is not."""
    import stat

    if stat.S_ISDIR(info.st_mode):
        return f"{name} is a folder, not a {what}"
    if not stat.S_ISREG(info.st_mode):
        return (
            f"{name} is not a regular file (a device, pipe or socket): "
            f"a {what} must be an ordinary file"
        )
    if info.st_size > limit:
        return _too_large(name, info.st_size, what, limit)
    return None


def _too_large(name: str, size: int, what: str, limit: int) -> str:
    mib = limit / 2**20
    return (
        f"{name} is too large: {size} bytes, over the {mib:g} MiB limit "
        f"(a {what} may hold at most {limit} bytes ({mib:g} MiB))"
    )


def read_bytes(path: str | Path, what: str, limit: int) -> bytes:
    """The bytes of an input file, or a :class:`~cbdsl.errors.CbdslIOError` saying why not.

    Only a regular file of at most ``limit`` bytes is read: a device, a FIFO or a
    folder is refused before anything is read from it (opened without blocking),
    and so is a file that holds more than its size says (``/proc/self/environ``
    has size 0). ``what`` names the kind of file in the messages. Policies
    (:func:`read_source`) and robot, world and URDF files
    (:func:`cbdsl.datafile.read_data_file`) are all read through here.
    """
    import os

    from cbdsl.errors import CbdslIOError

    name = str(path)
    if "\x00" in name:
        raise CbdslIOError(f"cannot read {name!r}: a file name holds no NUL character")
    try:
        refused = _refusal(name, os.stat(name), what, limit)  # before opening: a device can act
        if refused:
            raise CbdslIOError(refused)
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
        fd = os.open(name, flags)  # should a FIFO replace the file now, it does not block
    except FileNotFoundError:
        raise CbdslIOError(f"no such file: {name}") from None
    except OSError as exc:
        raise CbdslIOError(f"cannot read {name}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        refused = _refusal(name, info, what, limit)  # what was opened, if it changed since
        if refused:
            raise CbdslIOError(refused)
        data = _read_at_most(fd, max(info.st_size, 0) + 1)
    except OSError as exc:
        raise CbdslIOError(f"cannot read {name}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(data) > info.st_size:
        raise CbdslIOError(
            f"{name} holds more than its size ({info.st_size} bytes) says: "
            f"a special file, not a {what}"
        )
    return data


def _read_at_most(fd: int, limit: int) -> bytes:
    """Up to ``limit`` bytes from ``fd``, until its end."""
    import os

    chunks = []
    left = limit
    while left > 0:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            break
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def read_source(path: str | Path) -> str:
    """A policy file's text, or a :class:`~cbdsl.errors.CbdslIOError` saying why not.

    Read as text mode reads it (universal line ends), a leading byte-order mark
    dropped; at most :data:`MAX_SOURCE_BYTES`, from a regular file only
    (:func:`read_bytes`).
    """
    from cbdsl.errors import CbdslIOError

    data = read_bytes(path, "policy file", MAX_SOURCE_BYTES)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CbdslIOError(
            f"cannot read {path}: not UTF-8 text ({exc.reason} at byte {exc.start}): "
            "a policy file is a text file"
        ) from None
    # line ends as text-mode reading gives them: "\r\n" and a lone "\r" become "\n"
    return text.replace("\r\n", "\n").replace("\r", "\n").removeprefix("\ufeff")
