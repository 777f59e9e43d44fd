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
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from enum import StrEnum
from pathlib import Path

from pydantic import BaseModel, ConfigDict

from cbdsl.source import Span, excerpt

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
    "words",
]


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
        head = f"{self.severity.value}: {self.message}"
        lines = [f"{self.where}: {head}" if self.where else head]
        if self.span is not None:
            text = source_text if source_text is not None else _read_quietly(self.span.file)
            if text:
                shown = excerpt(text, self.span)
                if shown:
                    lines.append(shown)
        if self.expected:
            lines.append(f"  expected: {words(self.expected)}")
        if self.choices:
            lines.append(f"  valid choices: {', '.join(self.choices)}")
        if self.hint:
            lines.append(f"  hint: {self.hint}")
        return "\n".join(lines)


def _read_quietly(file: str | None) -> str | None:
    if not file:
        return None
    try:
        return Path(file).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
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
        """Every diagnostic rendered, one after the other."""
        sources = sources or {}
        return "\n".join(
            d.render(sources.get(d.span.file) if d.span and d.span.file else None)
            for d in self.diagnostics
        )

    def __str__(self) -> str:
        return "\n".join(
            f"{d.where}: {d.message}" if d.where else d.message for d in self.diagnostics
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
