"""The run-time monitor of ``◁``: did a subordinate make any of its dominants worse?

For every ``sub ◁ dom`` node of the active step, every tick, the monitor
compares each dominant's figure after the command that was sent with its figure
after the same command *without* the subordinate's contribution, from the same
state and with the dominants' exact evaluations (``potential_at`` /
``residual_at`` at ``q + u·dt``), not a first-order test:

    excess = f_d(q + dt·u) − f_d(q + dt·(u − s·Σ_{i∈sub} u_i))

where ``u`` is the scaled command, ``s`` the scheduler's saturation scale and
``u_i`` the subordinates' allowed steps. ``f_d`` is the dominant's task residual
(``residual_at``, [m] or [rad]) while it is in its holding regime, its potential
otherwise. The subordinate has violated the dominant when ``excess`` exceeds the
tolerance of that figure (:class:`~cbdsl.composition.tree.SubjectToTolerance`,
the bound every mode's restriction also keeps). docs/semantics.md defines
what the monitor can and cannot see.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cbdsl.composition.tree import (
    Concurrent,
    Leaf,
    MemberResult,
    Node,
    SubjectTo,
    SubjectToTolerance,
    excess,
    flat,
)

__all__ = ["SubjectToNode", "Violation", "check_subject_to", "subject_to_nodes"]


@dataclass(frozen=True, slots=True)
class SubjectToNode:
    """One ``◁`` node: its label and the member indices of its two sides (tick order)."""

    label: str
    dominants: tuple[int, ...]
    subordinates: tuple[int, ...]


@dataclass(frozen=True, slots=True)
class Violation:
    """A subordinate's contribution made ``dominant``'s figure worse by ``excess``."""

    node: str
    dominant: str
    subordinate: str
    measure: str  # "residual" or "potential"
    excess: float  # [m]/[rad] for a residual, relative for a potential
    tolerance: float
    #: the figure after the command, and after it without the subordinates' contribution
    value: float
    without: float
    #: ``‖dt·s·Σ u_sub‖``, the length of the subordinates' contribution this tick [m, rad]
    length: float


def _label(node: Node) -> str:
    if isinstance(node, Leaf):
        return node.controller.label
    if isinstance(node, SubjectTo):
        return f"{_label(node.subordinate)} ◁ {_label(node.dominant)}"
    return "(" + " ; ".join(_label(m) for m in node.members) + ")"


def _walk(node: Node, start: int, out: list[SubjectToNode]) -> int:
    """Collect the ◁ nodes under ``node`` whose first member is ``start``; return the next index.

    Members are numbered as :func:`cbdsl.composition.tree.evaluate_tree` appends them:
    a ◁ node's dominant side first, then its subordinate side; ``;`` in order.
    """
    if isinstance(node, Leaf):
        return start + 1
    if isinstance(node, SubjectTo):
        mid = _walk(node.dominant, start, out)
        end = _walk(node.subordinate, mid, out)
        out.append(SubjectToNode(_label(node), tuple(range(start, mid)), tuple(range(mid, end))))
        return end
    assert isinstance(node, Concurrent)
    for m in node.members:
        start = _walk(m, start, out)
    return start


_NODES: dict[int, tuple[Node, tuple[SubjectToNode, ...]]] = {}


def subject_to_nodes(tree: Node) -> tuple[SubjectToNode, ...]:
    """The ◁ nodes of a step's tree, innermost first, with their members' indices."""
    hit = _NODES.get(id(tree))
    if hit is not None and hit[0] is tree:
        return hit[1]
    out: list[SubjectToNode] = []
    _walk(flat(tree), 0, out)
    if len(_NODES) > 256:
        _NODES.clear()
    _NODES[id(tree)] = (tree, tuple(out))
    return _NODES[id(tree)][1]


def check_subject_to(
    tree: Node,
    members: tuple[MemberResult, ...],
    q: np.ndarray,
    command: np.ndarray,
    scale: float,
    dt: float,
    tolerance: SubjectToTolerance | None = None,
) -> list[Violation]:
    """Every violation of ``◁`` in one tick (module docstring); ``command`` is the scaled one."""
    tol = tolerance or SubjectToTolerance()
    q = np.asarray(q, dtype=float)
    u = np.asarray(command, dtype=float)
    found: list[Violation] = []
    for node in subject_to_nodes(tree):
        sub = sum((members[i].step for i in node.subordinates), np.zeros_like(u))
        if not np.any(sub):
            continue
        length = float(np.linalg.norm(dt * scale * sub))
        q_with = q + dt * u
        q_without = q + dt * (u - scale * sub)
        names = " ; ".join(members[i].controller.label for i in node.subordinates)
        for i in node.dominants:
            d = members[i]
            measure, worse, bound, with_, without = excess(
                d.controller, d.evaluation, q_with, q_without, tol
            )
            if worse > bound:
                found.append(
                    Violation(
                        node.label,
                        d.controller.label,
                        names,
                        measure,
                        worse,
                        bound,
                        with_,
                        without,
                        length,
                    )
                )
    return found
