"""Static checks of a parsed policy: everything wrong with it that needs no robot or world.

:func:`check_policy` runs a sequence of *passes* and returns every diagnostic
they find, sorted by position, so ``cbdsl check`` can report all problems at
once. A pass is any function ``(Policy) -> Iterable[Diagnostic]``; the default
ones (:data:`DEFAULT_PASSES`) check

* the header: exactly one ``robot``, one ``world`` and one ``main``, no option
  set twice (:func:`check_header`);
* definitions: no name defined twice, no parameter listed twice; unused
  definitions and parameters are warnings (:func:`check_definitions`);
* names used as compositions: each names a definition (not a parameter, not a
  controller type), called with the right arguments (:func:`check_references`);
* recursion, direct or mutual: definitions are expanded in place, so a cycle
  would never end (:func:`check_recursion`);
* controller atoms: a known type (:mod:`cbdsl.syntax.registry`), the number of
  resources that type binds, no resource or keyword twice, known σ/τ symbols
  (:func:`check_controllers`);
* step settings ``@ {…}``: known keys, valid values and units, each once,
  ``retries`` only after ⇌, and only on a sequence step (:func:`check_steps`).

The binding stage adds its own passes (resources against the robot, targets
against the world) with ``check_policy(policy, passes=(*DEFAULT_PASSES, …))``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from cbdsl.errors import CbdslError, CheckError, Diagnostic, Severity, words
from cbdsl.source import Span
from cbdsl.syntax.ast import (
    AnnotatedStep,
    Call,
    Concurrent,
    Controller,
    Definition,
    Expr,
    Keyword,
    MainDecl,
    Name,
    Number,
    Policy,
    StepSetting,
    SubjectTo,
    iter_expressions,
)
from cbdsl.syntax.ast import Sequence as SequenceNode
from cbdsl.syntax.registry import (
    controller_type,
    controller_type_names,
    symbol,
    symbol_names,
    symbol_spelling,
)

__all__ = [
    "CheckPass",
    "DEFAULT_PASSES",
    "STEP_SETTINGS",
    "TIME_UNITS",
    "check_controllers",
    "check_definitions",
    "check_expression",
    "check_header",
    "check_policy",
    "check_recursion",
    "check_references",
    "check_steps",
    "errors_only",
    "raise_for_errors",
    "reference_diagnostics",
    "step_settings",
]

CheckPass = Callable[[Policy], Iterable[Diagnostic]]


def _error(
    message: str,
    span: Span | None,
    file: str | None,
    *,
    choices: Sequence[str] = (),
    hint: str | None = None,
) -> Diagnostic:
    return Diagnostic(message=message, span=span, file=file, choices=tuple(choices), hint=hint)


def _warning(
    message: str, span: Span | None, file: str | None, hint: str | None = None
) -> Diagnostic:
    return Diagnostic(severity=Severity.WARNING, message=message, span=span, file=file, hint=hint)


def _where(span: Span) -> str:
    return f"{span.line}:{span.column}"


def _did_you_mean(name: str, choices: Iterable[str]) -> str | None:
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f"did you mean {close[0]!r}?" if close else None


# ---- header --------------------------------------------------------------------------


def check_header(policy: Policy) -> Iterator[Diagnostic]:
    """Exactly one robot, world and main; each option set once."""
    file = policy.file
    singles = (
        ("robot", policy.robots, 'robot NAME (a robot in robots/) or robot "path/to/robot.toml"'),
        ("world", policy.worlds, 'world NAME (policies/worlds/NAME.toml) or world "path.toml"'),
        ("main", policy.mains, "main = <composition>"),
    )
    # a missing declaration is reported at the policy's first statement (where a header
    # goes), or its first comment; an empty policy has nothing to point at
    first = next((x.span for x in (*policy.statements, *policy.comments)), None)
    top = Span.point(first.line, first.column, first.file) if first is not None else None
    for what, found, example in singles:
        if not found:
            noun = "a main composition" if what == "main" else f"a {what}"
            yield _error(
                f"the policy names no {what}: it needs {noun}",
                top,
                file,
                hint=f"add a line: {example}",
            )
        for extra in found[1:]:
            yield _error(
                f"a second {what} declaration; the first is at {_where(found[0].span)}",
                extra.span,
                file,
            )
    seen: dict[str, Span] = {}
    for option in policy.options:
        key = option.key.text
        if key in seen:
            yield _error(
                f"option {key!r} is set twice; first at {_where(seen[key])}", option.key.span, file
            )
        else:
            seen[key] = option.key.span


# ---- definitions ---------------------------------------------------------------------


def _values(expr: Expr) -> Iterator[Any]:
    """Every argument value (positional or keyword) of the atoms and calls in ``expr``."""
    for node in iter_expressions(expr):
        if isinstance(node, Controller | Call):
            yield from node.args
            for k in node.kwargs:
                yield k.value


def _calls(expr: Expr) -> Iterator[Call]:
    for node in iter_expressions(expr):
        if isinstance(node, Call):
            yield node


def _first_definitions(policy: Policy) -> dict[str, Definition]:
    out: dict[str, Definition] = {}
    for d in policy.definitions:
        out.setdefault(d.name.text, d)
    return out


def _reachable_from_main(policy: Policy, defs: dict[str, Definition]) -> set[str]:
    seen: set[str] = set()
    stack = [c.name.text for m in policy.mains for c in _calls(m.body)]
    while stack:
        name = stack.pop()
        if name in seen or name not in defs:
            continue
        seen.add(name)
        stack.extend(c.name.text for c in _calls(defs[name].body))
    return seen


def check_definitions(policy: Policy) -> Iterator[Diagnostic]:
    """No definition or parameter twice; warnings for unused definitions and parameters."""
    file = policy.file
    defs = _first_definitions(policy)
    for d in policy.definitions:
        first = defs[d.name.text]
        if first is not d:
            yield _error(
                f"{d.name.text!r} is defined twice; first at {_where(first.name.span)}",
                d.name.span,
                file,
            )
        params: dict[str, Name] = {}
        for p in d.params:
            if p.text in params:
                yield _error(f"parameter {p.text!r} is listed twice", p.span, file)
            params.setdefault(p.text, p)
        used = {v.text for v in _values(d.body) if isinstance(v, Name)}
        used |= {c.name.text for c in _calls(d.body)}
        for name, p in params.items():
            if name not in used:
                yield _warning(f"parameter {name!r} of {d.name.text!r} is never used", p.span, file)
    if policy.mains:
        reachable = _reachable_from_main(policy, defs)
        for name, d in defs.items():
            if name not in reachable:
                yield _warning(f"definition {name!r} is never used by main", d.name.span, file)


# ---- references ----------------------------------------------------------------------


def _scopes(policy: Policy) -> Iterator[tuple[Definition | None, Expr]]:
    """``(definition or None for main, body)`` for every body in the policy."""
    for stmt in policy.statements:
        if isinstance(stmt, Definition):
            yield stmt, stmt.body
        elif isinstance(stmt, MainDecl):
            yield None, stmt.body


def _plural(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _check_call(call: Call, d: Definition, file: str | None) -> Iterator[Diagnostic]:
    if not call.kwargs and len(call.args) == len(d.params):
        return  # every parameter bound once, by position: the common case
    params = [p.text for p in d.params]
    name = call.name.text
    takes = f"{name!r} takes {_plural(len(params), 'argument')}" + (
        f" ({', '.join(params)})" if params else ""
    )
    if len(call.args) > len(params):
        yield _error(f"{takes}, not {len(call.args) + len(call.kwargs)}", call.span, file)
        return
    bound = set(params[: len(call.args)])
    for kw in call.kwargs:
        key = kw.name.text
        if key not in params:
            yield _error(f"{name!r} has no parameter {key!r}", kw.name.span, file, choices=params)
        elif key in bound:
            yield _error(f"argument {key!r} of {name!r} is given twice", kw.name.span, file)
        bound.add(key)
    missing = [p for p in params if p not in bound]
    if missing:
        yield _error(
            f"{name!r} is missing {'argument' if len(missing) == 1 else 'arguments'} "
            f"{words((repr(m) for m in missing), 'and')}; {takes}",
            call.span,
            file,
        )


def reference_diagnostics(
    scopes: Iterable[tuple[Definition | None, Expr]],
    defs: dict[str, Definition],
    file: str | None,
) -> Iterator[Diagnostic]:
    """Problems with the calls in each ``(owning definition or None, body)`` scope.

    A call must name one of ``defs`` (not a parameter of its owner, not a
    controller type) and bind each of its parameters once.
    """
    for owner, body in scopes:
        params = {p.text for p in owner.params} if owner is not None else set()
        for call in _calls(body):
            name = call.name.text
            if name in params:
                yield _error(
                    f"{name!r} is a parameter of {owner.name.text!r} (a value such as a target "  # type: ignore[union-attr]
                    "name), not a composition",
                    call.name.span,
                    file,
                )
            elif name in defs:
                yield from _check_call(call, defs[name], file)
            elif _is_type(name):
                yield _error(
                    f"{name!r} is a controller type; a controller is written {name}^<Resource>φ",
                    call.name.span,
                    file,
                )
            else:
                yield _error(
                    f"undefined name {name!r}",
                    call.name.span,
                    file,
                    choices=sorted(defs),
                    hint=_did_you_mean(name, defs),
                )


def _is_type(name: str) -> bool:
    """Whether ``name`` names a controller type (one that fails to load counts)."""
    try:
        return controller_type(name) is not None
    except CbdslError:
        return True


def check_references(policy: Policy) -> Iterator[Diagnostic]:
    """Every name used as a composition is a definition, called with its parameters."""
    return reference_diagnostics(_scopes(policy), _first_definitions(policy), policy.file)


# ---- recursion -----------------------------------------------------------------------


def _strongly_connected(graph: dict[str, list[str]]) -> list[list[str]]:
    """Tarjan's components, iteratively (no recursion limit whatever the input)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work: list[tuple[str, int]] = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            succ = graph[node]
            if i < len(succ):
                work.append((node, i + 1))
                nxt = succ[i]
                if nxt not in index:
                    work.append((nxt, 0))
                elif nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
                continue
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                out.append(component)
    return out


