"""The canonical text of a policy or expression: what ``cbdsl fmt`` prints.

Canonical means: one spelling per tree, so ``parse(format(tree))`` gives the
tree back (spans aside) and formatting is idempotent.

* **Parentheses** only where the tree needs them. ``◁`` binds tightest and is
  right-associative, ``;`` next, ``→``/``⇌`` loosest; so ``a ◁ (b ◁ c)`` prints
  as ``a ◁ b ◁ c`` while ``(a ◁ b) ◁ c`` keeps its parentheses, and a
  concurrent or sequence nested in one of its own kind keeps them too.
* **Spacing.** Operators have a space on each side; an atom is written tight,
  ``M^<Base,Manip>φ[θ,x/Θ,X](B, hold=ee)``: resources and symbols separated by
  ``,``, arguments by ``, ``, keywords as ``name=value``.
* **Script.** Unicode (``◁ → ⇌ φ θ``) by default, ASCII (``<| -> <-> phi
  theta``) on request; comments are kept as written.
* **Layout.** One statement per line, blank lines between statements kept (at
  most one). A ``main`` or definition whose body is a sequence goes one step
  per line, operators leading, when the line would pass :data:`LINE_WIDTH`
  characters or when comments sit between its steps::

      main = move(pickup, stow)  # to the object
          ⇌ reach(grasp)
          → grip(close)

* **Comments.** A comment on its own line stays on its own line before the
  statement (or sequence step) that follows it; a comment after code stays at
  the end of that line (two spaces, ``#``). A comment that sat inside a
  statement that prints on one line moves before it (own-line comments) or
  after it (the second and later trailing comments).
"""

from __future__ import annotations

from typing import Any, NamedTuple

from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Comment,
    Concurrent,
    Controller,
    Definition,
    Expr,
    Keyword,
    MainDecl,
    Name,
    Number,
    OptionDecl,
    Policy,
    RobotDecl,
    Sequence,
    Signature,
    Statement,
    StepSetting,
    String,
    SubjectTo,
    Symbol,
    WorldDecl,
)
from cbdsl.syntax.registry import symbol_spelling

__all__ = [
    "INDENT",
    "LINE_WIDTH",
    "format_expression",
    "format_policy",
    "format_settings",
    "format_value",
]

#: A statement longer than this is broken at its sequence links.
LINE_WIDTH = 100
#: The indent of continuation lines.
INDENT = "    "

# Precedence levels: the higher, the tighter it binds.
_SEQUENCE, _STEP, _CONCURRENT, _SUBJECT_TO, _ATOM = 1, 2, 3, 4, 5


class _Spelling(NamedTuple):
    subject_to: str
    then: str
    retry: str
    phi: str


_UNICODE = _Spelling("◁", "→", "⇌", "φ")
_ASCII = _Spelling("<|", "->", "<->", "phi")


def _level(expr: Expr) -> int:
    if isinstance(expr, Sequence):
        return _SEQUENCE
    if isinstance(expr, AnnotatedStep):
        return _STEP
    if isinstance(expr, Concurrent):
        return _CONCURRENT
    if isinstance(expr, SubjectTo):
        return _SUBJECT_TO
    return _ATOM


def format_value(value: Name | Number | String) -> str:
    """A name, number or string as written in canonical form (``-0.02``, ``"a \\"b\\""``)."""
    if isinstance(value, Name):
        return value.text
    if isinstance(value, Number):
        return repr(value.value)
    escaped = value.value.replace("\\", "\\\\").replace('"', '\\"')
    return f'"{escaped}"'


def _symbol(sym: Symbol, ascii: bool) -> str:
    return symbol_spelling(sym.name, sym.index, ascii=ascii)


def _signature(sig: Signature, ascii: bool) -> str:
    sigma = ",".join(_symbol(s, ascii) for s in sig.sigma)
    tau = ",".join(_symbol(s, ascii) for s in sig.tau)
    return f"[{sigma}/{tau}]"


