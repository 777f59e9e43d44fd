"""Loading TOML description files into frozen pydantic models, with positioned errors.

Robot and world files are TOML. ``tomllib`` and pydantic know nothing of source
positions once parsing is done, so this module keeps a *key index*: the line and
column where each table header and key was written. A pydantic error at
``('resources', 'Manip', 'joints', 2)`` is then reported at the ``joints = …``
line of the ``[resources.Manip]`` table, as ``robots/x.toml:14:1: error: …``.

Use :func:`load_model`; :func:`key_index` and :func:`locate` are exposed for
validators that want to point at a key themselves.

A data file is untrusted input. Before anything is parsed, :func:`read_data_file`
refuses what is not a regular file (a FIFO, a device, ``/proc`` files whose size
is not what they hold) and files over :data:`MAX_FILE_BYTES`; :func:`load_model`
then refuses nesting deeper than :data:`MAX_NESTING` and numbers of more than
:data:`MAX_DIGITS` digits, each at its line, before ``tomllib`` or pydantic could
recurse or convert without bound (``docs/limits.md``).
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from cbdsl.errors import CbdslIOError, DataFileError, Diagnostic
from cbdsl.source import Span, read_bytes

__all__ = [
    "KeyPath",
    "MAX_DIGITS",
    "MAX_FILE_BYTES",
    "MAX_NESTING",
    "key_index",
    "load_model",
    "locate",
    "model_from_text",
    "parse_toml",
    "read_data_file",
    "read_data_text",
    "read_keyed",
    "scan_limits",
    "validation_diagnostics",
]

#: The largest robot, world or URDF file read [bytes] (2 MiB).
MAX_FILE_BYTES = 2 * 1024**2
#: The deepest nesting of arrays, inline tables and dotted keys in a data file.
MAX_NESTING = 32
#: The most digits a number in a data file may have (in a row, outside strings).
MAX_DIGITS = 100

M = TypeVar("M", bound=BaseModel)
KeyPath = tuple[str | int, ...]

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY = re.compile(
    r"^\s*((?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|\"[^\"]*\"|'[^']*'))*)\s*="
)
_TOML_POS = re.compile(r"\(at line (\d+), column (\d+)\)")


def _split_dotted(key: str) -> list[str]:
    parts = re.findall(r"\"([^\"]*)\"|'([^']*)'|([A-Za-z0-9_\-]+)", key)
    return [a or b or c for a, b, c in parts]


def key_index(text: str) -> dict[KeyPath, tuple[int, int, int]]:
    """Map each table header and key path in a TOML text to ``(line, column, width)``.

    Arrays of tables (``[[obstacles]]``) get their index in the path, as pydantic
    reports it: ``('obstacles', 1, 'height')``. Keys inside inline tables are not
    indexed; errors there are reported at the enclosing key.
    """
    index: dict[KeyPath, tuple[int, int, int]] = {}
    table: KeyPath = ()
    counters: dict[KeyPath, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header and not _KEY.match(line):
            names = _split_dotted(header.group(2))
            base: KeyPath = tuple(names)
            if header.group(1) == "[[":
                n = counters.get(base, -1) + 1
                counters[base] = n
                table = (*base, n)
            else:
                table = base
            col = line.index(header.group(1)) + 1
            index.setdefault(table, (lineno, col, len(line.strip())))
            continue
        key = _KEY.match(line)
        if key:
            path = (*table, *_split_dotted(key.group(1)))
            col = len(line) - len(line.lstrip()) + 1
            index.setdefault(path, (lineno, col, len(line.strip())))
    return index


def locate(
    index: Mapping[KeyPath, tuple[int, int, int]], loc: Sequence[str | int], file: str | None
) -> Span | None:
    """The span of the longest prefix of ``loc`` that was written in the file.

    Parts of ``loc`` that name no key of the file at that place are passed over:
    pydantic puts a discriminated union's tag into the path
    (``('events', 0, 'saturation', 'factor')`` for ``events[0].factor``). A table
    that was never written as a header of its own (``[a.b]`` without ``[a]``) is
    placed at the first key written inside it.
    """
    prefixes: dict[KeyPath, tuple[int, int, int]] = {}
    for key, where in index.items():
        for n in range(1, len(key) + 1):
            known = prefixes.get(key[:n])
            if known is None or where[:2] < known[:2]:
                prefixes[key[:n]] = where
    kept: list[str | int] = []
    for part in loc:
        if (*kept, part) in prefixes:
            kept.append(part)
    for n in range(len(kept), 0, -1):
        hit = index.get(tuple(kept[:n])) or prefixes.get(tuple(kept[:n]))
        if hit:
            line, col, width = hit
            return Span.point(line, col, file=file, width=width)
    return None


def _key_span(text: str, loc: Sequence[str | int], file: str | None) -> Span | None:
    """Where the key at ``loc`` is written, else the file's first line."""
    return locate(key_index(text), loc, file) or _first_line(text, file)


