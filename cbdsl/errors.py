"""The one error root, :class:`CbdslError`, and the diagnostics it carries.

Everything a user can get wrong (policy syntax, names, robot and world files,
parameters, command-line use) raises a subclass of :class:`CbdslError`. Raw
lark, pydantic, tomllib or pinocchio exceptions are translated at the boundary
where they occur and never reach a user.

An error carries one or more :class:`Diagnostic` records. Each has a severity,
a message, an optional :class:`~cbdsl.source.Span`, and the valid choices or
expected tokens written in words. :meth:`Diagnostic.render` prints the
compiler-style form::

    policies/x.cb:3:17: error: expected an operator or ')' after 'H^<Base>φ'
        main = H^<Base>φ H^<Manip>φ
                         ^~~~~~~~~~
      expected: '◁', ';', '→', '⇌' or ')'

Everything rendered passes through :func:`terminal_safe`: control characters
(C0 but the tab, DEL, C1), line and paragraph separators, bidirectional-text
controls and lone surrogates are shown as escapes (``\\x1b``, ``\\u202e``), so a
policy or file name holding ``ESC [2J`` cannot clear or reorder the user's
terminal; the caret line stays under the right characters.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from enum import StrEnum

from pydantic import BaseModel, ConfigDict

from cbdsl.source import Span, read_source, source_lines

__all__ = [
    "BindingError",
    "CbdslError",
    "CbdslIOError",
    "CbdslSyntaxError",
    "CheckError",
    "DataFileError",
    "Diagnostic",
    "ParameterError",
    "RobotFileError",
    "Severity",
    "UsageError",
    "WorldFileError",
    "excerpt",
    "terminal_safe",
    "words",
]

#: What a terminal must not be sent raw: C0 controls but the tab, DEL and C1,
#: U+2028/U+2029 and the bidirectional embeddings, overrides and isolates
#: (U+061C, U+200E/F, U+202A–U+202E, U+2066–U+2069), and lone surrogates.
_UNSAFE = re.compile(
    "[\x00-\x08\x0a-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069\ud800-\udfff]"
)


def _escape(ch: str) -> str:
    code = ord(ch)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def terminal_safe(text: str) -> str:
    """``text`` with every character a terminal would act on shown as an escape."""
    return _UNSAFE.sub(lambda m: _escape(m.group()), text)


def excerpt(text: str, span: Span) -> str:
    """The source line that ``span`` starts on, with a caret line under the region.

    The line is shown through :func:`terminal_safe`, and the caret line counts
    each escape's width. Tabs are kept in the caret line so that the caret
    stays under the right character in a terminal. Returns ``""`` when the
    line is not in ``text``.
    """
    line = source_lines(text).line(span.line)
    if line is None:
        return ""
    start = min(span.column - 1, len(line))
    stop = span.end_column - 1 if span.end_line == span.line else len(line)
    stop = max(start + 1, min(stop, max(len(line), start + 1)))
    if _UNSAFE.search(line) is None:
        pad = "".join(ch if ch == "\t" else " " for ch in line[:start])
        return f"    {line}\n    {pad}^{'~' * (stop - start - 1)}"
    shown = [_escape(ch) if _UNSAFE.match(ch) else ch for ch in line]
    pad = "".join(ch if ch == "\t" else " " * len(ch) for ch in shown[:start])
    width = sum(len(ch) for ch in shown[start:stop]) or 1
    return f"    {''.join(shown)}\n    {pad}^{'~' * (width - 1)}"


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


def words(items: Iterable[str], conjunction: str = "or") -> str:
    """``['a', 'b', 'c']`` → ``"a, b or c"``: a list as a sentence reads it."""
    items = list(items)
    if not items:
        return ""
    if len(items) == 1:
        return items[0]
    return f"{', '.join(items[:-1])} {conjunction} {items[-1]}"


class Diagnostic(BaseModel):
    """One problem (or warning) found in user input, with where and what would be valid."""

    model_config = ConfigDict(frozen=True)

    severity: Severity = Severity.ERROR
    message: str
    span: Span | None = None
    file: str | None = None
    expected: tuple[str, ...] = ()
    choices: tuple[str, ...] = ()
    hint: str | None = None

    @property
    def where(self) -> str | None:
        """``file:line:col``, ``file`` or ``None``."""
        if self.span is None:
            return self.file
        span = self.span if self.span.file or not self.file else self.span.in_file(self.file)
        return span.location()

    def render(self, source_text: str | None = None) -> str:
        """The compiler-style text, with the source line and a caret when the text is known.

        Without ``source_text`` the file named by the span is read if it exists.
        """
        head = f"{self.severity.value}: {terminal_safe(self.message)}"
        where = self.where
        lines = [f"{terminal_safe(where)}: {head}" if where else head]
        if self.span is not None:
            text = source_text if source_text is not None else _read_quietly(self.span.file)
            if text:
                shown = excerpt(text, self.span)
                if shown:
                    lines.append(shown)
        if self.expected:
            lines.append(f"  expected: {terminal_safe(words(self.expected))}")
        if self.choices:
            lines.append(f"  valid choices: {terminal_safe(', '.join(self.choices))}")
        if self.hint:
            lines.append(f"  hint: {terminal_safe(self.hint)}")
        return "\n".join(lines)


def _read_quietly(file: str | None) -> str | None:
    """The text of ``file`` for an excerpt, or ``None`` if it cannot be read as a policy."""
    if not file:
        return None
    try:
        return read_source(file)
    except CbdslError:
        return None


class CbdslError(Exception):
    """Root of every error cbdsl reports to a user.

    Build it from one message (with optional span, expected tokens, choices and
    hint) or from a sequence of :class:`Diagnostic` records via
    :meth:`from_diagnostics`. ``exit_code`` is what the CLI exits with.
    """

    exit_code: int = 1

    def __init__(
        self,
        message: str,
        *,
        span: Span | None = None,
        file: str | None = None,
        expected: Sequence[str] = (),
        choices: Sequence[str] = (),
        hint: str | None = None,
    ) -> None:
        super().__init__(message)
        self.diagnostics: tuple[Diagnostic, ...] = (
            Diagnostic(
                message=message,
                span=span,
                file=file,
                expected=tuple(expected),
                choices=tuple(choices),
                hint=hint,
            ),
        )

    @classmethod
    def from_diagnostics(cls, diagnostics: Sequence[Diagnostic]) -> CbdslError:
        """One error holding several diagnostics (``check`` reports them all at once)."""
        if not diagnostics:
            raise ValueError("an error needs at least one diagnostic")
        first = diagnostics[0]
        err = cls(first.message, span=first.span, file=first.file)
        err.diagnostics = tuple(diagnostics)
        return err

    @property
    def span(self) -> Span | None:
        """The span of the first diagnostic."""
        return self.diagnostics[0].span

    def render(self, sources: Mapping[str, str] | None = None) -> str:
        """Every diagnostic rendered, one after the other; each file is read at most once."""
        texts: dict[str, str | None] = dict(sources or {})
        out = []
        for d in self.diagnostics:
            file = d.span.file if d.span else None
            if file and file not in texts:
                texts[file] = _read_quietly(file)
            out.append(d.render((texts.get(file) or "") if file else None))
        return "\n".join(out)

    def __str__(self) -> str:
        return "\n".join(
            terminal_safe(f"{d.where}: {d.message}" if d.where else d.message)
            for d in self.diagnostics
        )


class CbdslSyntaxError(CbdslError):
    """A policy or expression that does not parse."""


class CheckError(CbdslError):
    """A policy that parses but is wrong: undefined names, arity, recursion, types."""


class BindingError(CbdslError):
    """A policy that cannot be bound to its robot and world."""


class DataFileError(CbdslError):
    """A robot or world description file that is malformed or inconsistent."""


class RobotFileError(DataFileError):
    """A robot description file (``robots/*.toml``) that is wrong."""


class WorldFileError(DataFileError):
    """A world file that is wrong."""


class ParameterError(CbdslError):
    """A numeric parameter outside its valid range (SOR ω, grid sizes, tolerances)."""


class UsageError(CbdslError):
    """A command line that makes no sense."""

    exit_code = 2


class CbdslIOError(CbdslError):
    """A file that cannot be read or written."""

    exit_code = 2
