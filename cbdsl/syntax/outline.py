"""A policy's tree as indented text, one node a line with its position: ``cbdsl parse``'s view.

``--json`` gives the whole typed tree; this is the version a person reads::

    policy policies/experiment1.cb
      robot pioneer2_edubot                                  1:1
      main                                                   4:1
        subject_to ◁                                         4:8
          controller M^<Base,Manip>φ                         4:8
          subject_to ◁                                       4:28
            controller H^<Base>φ(B, hold=ee)                 4:28
            controller H^<Manip>φ(line)                      4:51
"""

from __future__ import annotations

from cbdsl.source import Span
from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Concurrent,
    Controller,
    Definition,
    Expr,
    MainDecl,
    Policy,
    Sequence,
    Statement,
    SubjectTo,
)
from cbdsl.syntax.formatter import format_expression, format_policy, format_settings

__all__ = ["outline_expression", "outline_policy"]

#: The column positions are printed at (labels longer than this push them right).
_POSITION_COLUMN = 56


def _line(depth: int, label: str, span: Span) -> str:
    text = "  " * depth + label
    return f"{text:<{_POSITION_COLUMN}} {span.line}:{span.column}"


def _expr_lines(expr: Expr, depth: int, ascii: bool, out: list[str]) -> None:
    if isinstance(expr, Controller | Call):
        kind = "controller" if isinstance(expr, Controller) else "call"
        out.append(_line(depth, f"{kind} {format_expression(expr, ascii)}", expr.span))
        return
    if isinstance(expr, SubjectTo):
        out.append(_line(depth, "subject_to " + ("<|" if ascii else "◁"), expr.span))
        children = [expr.subordinate, expr.dominant]
    elif isinstance(expr, Concurrent):
        out.append(_line(depth, "concurrent ;", expr.span))
        children = list(expr.members)
    elif isinstance(expr, AnnotatedStep):
        out.append(_line(depth, f"step @ {format_settings(expr.settings)}", expr.span))
        children = [expr.step]
    else:
        assert isinstance(expr, Sequence)
        ops = " ".join(link.op.ascii if ascii else link.op.symbol for link in expr.links)
        out.append(_line(depth, f"sequence {ops}", expr.span))
        children = list(expr.steps)
    for child in children:
        _expr_lines(child, depth + 1, ascii, out)


def _statement_lines(stmt: Statement, ascii: bool, out: list[str]) -> None:
    if isinstance(stmt, Definition):
        params = f"({', '.join(p.text for p in stmt.params)})" if stmt.params else ""
        out.append(_line(1, f"definition {stmt.name.text}{params}", stmt.span))
        _expr_lines(stmt.body, 2, ascii, out)
    elif isinstance(stmt, MainDecl):
        out.append(_line(1, "main", stmt.span))
        _expr_lines(stmt.body, 2, ascii, out)
    else:
        one = Policy(statements=(stmt,), span=stmt.span)
        out.append(_line(1, format_policy(one, ascii=ascii).strip(), stmt.span))


def outline_policy(policy: Policy, ascii: bool = False) -> str:
    """The outline of a whole policy (comments left out)."""
    out = [f"policy {policy.file}" if policy.file else "policy"]
    for stmt in policy.statements:
        _statement_lines(stmt, ascii, out)
    return "\n".join(out)


def outline_expression(expr: Expr, ascii: bool = False) -> str:
    """The outline of one composition expression."""
    out: list[str] = []
    _expr_lines(expr, 0, ascii, out)
    return "\n".join(out)