def _cycle(start: str, members: set[str], graph: dict[str, list[str]]) -> list[str]:
    """A shortest path start → … → start inside one component (breadth first)."""
    previous: dict[str, str] = {}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for nxt in graph[node]:
                if nxt not in members:
                    continue
                if nxt == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if nxt not in previous:
                    previous[nxt] = node
                    following.append(nxt)
        frontier = following
    return [start, start]


def check_recursion(policy: Policy) -> Iterator[Diagnostic]:
    """No definition uses itself, directly or through others."""
    defs = _first_definitions(policy)
    graph = {
        name: list(dict.fromkeys(c.name.text for c in _calls(d.body) if c.name.text in defs))
        for name, d in defs.items()
    }
    order = {name: i for i, name in enumerate(defs)}
    for component in _strongly_connected(graph):
        first = min(component, key=order.__getitem__)
        if len(component) == 1 and first not in graph[first]:
            continue
        path = _cycle(first, set(component), graph)
        message = (
            f"definition {first!r} uses itself"
            if len(path) == 2
            else "recursive definitions: " + " → ".join(repr(p) for p in path)
        )
        yield _error(
            message,
            defs[first].name.span,
            policy.file,
            hint="definitions are expanded in place, so a cycle never ends; "
            "to try a step again use ⇌ (retry)",
        )


