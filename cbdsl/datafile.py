"""Loading TOML description files into frozen pydantic models, with positioned errors.

Robot and world files are TOML. ``tomllib`` and pydantic know nothing of source
positions once parsing is done, so this module keeps a *key index*: the line and
column where each table header and key was written. A pydantic error at
``('resources', 'Manip', 'joints', 2)`` is then reported at the ``joints = …``
line of the ``[resources.Manip]`` table, as ``robots/x.toml:14:1: error: …``.

Use :func:`load_model`; :func:`key_index` and :func:`locate` are exposed for
validators that want to point at a key themselves.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError

from cbdsl.errors import CbdslIOError, DataFileError, Diagnostic
from cbdsl.source import Span

__all__ = ["KeyPath", "key_index", "load_model", "locate", "validation_diagnostics"]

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
    (``('events', 0, 'saturation', 'factor')`` for ``events[0].factor``).
    """
    prefixes = {key[:n] for key in index for n in range(1, len(key) + 1)}
    kept: list[str | int] = []
    for part in loc:
        if (*kept, part) in prefixes:
            kept.append(part)
    loc = kept
    for n in range(len(loc), 0, -1):
        hit = index.get(tuple(loc[:n]))
        if hit:
            line, col, width = hit
            return Span.point(line, col, file=file, width=width)
    return None


def _dotted(loc: Sequence[str | int]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def validation_diagnostics(error: ValidationError, text: str, file: str | None) -> list[Diagnostic]:
    """One diagnostic per pydantic error, placed at its key and naming the key."""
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
        where = _dotted(loc)
        out.append(
            Diagnostic(
                message=f"{where}: {message}",
                span=locate(index, loc, file),
                file=file,
                choices=choices,
            )
        )
    return out


def _reject_nonfinite(value: Any, path: KeyPath = ()) -> KeyPath | None:
    if isinstance(value, float) and not math.isfinite(value):
        return path
    if isinstance(value, dict):
        for k, v in value.items():
            bad = _reject_nonfinite(v, (*path, k))
            if bad is not None:
                return bad
    if isinstance(value, list):
        for i, v in enumerate(value):
            bad = _reject_nonfinite(v, (*path, i))
            if bad is not None:
                return bad
    return None


def load_model(
    path: str | Path,
    model: type[M],
    error: type[DataFileError] = DataFileError,
    context: Mapping[str, Any] | None = None,
) -> M:
    """Read a TOML file and validate it as ``model``.

    Raises :class:`~cbdsl.errors.CbdslIOError` (exit code 2) when the file cannot
    be read, and ``error`` with one positioned diagnostic per problem when the
    TOML is malformed, holds NaN or infinity, or does not validate. The validation
    context gets ``path`` (the file's :class:`~pathlib.Path`) besides ``context``.
    """
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CbdslIOError(f"no such file: {file}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CbdslIOError(f"cannot read {file}: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        pos = _TOML_POS.search(msg)
        span = Span.point(int(pos.group(1)), int(pos.group(2)), file=file) if pos else None
        raise error(
            f"malformed TOML: {_TOML_POS.sub('', msg).strip()}", span=span, file=file
        ) from None
    bad = _reject_nonfinite(data)
    if bad is not None:
        raise error(
            f"{_dotted(bad)}: must be a finite number, not nan or inf",
            span=locate(key_index(text), bad, file),
            file=file,
        )
    try:
        return model.model_validate(data, context={"path": path, **(context or {})})
    except ValidationError as exc:
        raise error.from_diagnostics(validation_diagnostics(exc, text, file)) from None