def _first_line(text: str, file: str | None) -> Span | None:
    """The file's first line with something on it (what a top-level problem points at)."""
    for lineno, line in enumerate(text.splitlines(), start=1):
        body = line.split("#", 1)[0].strip()
        if body:
            col = len(line) - len(line.lstrip()) + 1
            return Span.point(lineno, col, file=file, width=len(body))
    return Span.point(1, 1, file=file) if text.strip() else None  # comments only


def _dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def _fields_at(model: Any, loc: Sequence[str | int]) -> set[str]:
    """The keys the models at ``loc`` (below ``model``) accept, for a did-you-mean."""
    current: list[Any] = [model]
    for part in loc:
        nxt: list[Any] = []
        for t in _members(current):
            if isinstance(t, type) and issubclass(t, BaseModel):
                field = t.model_fields.get(part) if isinstance(part, str) else None
                if field is None and isinstance(part, str):
                    field = next((f for f in t.model_fields.values() if f.alias == part), None)
                if field is not None:
                    nxt.append(field.annotation)
                continue
            origin, args = typing.get_origin(t), typing.get_args(t)
            if origin is dict and len(args) == 2:
                nxt.append(args[1])
            elif origin in (tuple, list) and args:
                nxt.extend(a for a in args if a is not Ellipsis)
        current = nxt
    names: set[str] = set()
    for t in _members(current):
        if isinstance(t, type) and issubclass(t, BaseModel):
            for name, field in t.model_fields.items():
                names.add(field.alias or name)
    return names


def _members(types_: list[Any]) -> list[Any]:
    """Union members and Annotated bases unpacked, recursively."""
    out: list[Any] = []
    stack = list(types_)
    while stack:
        t = stack.pop()
        origin = typing.get_origin(t)
        if origin is typing.Annotated:
            stack.append(typing.get_args(t)[0])
        elif origin is typing.Union or isinstance(t, types.UnionType):
            stack.extend(typing.get_args(t))
        elif t is not type(None):
            out.append(t)
    return out


def _did_you_mean(model: Any, loc: Sequence[str | int]) -> tuple[str | None, tuple[str, ...]]:
    """A hint naming the closest accepted key, and the accepted keys, for an unknown key."""
    if model is None or not loc or not isinstance(loc[-1], str):
        return None, ()
    valid = sorted(_fields_at(model, loc[:-1]))
    close = difflib.get_close_matches(loc[-1], valid, n=1, cutoff=0.6)
    hint = f"did you mean `{close[0]}`?" if close else None
    return hint, tuple(valid)


