"""Inlining definitions: a composition with every call replaced by its definition's body.

``move(to) = H^<Base>φ(to) ◁ H^<Manip>φ`` and ``main = move(A) → move(B)``
expand to ``H^<Base>φ(A) ◁ H^<Manip>φ → H^<Base>φ(B) ◁ H^<Manip>φ``. Parameters
are values (target names, numbers, strings): each use of a parameter name as an
argument inside the body is replaced by the value the call passed. Scoping is
lexical: a body sees only its own parameters.

Expanded nodes keep the spans of the definition they came from, and the
arguments keep the spans of the call, so a later error about a target can
point at the call that named it. The policy must pass the reference and
recursion checks first; expanding checks them and raises
:class:`~cbdsl.errors.CheckError` otherwise, and also when the result would be
unreasonably large (definitions that use each other twice over double in size
at every level).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from cbdsl.errors import CheckError
from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Concurrent,
    Controller,
    Definition,
    Expr,
    Keyword,
    Name,
    Policy,
    SubjectTo,
)
from cbdsl.syntax.ast import Sequence as SequenceNode
from cbdsl.syntax.checker import (
    check_recursion,
    check_references,
    errors_only,
    raise_for_errors,
    reference_diagnostics,
)

__all__ = ["MAX_EXPANDED_DEPTH", "MAX_EXPANDED_NODES", "expand", "expand_expression"]

#: The most nodes an expansion may produce.
MAX_EXPANDED_NODES = 100_000
#: The deepest an expanded tree may be (operators and calls nested).
MAX_EXPANDED_DEPTH = 200


class _Expander:
    def __init__(self, definitions: dict[str, Definition], file: str | None) -> None:
        self.definitions = definitions
        self.file = file
        self.nodes = 0

    def _too_big(self, call: Any, what: str) -> CheckError:
        return CheckError(
            f"expanding the definitions gives {what}",
            span=call.span,
            file=self.file,
            hint="definitions that use each other several times grow exponentially",
        )

    def value(self, value: Any, env: dict[str, Any]) -> Any:
        if isinstance(value, Name) and value.text in env:
            return env[value.text]
        return value

    def keywords(self, kwargs: tuple[Keyword, ...], env: dict[str, Any]) -> tuple[Keyword, ...]:
        return tuple(k.model_copy(update={"value": self.value(k.value, env)}) for k in kwargs)

    def expr(self, expr: Expr, env: dict[str, Any], depth: int) -> Expr:
        self.nodes += 1
        if self.nodes > MAX_EXPANDED_NODES:
            raise self._too_big(expr, f"more than {MAX_EXPANDED_NODES} nodes")
        if depth > MAX_EXPANDED_DEPTH:
            raise self._too_big(expr, f"a tree more than {MAX_EXPANDED_DEPTH} levels deep")
        if isinstance(expr, Controller):
            if not env:
                return expr
            return expr.model_copy(
                update={
                    "args": tuple(self.value(a, env) for a in expr.args),
                    "kwargs": self.keywords(expr.kwargs, env),
                }
            )
        if isinstance(expr, Call):
            definition = self.definitions[expr.name.text]
            names = [p.text for p in definition.params]
            bound = dict(zip(names, (self.value(a, env) for a in expr.args), strict=False))
            for k in expr.kwargs:
                bound[k.name.text] = self.value(k.value, env)
            return self.expr(definition.body, bound, depth + 1)
        if isinstance(expr, SubjectTo):
            return expr.model_copy(
                update={
                    "subordinate": self.expr(expr.subordinate, env, depth + 1),
                    "dominant": self.expr(expr.dominant, env, depth + 1),
                }
            )
        if isinstance(expr, Concurrent):
            members = tuple(self.expr(m, env, depth + 1) for m in expr.members)
            return expr.model_copy(update={"members": members})
        if isinstance(expr, AnnotatedStep):
            inner = self.expr(expr.step, env, depth + 1)
            if isinstance(inner, AnnotatedStep):
                # a call with settings, to a definition whose body has its own: the call's win
                keys = {s.key.text for s in expr.settings}
                kept = tuple(s for s in inner.settings if s.key.text not in keys)
                return expr.model_copy(
                    update={"step": inner.step, "settings": kept + expr.settings}
                )
            return expr.model_copy(update={"step": inner})
        assert isinstance(expr, SequenceNode)
        steps = tuple(self.expr(s, env, depth + 1) for s in expr.steps)
        return expr.model_copy(update={"steps": steps})


def _first(definitions: Sequence[Definition]) -> dict[str, Definition]:
    out: dict[str, Definition] = {}
    for d in definitions:
        out.setdefault(d.name.text, d)
    return out


def expand(policy: Policy) -> Expr:
    """The policy's ``main`` with every call inlined.

    Raises :class:`~cbdsl.errors.CheckError` when the policy has no single main,
    names undefined definitions, calls them with the wrong arguments or is
    recursive.
    """
    if len(policy.mains) != 1:
        count = "no main" if not policy.mains else f"{len(policy.mains)} mains"
        raise CheckError(f"cannot expand a policy with {count}", file=policy.file)
    raise_for_errors([*check_references(policy), *check_recursion(policy)])
    assert policy.main is not None
    return _Expander(_first(policy.definitions), policy.file).expr(policy.main.body, {}, 0)


def expand_expression(
    expr: Expr, definitions: Sequence[Definition] = (), file: str | None = None
) -> Expr:
    """``expr`` with every call inlined, using ``definitions`` (checked for recursion first)."""
    defs = _first(definitions)
    probe = Policy(statements=tuple(defs.values()), file=file, span=expr.span)
    problems = errors_only(
        [*reference_diagnostics([(None, expr)], defs, file), *check_recursion(probe)]
    )
    if problems:
        raise CheckError.from_diagnostics(problems)
    return _Expander(defs, file).expr(expr, {}, 0)