# ---- controllers ---------------------------------------------------------------------


def _duplicates(names: Iterable[tuple[str, Span]]) -> Iterator[tuple[str, Span]]:
    seen: set[str] = set()
    for text, span in names:
        if text in seen:
            yield text, span
        seen.add(text)


def _controller_diagnostics(exprs: Iterable[Expr], file: str | None) -> Iterator[Diagnostic]:
    known = symbol_names()
    ascii_known = [symbol_spelling(n, None, ascii=True) for n in known]
    for expr in exprs:
        for node in iter_expressions(expr):
            if not isinstance(node, Controller):
                continue
            n = len(node.resources)
            try:
                kind = controller_type(node.type.text)
            except CbdslError as exc:  # an installed type that cannot be loaded
                for d in exc.diagnostics:
                    yield _error(d.message, node.type.span, file, hint=d.hint)
                continue
            if kind is None:
                yield _error(
                    f"unknown controller type {node.type.text!r}",
                    node.type.span,
                    file,
                    choices=controller_type_names(),
                    hint=_did_you_mean(node.type.text, controller_type_names()),
                )
            else:
                too_many = kind.max_resources is not None and n > kind.max_resources
                if n < kind.min_resources or too_many:
                    yield _error(
                        f"{kind.name} binds {kind.resource_count()}, not {n}",
                        node.resources[0].span.cover(node.resources[-1].span),
                        file,
                    )
            if n > 1 and len({r.text for r in node.resources}) < n:
                for text, span in _duplicates((r.text, r.span) for r in node.resources):
                    yield _error(f"resource {text!r} is listed twice", span, file)
            if len(node.kwargs) > 1:
                yield from _keyword_diagnostics(node.kwargs, file)
            if node.signature is not None:
                for side, symbols in (("σ", node.signature.sigma), ("τ", node.signature.tau)):
                    for sym in symbols:
                        if symbol(sym.name) is None:
                            yield _error(
                                f"unknown σ/τ symbol {sym.name!r}",
                                sym.span,
                                file,
                                choices=known,
                                hint=f"in ASCII: {', '.join(ascii_known)}; a subscript is "
                                "written after '_', as in θ_i",
                            )
                    spelt = ((symbol_spelling(s.name, s.index), s.span) for s in symbols)
                    for text, span in _duplicates(spelt):
                        yield _error(f"symbol {text!r} appears twice in {side}", span, file)