def _arguments(args: tuple[Any, ...], kwargs: tuple[Keyword, ...]) -> str:
    parts = [format_value(a) for a in args]
    parts.extend(f"{k.name.text}={format_value(k.value)}" for k in kwargs)
    return f"({', '.join(parts)})" if parts else ""


def _setting(setting: StepSetting) -> str:
    unit = f" {setting.unit.text}" if setting.unit is not None else ""
    return f"{setting.key.text} = {format_value(setting.value)}{unit}"


def format_settings(settings: tuple[StepSetting, ...]) -> str:
    """A step's settings as written after its ``@``: ``{timeout = 30 s, retries = 2}``."""
    return "{" + ", ".join(_setting(s) for s in settings) + "}"


def _format(expr: Expr, sp: _Spelling, ascii: bool) -> str:
    if isinstance(expr, Controller):
        resources = ",".join(r.text for r in expr.resources)
        sig = _signature(expr.signature, ascii) if expr.signature is not None else ""
        return f"{expr.type.text}^<{resources}>{sp.phi}{sig}{_arguments(expr.args, expr.kwargs)}"
    if isinstance(expr, Call):
        return expr.name.text + _arguments(expr.args, expr.kwargs)
    if isinstance(expr, SubjectTo):
        # right-associative: a subject-to on the left needs parentheses, on the right not
        sub = _operand(expr.subordinate, _SUBJECT_TO + 1, sp, ascii)
        dom = _operand(expr.dominant, _SUBJECT_TO, sp, ascii)
        return f"{sub} {sp.subject_to} {dom}"
    if isinstance(expr, Concurrent):
        return " ; ".join(_operand(m, _CONCURRENT + 1, sp, ascii) for m in expr.members)
    if isinstance(expr, AnnotatedStep):
        return f"{_operand(expr.step, _CONCURRENT, sp, ascii)} @ {format_settings(expr.settings)}"
    return _sequence_lines(expr, sp, ascii, broken=False)[0]


def _operand(expr: Expr, at_least: int, sp: _Spelling, ascii: bool) -> str:
    """``expr`` inside an operator: parenthesised when it binds looser than ``at_least``."""
    text = _format(expr, sp, ascii)
    return text if _level(expr) >= at_least else f"({text})"


def _sequence_lines(seq: Sequence, sp: _Spelling, ascii: bool, broken: bool) -> list[str]:
    """The steps with their leading operators; one string, or one per step when ``broken``."""
    steps = [_operand(s, _STEP, sp, ascii) for s in seq.steps]
    ops = [sp.then if link.op.value == "then" else sp.retry for link in seq.links]
    if not broken:
        out = steps[0]
        for op, step in zip(ops, steps[1:], strict=True):
            out += f" {op} {step}"
        return [out]
    return [steps[0], *(f"{op} {step}" for op, step in zip(ops, steps[1:], strict=True))]


def format_expression(expr: Expr, ascii: bool = False) -> str:
    """The canonical one-line text of a composition expression."""
    return _format(expr, _ASCII if ascii else _UNICODE, ascii)


# ---- policies ---------------------------------------------------------------------


def _head(stmt: Statement) -> str:
    """A statement's text up to its body (``main = ``), or all of it when it has none."""
    if isinstance(stmt, RobotDecl):
        return f"robot {format_value(stmt.target)}"
    if isinstance(stmt, WorldDecl):
        return f"world {format_value(stmt.target)}"
    if isinstance(stmt, OptionDecl):
        return f"option {stmt.key.text} = {format_value(stmt.value)}"
    if isinstance(stmt, Definition):
        params = f"({', '.join(p.text for p in stmt.params)})" if stmt.params else ""
        return f"{stmt.name.text}{params} = "
    return "main = "


def _comment(c: Comment) -> str:
    return f"#{c.text}"


class _Placed(NamedTuple):
    """Comments inside one statement, sorted by where they go."""

    before: list[Comment]  # own lines, before the statement
    leading: dict[int, list[Comment]]  # own lines, before sequence step i (i ≥ 1)
    trailing: dict[int, list[Comment]]  # at the end of the line of step i
    after: list[Comment]  # own lines, after the statement


