"""One REPL session: text in, a :class:`Reply` out, with the session's policy kept checked.

Each input is one of

* a **composition expression**, e.g. ``H^<Base>φ(B) ◁ H^<Manip>φ(line)``: it becomes
  the session's ``main`` (replacing the previous one);
* a **statement** of the policy language: ``robot NAME``, ``world NAME``,
  ``option key = value``, a definition ``move(to) = …`` or ``main = …``; a statement
  whose key is already set replaces it (a redefinition);
* a **command** starting with ``:`` (``:help`` lists them, see :mod:`cbdsl.repl.commands`);
* blank, or a ``#`` comment: ignored.

Every change is checked as a whole policy, with the same checks as ``cbdsl check``
(syntax, names, arity, binding to the robot and world files). A change is refused
when one of its own lines has an error; errors it causes elsewhere (say, ``main``
no longer binds after ``robot tiago``) are reported, and the change kept, so that
switching robot and then fixing ``main`` works. Diagnostics name the virtual file
``<repl>`` with the line numbers ``:show`` prints.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from cbdsl.errors import CbdslError, CbdslSyntaxError, Diagnostic, Severity
from cbdsl.repl.buffer import Buffer, Entry
from cbdsl.repl.commands import run_command
from cbdsl.repl.lines import REPL_FILE, Reply, begins_with_operator, needs_more, statement_key

if TYPE_CHECKING:
    from cbdsl.syntax.ast import Policy

__all__ = [
    "REPL_FILE",
    "ReplSession",
    "Reply",
    "begins_with_operator",
    "needs_more",
    "statement_key",
]


def _render(diagnostics: Sequence[Diagnostic], text: str) -> str:
    return "\n".join(d.render(text) for d in diagnostics)


class ReplSession:
    """A policy built one statement at a time, checked after every change (see the module).

    ``ascii`` chooses how compositions are echoed (``<|`` rather than ``◁``).
    ``history`` holds earlier buffers, for ``:undo``.
    """

    def __init__(
        self, robot: str = "pioneer2_edubot", world: str = "experiment1", *, ascii: bool = False
    ) -> None:
        self.buffer = Buffer.start(robot, world)
        self.history: list[Buffer] = []
        self.ascii = ascii
        # definition checks by (robot, world, options, text and place); the header
        # is kept with each so that the ids in the keys stay those of live objects
        self._checked: dict[tuple, tuple] = {}

    # ------------------------------------------------------------------ input

    def handle(self, text: str) -> Reply:
        """Act on one input (possibly several lines) and say what happened."""
        stripped = text.strip()
        if not stripped or stripped.startswith("#"):
            return Reply()
        if stripped.startswith(":"):
            return run_command(self, stripped)
        key = statement_key(stripped)
        if key is None:
            return self.enter("main", f"main = {stripped}")
        return self.enter(key, stripped)

    def enter(self, key: str, text: str) -> Reply:
        """Set entry ``key`` to ``text`` if none of its own lines has an error."""
        candidate = self.buffer.with_entry(Entry(key, text))
        diagnostics = self.diagnostics(candidate)
        own = candidate.lines_of(key)
        errors = [d for d in diagnostics if d.severity is Severity.ERROR]
        blocking = [d for d in errors if d.span is None or (_in_repl(d) and d.span.line in own)]
        elsewhere = [d for d in errors if d.span is not None and not _in_repl(d)]
        if elsewhere and not blocking:
            # an error in the robot or world file that this change brought about
            before = {(d.message, d.span) for d in self.diagnostics()}
            blocking = [d for d in elsewhere if (d.message, d.span) not in before]
        shown = _render(diagnostics, candidate.text())
        if blocking:
            return Reply(shown, ok=False)
        self.commit(candidate)
        echo = self.describe(key)
        return Reply("\n".join(t for t in (echo, shown) if t))

    def commit(self, buffer: Buffer) -> None:
        """Make ``buffer`` the session, keeping the old one for ``:undo``."""
        self.history.append(self.buffer)
        self.buffer = buffer

    def header(self, key: str) -> str:
        """The session's ``robot …`` (``key="robot"``) or ``world …`` statement.

        A session has both from the start (:meth:`Buffer.start`); neither can be dropped.
        """
        entry = self.buffer.get(key)
        assert entry is not None, f"a session always has its {key} statement"
        return entry.text

    # ---------------------------------------------------------------- checks

    def policy(self, buffer: Buffer | None = None) -> Policy:
        """The session (or ``buffer``) parsed; raises CbdslSyntaxError."""
        from cbdsl.syntax import parse_policy

        return parse_policy((buffer or self.buffer).text(), file=REPL_FILE)

    def diagnostics(self, buffer: Buffer | None = None) -> list[Diagnostic]:
        """What ``cbdsl check`` would say of the session, less what a session in progress lacks.

        Without a main, the language checks and the header's robot, world and
        options are checked, and the missing main is not an error. Every
        definition's own atoms are bound (resources, targets not taken from its
        parameters) whether or not main uses it yet, and definitions not (yet)
        used by main are never warned about.
        """
        from cbdsl.binding.checks import (
            check_with_binding,
            load_context,
        )
        from cbdsl.syntax import check_policy

        buffer = buffer or self.buffer
        try:
            policy = self.policy(buffer)
        except CbdslSyntaxError as exc:
            return list(exc.diagnostics)
        if len(policy.statements) != len(buffer.entries):
            return [
                Diagnostic(
                    message="enter one statement at a time",
                    hint="use :load FILE to read a whole policy",
                )
            ]
        if buffer.has_main:
            found = check_with_binding(policy)
        else:
            found = [d for d in check_policy(policy) if not _about_missing_main(d)]
            if not found:
                found = load_context(policy)[1]
        if not any(d.severity is Severity.ERROR for d in found):
            found += self._definitions_checked(policy, buffer)
        unique = {(d.message, d.span): d for d in found if not _about_unused(d)}
        return sorted(unique.values(), key=_position)

    def _definitions_checked(self, policy: Policy, buffer: Buffer) -> list[Diagnostic]:
        """Every definition's binding diagnostics, each computed once per session.

        A definition's checks depend on its text, its place (the lines its
        diagnostics point at), the options and the robot and world files, so they
        are kept under those: a session of hundreds of definitions checks only
        the one just entered (the files are cached by their bytes, so an edited
        file is a new key).
        """
        from cbdsl.binding.checks import definitions_diagnostics, load_header

        header, _ = load_header(policy)
        options = tuple(e.text for e in buffer.entries if e.group == "option")
        out: list[Diagnostic] = []
        for definition in policy.definitions:
            key = f"def:{definition.name.text}"
            entry = buffer.get(key)
            place = (entry.text if entry else None, buffer.lines_of(key).start)
            cache_key = (id(header.robot), id(header.world), options, place)
            hit = self._checked.get(cache_key)
            if hit is None:
                hit = (header, definitions_diagnostics(policy, (definition,)))
                self._checked[cache_key] = hit
            out.extend(hit[1])
        return out

    def problems(self) -> str:
        """The session's current diagnostics, rendered ('' when there are none)."""
        return _render(self.diagnostics(), self.buffer.text())

    # ---------------------------------------------------------------- views

    def describe(self, key: str) -> str:
        """The canonical form of entry ``key`` as the session now has it."""
        from cbdsl.syntax import format_expression
        from cbdsl.syntax.ast import Definition, MainDecl

        try:
            policy = self.policy()
        except CbdslError:
            return ""
        if key == "main":
            main = next(s for s in policy.statements if isinstance(s, MainDecl))
            return f"main = {format_expression(main.body, ascii=self.ascii)}"
        if key.startswith("def:"):
            name = key.split(":", 1)[1]
            d = next(
                s for s in policy.statements if isinstance(s, Definition) and s.name.text == name
            )
            params = f"({', '.join(p.text for p in d.params)})" if d.params else ""
            return f"{name}{params} = {format_expression(d.body, ascii=self.ascii)}"
        entry = self.buffer.get(key)
        return entry.text if entry else ""


def _in_repl(d: Diagnostic) -> bool:
    """Whether a diagnostic points into the session's own text (not a robot or world file)."""
    file = d.span.file if d.span is not None else None
    return file in (None, REPL_FILE)


def _position(d: Diagnostic) -> tuple[int, int]:
    return (d.span.line, d.span.column) if d.span is not None else (0, 0)


def _about_missing_main(d: Diagnostic) -> bool:
    return d.message.startswith("the policy names no main")


def _about_unused(d: Diagnostic) -> bool:
    return d.severity is Severity.WARNING and d.message.endswith("is never used by main")