def _keyword_diagnostics(kwargs: Iterable[Keyword], file: str | None) -> Iterator[Diagnostic]:
    for text, span in _duplicates((k.name.text, k.name.span) for k in kwargs):
        yield _error(f"keyword argument {text!r} is given twice", span, file)


def check_controllers(policy: Policy) -> Iterator[Diagnostic]:
    """Known controller types with the right number of resources, known σ/τ symbols."""
    yield from _controller_diagnostics((body for _owner, body in _scopes(policy)), policy.file)


# ---- step settings -------------------------------------------------------------------

#: The settings a sequence step may carry in ``@ {…}``, and what each takes.
STEP_SETTINGS = {
    "timeout": "a positive duration: seconds, or a number with a unit (s, ms, min)",
    "retries": "a whole number ≥ 0: how often ⇌ may go back before this step",
}
#: The units a ``timeout`` may be written in, and their length [s].
TIME_UNITS = {"s": 1.0, "ms": 0.001, "min": 60.0}


def _setting_diagnostics(setting: StepSetting, file: str | None) -> Iterator[Diagnostic]:
    key, value, unit = setting.key.text, setting.value, setting.unit
    if key not in STEP_SETTINGS:
        yield _error(
            f"unknown step setting {key!r}",
            setting.key.span,
            file,
            choices=sorted(STEP_SETTINGS),
            hint=_did_you_mean(key, STEP_SETTINGS),
        )
        return
    if key == "timeout":
        if not isinstance(value, Number) or not value.value > 0:
            yield _error(f"timeout takes {STEP_SETTINGS['timeout']}", value.span, file)
        elif unit is not None and unit.text not in TIME_UNITS:
            yield _error(
                f"unknown unit {unit.text!r} for timeout",
                unit.span,
                file,
                choices=tuple(TIME_UNITS),
                hint=_did_you_mean(unit.text, TIME_UNITS),
            )
        elif math.isinf(float(value.value) * TIME_UNITS[unit.text if unit else "s"]):
            yield _error("this timeout is too long: it overflows in seconds", value.span, file)
    elif not isinstance(value, Number) or not isinstance(value.value, int) or value.value < 0:
        yield _error(f"retries takes {STEP_SETTINGS['retries']}", value.span, file)
    elif unit is not None:
        yield _error("retries is a count and takes no unit", unit.span, file)


def _annotation_diagnostics(
    node: AnnotatedStep, file: str | None, after_retry: bool | None
) -> Iterator[Diagnostic]:
    """One annotated step's settings; ``after_retry``: whether ⇌ leads into it (None: unknown)."""
    seen: set[str] = set()
    for setting in node.settings:
        yield from _setting_diagnostics(setting, file)
        key = setting.key.text
        if key in seen:
            yield _error(f"step setting {key!r} is given twice", setting.key.span, file)
        seen.add(key)
        if key == "retries" and after_retry is False:
            yield _error(
                "retries bounds how often ⇌ goes back before a step, and this step is not "
                "reached by ⇌",
                setting.key.span,
                file,
                hint="write the step after '⇌' (ASCII '<->'), or drop its retries",
            )


def _misplaced(node: AnnotatedStep, inside: str, file: str | None) -> Diagnostic:
    return _error(
        f"step settings '@ {{…}}' belong to a step of a sequence (→, ⇌), not {inside}",
        node.op_span,
        file,
        hint="put the settings after the whole step: step @ {timeout = 10 s}",
    )