def _place(comments: list[Comment], steps: tuple[Expr, ...]) -> _Placed:
    """Where each comment inside a statement goes when its sequence prints a step per line."""
    placed = _Placed([], {}, {}, [])
    for c in comments:
        line = c.span.line
        if c.own_line:
            # before the first step that starts below it
            nxt = next((i for i, s in enumerate(steps) if s.span.line > line), None)
            if nxt is None:
                placed.after.append(c)
            elif nxt == 0:
                placed.before.append(c)
            else:
                placed.leading.setdefault(nxt, []).append(c)
        else:
            # at the end of the last step that starts on or above its line
            at = max((i for i, s in enumerate(steps) if s.span.line <= line), default=0)
            placed.trailing.setdefault(at, []).append(c)
    return placed


def _body(stmt: Statement) -> Expr | None:
    return stmt.body if isinstance(stmt, Definition | MainDecl) else None


def _statement_lines(
    stmt: Statement, comments: list[Comment], sp: _Spelling, ascii: bool
) -> list[str]:
    head = _head(stmt)
    body = _body(stmt)
    lines: list[str] = []
    if isinstance(body, Sequence):
        flat = head + _format(body, sp, ascii)
        placed = _place(comments, body.steps)
        interior = bool(placed.leading) or any(i < len(body.steps) - 1 for i in placed.trailing)
        if len(flat) > LINE_WIDTH or interior:
            lines.extend(_comment(c) for c in placed.before)
            steps = _sequence_lines(body, sp, ascii, broken=True)
            last = len(steps) - 1
            for i, step in enumerate(steps):
                lines.extend(INDENT + _comment(c) for c in placed.leading.get(i, []))
                text = head + step if i == 0 else INDENT + step
                trailing = placed.trailing.get(i, [])
                if trailing:
                    text += "  " + _comment(trailing[0])
                lines.append(text)
                pad = "" if i == last else INDENT
                lines.extend(pad + _comment(c) for c in trailing[1:])
            lines.extend(_comment(c) for c in placed.after)
            return lines
    text = head + (_format(body, sp, ascii) if body is not None else "")
    own = [c for c in comments if c.own_line]
    trailing = [c for c in comments if not c.own_line]
    lines.extend(_comment(c) for c in own)
    if trailing:
        text += "  " + _comment(trailing[0])
    lines.append(text)
    lines.extend(_comment(c) for c in trailing[1:])
    return lines


def _assign(policy: Policy) -> tuple[list[tuple[int, Any]], dict[int, list[Comment]]]:
    """Top-level items in order, as ``(statement index or -1 for a free comment, item)``,
    and the comments inside each statement (those on its lines)."""
    statements = policy.statements
    inside: dict[int, list[Comment]] = {}
    free: list[Comment] = []
    for c in policy.comments:
        line = c.span.line
        owner = next(
            (i for i, s in enumerate(statements) if s.span.line <= line <= s.span.end_line), None
        )
        if owner is None:
            free.append(c)
        else:
            inside.setdefault(owner, []).append(c)
    free.sort(key=lambda c: (c.span.line, c.span.column))
    merged: list[tuple[int, Any]] = []
    k = 0
    for index, stmt in enumerate(statements):
        while k < len(free) and free[k].span.line < stmt.span.line:
            merged.append((-1, free[k]))
            k += 1
        merged.append((index, stmt))
    merged.extend((-1, c) for c in free[k:])
    return merged, inside


def format_policy(policy: Policy, ascii: bool = False) -> str:
    """The canonical text of a whole policy file, ending with a newline (empty for no content)."""
    sp = _ASCII if ascii else _UNICODE
    items, inside = _assign(policy)
    out: list[str] = []
    previous_end: int | None = None
    for index, item in items:
        own = inside.get(index, []) if index >= 0 else []
        if previous_end is not None and item.span.line > previous_end + 1:
            out.append("")
        if isinstance(item, Comment):
            out.append(_comment(item))
        else:
            out.extend(_statement_lines(item, own, sp, ascii))
        previous_end = item.span.end_line
    return "".join(f"{line}\n" for line in out)