def validation_diagnostics(
    error: ValidationError, text: str, file: str | None, model: Any = None
) -> list[Diagnostic]:
    """One diagnostic per pydantic error, placed at its key and naming the key.

    An unknown key gets the accepted keys of its table as choices (``model`` is the
    file's top-level model) and the closest one as a hint. A problem with no key
    of its own in the file is placed at the table it is about, or at the file's
    first line for a key missing at the top level.
    """
    index = key_index(text)
    out = []
    for e in error.errors(include_url=False):
        loc = [p for p in e["loc"] if isinstance(p, (str, int))]
        # pydantic adds union-member and validator tags to loc; keep only real keys
        loc = [
            p for p in loc if not (isinstance(p, str) and ("[" in p or p.startswith("function")))
        ]
        message = e["msg"]
        if message.startswith("Value error, "):
            message = message[len("Value error, ") :]
        choices: tuple[str, ...] = ()
        hint: str | None = None
        ctx = e.get("ctx") or {}
        expected = ctx.get("expected") or ctx.get("expected_tags")
        if isinstance(expected, str) and e["type"] in (
            "literal_error",
            "enum",
            "union_tag_invalid",
        ):
            choices = tuple(re.findall(r"'([^']*)'", expected))
        if e["type"] in ("union_tag_invalid", "union_tag_not_found") and ctx.get("discriminator"):
            loc.append(str(ctx["discriminator"]).strip("'"))  # at the tag's key, e.g. kind = …
        if e["type"] == "extra_forbidden":
            hint, choices = _did_you_mean(model, loc)
        where = _dotted(loc)
        span = locate(index, loc, file) or _first_line(text, file)
        out.append(
            Diagnostic(
                message=f"{where}: {message}",
                span=span,
                file=file,
                choices=choices,
                hint=hint,
            )
        )
    return out


def _reject_nonfinite(value: Any) -> KeyPath | None:
    """The path of the first NaN or infinity in parsed TOML (iteratively: no recursion)."""
    stack: list[tuple[KeyPath, Any]] = [((), value)]
    while stack:
        path, v = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            return path
        if isinstance(v, dict):
            stack.extend(((*path, k), x) for k, x in reversed(list(v.items())))
        elif isinstance(v, list):
            stack.extend(((*path, i), x) for i, x in reversed(list(enumerate(v))))
    return None


def _too_deep(value: Any, limit: int = MAX_NESTING) -> KeyPath | None:
    """The path of the first value nested deeper than ``limit`` (iteratively)."""
    stack: list[tuple[KeyPath, Any]] = [((), value)]
    while stack:
        path, v = stack.pop()
        if len(path) > limit:
            return path[: limit + 1]
        if isinstance(v, dict):
            stack.extend(((*path, k), x) for k, x in v.items())
        elif isinstance(v, list):
            stack.extend(((*path, i), x) for i, x in enumerate(v))
    return None


def read_data_file(path: str | Path, what: str = "data file") -> bytes:
    """The bytes of a robot, world or URDF file, at most :data:`MAX_FILE_BYTES`, from an
    ordinary file only (:func:`cbdsl.source.read_bytes`; exit code 2 otherwise)."""
    return read_bytes(path, what, MAX_FILE_BYTES)


def read_keyed(path: str | Path, what: str) -> tuple[str, str, str, str]:
    """A data file read once, with its cache key: ``(file, resolved path, digest, text)``.

    Loaders cache what they parse under this key (the path as given and resolved,
    and a BLAKE2b digest of the text), so an edited file is parsed again.
    """
    import hashlib

    text = read_data_text(path, what)
    digest = hashlib.blake2b(text.encode()).hexdigest()
    return str(path), str(Path(path).resolve()), digest, text


def read_data_text(path: str | Path, what: str = "data file") -> str:
    """:func:`read_data_file` decoded as UTF-8 (a decoding error is a :class:`CbdslIOError`)."""
    data = read_data_file(path, what)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CbdslIOError(
            f"not UTF-8 text (byte {exc.start}): a {what} is a text file", file=str(path)
        ) from None
    if "\x00" in text:
        raise CbdslIOError(
            f"a NUL byte at byte {data.index(0)}: a {what} is a text file", file=str(path)
        )
    return text