def _step_diagnostics(
    body: Expr, defs: dict[str, Definition], file: str | None, after: bool | None
) -> list[Diagnostic]:
    """Settings diagnostics in one body; ``after``: whether ⇌ leads into it (None: unknown).

    Walks with a stack of ``(expr, place, after)``: ``place`` is None where a
    sequence step may stand, else what the expression stands inside.
    """
    found: list[Diagnostic] = []
    stack: list[tuple[Any, str | None, bool | None]] = [(body, None, after)]
    while stack:
        expr, place, after = stack.pop()
        if isinstance(expr, Controller):
            continue
        if isinstance(expr, AnnotatedStep):
            if place is not None:
                found.append(_misplaced(expr, place, file))
            found.extend(_annotation_diagnostics(expr, file, after))
            if not isinstance(expr.step, Call):  # a call's settings merge with its definition's
                stack.append((expr.step, "a step that already has settings", None))
        elif isinstance(expr, SequenceNode):
            links = expr.links
            for i, step in enumerate(expr.steps):
                stack.append((step, place, i > 0 and links[i - 1].op.value == "retry"))
        elif isinstance(expr, Call):
            d = defs.get(expr.name.text)
            if d is None or not isinstance(d.body, AnnotatedStep):
                continue
            if place is not None:
                found.append(
                    _error(
                        f"{expr.name.text!r} is a step with settings ('@ {{…}}' in its "
                        f"definition) and cannot stand {place}",
                        expr.span,
                        file,
                    )
                )
            elif after is False and d.body.setting("retries") is not None:
                found.append(
                    _error(
                        f"{expr.name.text!r} has its own retries, and this step is not "
                        "reached by ⇌",
                        expr.span,
                        file,
                        hint="write the step after '⇌' (ASCII '<->')",
                    )
                )
        elif isinstance(expr, SubjectTo):
            stack.append((expr.dominant, "inside ◁", None))
            stack.append((expr.subordinate, "inside ◁", None))
        elif isinstance(expr, Concurrent):
            stack.extend((m, "inside ;", None) for m in reversed(expr.members))
    return found


def check_steps(policy: Policy) -> Iterator[Diagnostic]:
    """Step settings ``@ {…}``: known keys with valid values and units, only on sequence steps."""
    defs = _first_definitions(policy)
    for owner, body in _scopes(policy):
        # a definition's body may be a step where it is used; main's only step has no ⇌
        yield from _step_diagnostics(body, defs, policy.file, None if owner else False)


def step_settings(node: AnnotatedStep) -> dict[str, float | int]:
    """The checked settings of a step: ``timeout`` [s] and ``retries``, as given."""
    out: dict[str, float | int] = {}
    for setting in node.settings:
        value = setting.value
        assert isinstance(value, Number)  # check_steps passed
        if setting.key.text == "timeout":
            unit = setting.unit.text if setting.unit is not None else "s"
            out["timeout"] = float(value.value) * TIME_UNITS[unit]
        else:
            out["retries"] = int(value.value)
    return out


#: The passes :func:`check_policy` runs unless told otherwise, in order.
DEFAULT_PASSES: tuple[CheckPass, ...] = (
    check_header,
    check_definitions,
    check_references,
    check_recursion,
    check_controllers,
    check_steps,
)


def _order(d: Diagnostic) -> tuple[int, int, int]:
    if d.span is None:
        return (0, 0, 0)
    return (1, d.span.line, d.span.column)


def check_policy(policy: Policy, passes: Sequence[CheckPass] = DEFAULT_PASSES) -> list[Diagnostic]:
    """Every diagnostic the passes find (errors and warnings), sorted by position."""
    found: list[Diagnostic] = []
    for run in passes:
        found.extend(run(policy))
    return sorted(found, key=_order)


def check_expression(
    expr: Expr, definitions: Sequence[Definition] = (), file: str | None = None
) -> list[Diagnostic]:
    """The checks for one bare expression: its names (against ``definitions``) and atoms."""
    defs: dict[str, Definition] = {}
    for d in definitions:
        defs.setdefault(d.name.text, d)
    found = [
        *reference_diagnostics([(None, expr)], defs, file),
        *_controller_diagnostics([expr], file),
    ]
    return sorted(found, key=_order)


def errors_only(diagnostics: Iterable[Diagnostic]) -> list[Diagnostic]:
    """The diagnostics that are errors (not warnings or notes)."""
    return [d for d in diagnostics if d.severity is Severity.ERROR]


def raise_for_errors(diagnostics: Iterable[Diagnostic]) -> None:
    """Raise :class:`~cbdsl.errors.CheckError` holding the errors, if there are any."""
    errors = errors_only(diagnostics)
    if errors:
        raise CheckError.from_diagnostics(errors)