def _position(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    return line, offset - (text.rfind("\n", 0, offset) + 1) + 1


#: What :func:`scan_limits` looks at: comments, string openers, brackets and digit runs.
_LIMIT_TOKENS = re.compile("#[^\n]*|\"\"\"|'''|\"|'|[\\[{]|[\\]}]|[0-9][0-9_]*")


def scan_limits(text: str) -> tuple[str, int] | None:
    """The first nesting deeper than :data:`MAX_NESTING` or number longer than :data:`MAX_DIGITS`.

    Returns ``(problem, offset)`` or ``None``. Strings and comments are skipped, so
    only the TOML's own brackets and digits count; this runs before ``tomllib``,
    whose parser would recurse once per bracket.
    """
    depth = 0
    i, n = 0, len(text)
    while i < n:
        m = _LIMIT_TOKENS.search(text, i)
        if m is None:
            return None
        token, at = m.group(), m.start()
        i = m.end()
        c = token[0]
        if c == "#":
            continue
        if c in "\"'":
            k = i
            while True:
                k = text.find(token, k)
                if k < 0:
                    return None  # tomllib reports the unterminated string
                if c == '"' and _escaped(text, k):
                    k += 1
                    continue
                break
            i = k + len(token)
        elif c in "[{":
            depth += 1
            if depth > MAX_NESTING:
                return f"nested more than {MAX_NESTING} deep (the limit for data files)", at
        elif c in "]}":
            depth = max(0, depth - 1)
        elif len(token) - token.count("_") > MAX_DIGITS:
            return f"a number with more than {MAX_DIGITS} digits (the limit for data files)", at
    return None


def _escaped(text: str, k: int) -> bool:
    backslashes = 0
    while k - 1 - backslashes >= 0 and text[k - 1 - backslashes] == "\\":
        backslashes += 1
    return backslashes % 2 == 1


def parse_toml(text: str, file: str | None, error: type[DataFileError] = DataFileError) -> dict:
    """``tomllib.loads`` within the limits, every failure an ``error`` at its line."""
    limit = scan_limits(text)
    if limit is not None:
        line, col = _position(text, limit[1])
        raise error(limit[0], span=Span.point(line, col, file=file), file=file)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        pos = _TOML_POS.search(msg)
        span = Span.point(int(pos.group(1)), int(pos.group(2)), file=file) if pos else None
        if span is None:  # "(at end of document)"
            lines = text.splitlines() or [""]
            span = Span.point(len(lines), len(lines[-1]) + 1, file=file)
        message = _TOML_POS.sub("", msg).replace("(at end of document)", "").strip()
        raise error(
            f"malformed TOML: {message} (at the end of the file)"
            if pos is None
            else f"malformed TOML: {message}",
            span=span,
            file=file,
        ) from None
    except (ValueError, RecursionError) as exc:  # beyond what scan_limits knows
        raise error(
            f"cannot read the TOML: {exc}", span=_first_line(text, file), file=file
        ) from None
    deep = _too_deep(data)
    if deep is not None:
        raise error(
            f"{_dotted(deep)}: nested more than {MAX_NESTING} deep (the limit for data files)",
            span=_key_span(text, deep, file),
            file=file,
        )
    return data


def load_model(
    path: str | Path,
    model: type[M],
    error: type[DataFileError] = DataFileError,
    context: Mapping[str, Any] | None = None,
    what: str = "data file",
) -> M:
    """Read a TOML file and validate it as ``model``.

    Raises :class:`~cbdsl.errors.CbdslIOError` (exit code 2) when the file cannot
    be read or is no ordinary file (:func:`read_data_file`), and ``error`` with one
    positioned diagnostic per problem when the TOML is malformed, too deep, holds
    NaN, infinity or an over-long number, or does not validate. The validation
    context gets ``path`` (the file's :class:`~pathlib.Path`) besides ``context``.
    """
    path = Path(path)
    file = str(path)
    text = read_data_text(path, what)
    return model_from_text(text, file, model, error, {"path": path, **(context or {})})


def model_from_text(
    text: str,
    file: str | None,
    model: type[M],
    error: type[DataFileError] = DataFileError,
    context: Mapping[str, Any] | None = None,
) -> M:
    """The TOML ``text`` validated as ``model``; errors as :func:`load_model` gives them."""
    data = parse_toml(text, file, error)
    bad = _reject_nonfinite(data)
    if bad is not None:
        raise error(
            f"{_dotted(bad)}: must be a finite number, not nan or inf",
            span=_key_span(text, bad, file),
            file=file,
        )
    try:
        return model.model_validate(data, context=dict(context or {}))
    except ValidationError as exc:
        raise error.from_diagnostics(validation_diagnostics(exc, text, file, model)) from None
    except RecursionError:
        raise error(
            f"nested more than {MAX_NESTING} deep (the limit for data files)",
            span=_first_line(text, file),
            file=file,
        ) from None
