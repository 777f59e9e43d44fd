"""A lean shift-reduce loop over lark's own LALR(1) table for ``grammar/cbdsl.lark``.

lark's parser state machine is general: every token goes through
``feed_token``, every reduction through a chain of wrappers (child filters,
single-child inlining) before it reaches our callback. This module runs the
*same* table — the one lark generated from the grammar file and cached, read
from the ``Lark`` object, never written by hand — in one tight loop, with each
rule's child filtering worked out once, when the table is compiled:

* an action is one ``int`` per ``(state, terminal)``: ``n >= 0`` shifts to state
  ``n``, ``n < 0`` reduces rule ``~n``; the goto of a nonterminal lives in the
  same per-state dict (nonterminal and terminal names never clash);
* each rule's reducer keeps the children lark would keep (tokens whose names
  start with ``_`` are dropped), splices the children of lark's internal
  ``__x_star_n`` rules into their parent, and inlines ``?rule``\\ s with one child,
  exactly as lark's ``ParseTreeBuilder`` does for ``maybe_placeholders=False``.

It only parses input that is correct: on a token the table has no action for,
on a character no terminal matches and on a construct a callback rejects, it
raises :class:`Fallback`, and :mod:`cbdsl.syntax.parser` parses the text again
with lark's own (interactive) parser, which produces the error messages. So the
messages stay lark-derived, and ``tests/test_syntax_driver.py`` checks that both
loops build the same tree on random policies.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

__all__ = ["Fallback", "Table", "compile_table", "drive"]

Reducer = Callable[[list[Any]], Any]


class Fallback(Exception):  # noqa: N818 - a signal, not an error the user sees
    """The input is not a clean parse: let lark's own parser do it (and report why)."""


class _Splice(list):  # type: ignore[type-arg]
    """The children of one of lark's internal ``__x_star_n`` rules, spliced into the parent."""

    __slots__ = ()


class Table(NamedTuple):
    """lark's LALR table for one grammar, compiled into plain ints and per-rule reducers."""

    actions: list[dict[str, int]]
    """Per state: terminal → shift target (``>= 0``) or ``~rule`` (``< 0``); and the gotos."""
    rules: list[tuple[int, str, Reducer | None]]
    """Per rule: how many values it pops, its nonterminal, its reducer.

    The reducer is ``None`` for a ``?rule`` reduced from its one child (``?argument:
    NAME``, ``?concurrent: subject_to`` …): the value is the child, unchanged, so
    the loop only moves the state (most reductions are of this kind).
    """
    start_states: dict[str, int]
    end_states: dict[str, int]
    terminal_callbacks: dict[str, Callable[[Any], Any]]


def _filtering_reducer(keep: Sequence[tuple[int, bool]], build: Reducer, expand1: bool) -> Reducer:
    """A reducer that picks the kept children, splices ``_Splice`` ones and maybe inlines."""
    only = keep[0][0] if len(keep) == 1 and not keep[0][1] else None
    spliced_first = bool(keep) and keep[0][1] and keep[0][0] == 0

    if only is not None and expand1:
        return lambda s: s[only]  # a ?rule with one child: the child itself (see _PASS)
    if only is not None:
        return lambda s: build([s[only]])

    def reduce(s: list[Any]) -> Any:
        if spliced_first:
            out = s[0]  # left recursion: grow the list the rule before built
            rest = keep[1:]
        else:
            out = _Splice() if build is _Splice else []
            rest = keep
        for i, expand in rest:
            if expand:
                out.extend(s[i])
            else:
                out.append(s[i])
        if build is _Splice:
            if type(out) is not _Splice:
                out = _Splice(out)
            return out
        if expand1 and len(out) == 1:
            return out[0]
        return build(out)

    return reduce


def _reducer(rule: Any, transformer: Any) -> Reducer:
    """The reducer of one lark ``Rule``, calling ``transformer``'s method of the rule's name."""
    expansion = rule.expansion
    options = rule.options
    if options.keep_all_tokens or rule.alias or options.template_source:
        raise NotImplementedError(f"rule {rule} uses a lark feature this driver does not handle")
    origin = rule.origin.name
    build: Reducer = getattr(transformer, origin, None) or _Splice
    if build is _Splice and not origin.startswith("_"):
        from lark import Tree

        build = functools.partial(Tree, origin)  # what lark builds for a rule without callback
    keep = [
        (i, not sym.is_term and sym.name.startswith("_"))
        for i, sym in enumerate(expansion)
        if not (sym.is_term and sym.filter_out)
    ]
    expand1 = bool(options.expand1)
    plain = len(keep) == len(expansion) and not any(x for _i, x in keep)
    if plain and not expand1 and build is not _Splice:
        return build  # every child kept as it is: the callback takes the popped list
    return _filtering_reducer(keep, build, expand1)


def _passes_through(rule: Any) -> bool:
    """Whether reducing ``rule`` leaves its one child's value as it is (a one-child ``?rule``)."""
    (sym,) = rule.expansion if len(rule.expansion) == 1 else (None,)
    if sym is None or not rule.options.expand1 or rule.alias:
        return False
    dropped = sym.is_term and sym.filter_out
    return not dropped and not (not sym.is_term and sym.name.startswith("_"))


def _reducer_or_pass(rule: Any, transformer: Any) -> Reducer | None:
    return None if _passes_through(rule) else _reducer(rule, transformer)


def compile_table(lark: Any, transformer: Any) -> Table:
    """Compile the LALR table of a ``lark.Lark`` (``parser="lalr"``) for :func:`drive`.

    ``transformer`` is the object whose methods lark calls as its inline
    transformer: one per rule, and one per terminal that gets a callback.
    """
    from lark.parsers.lalr_analysis import Shift

    table = lark.parser.parser.parser.parse_table
    rules: list[tuple[int, str, Reducer | None]] = []
    index: dict[Any, int] = {}
    for rule in lark.rules:
        index[rule] = len(rules)
        rules.append((len(rule.expansion), rule.origin.name, _reducer_or_pass(rule, transformer)))
    size = max(table.states) + 1
    actions: list[dict[str, int]] = [{} for _ in range(size)]
    for state, row in table.states.items():
        out = actions[state]
        for symbol, (action, arg) in row.items():
            out[symbol] = arg if action is Shift else ~index[arg]
    callbacks = {
        t.name: getattr(transformer, t.name)
        for t in lark.terminals
        if callable(getattr(transformer, t.name, None))
    }
    return Table(actions, rules, dict(table.start_states), dict(table.end_states), callbacks)


def drive(table: Table, tokens: Sequence[Any], start: str, end_token: Any) -> Any:
    """Parse ``tokens`` (then ``end_token``, of type ``$END``) from ``start``; the result value.

    Raises :class:`Fallback` where lark's parser would raise, and lets any
    exception of a callback through.
    """
    actions, rules, _starts, ends, callbacks = table
    end_state = ends[start]
    state = table.start_states[start]
    states = [state]
    values: list[Any] = []
    push_state = states.append
    push_value = values.append
    for tok in tokens:
        typ = tok.type
        row = actions[state]
        while True:
            try:
                a = row[typ]
            except KeyError:
                raise Fallback from None
            if a >= 0:
                push_state(a)
                state = a
                cb = callbacks.get(typ)
                push_value(tok if cb is None else cb(tok))
                break
            n, origin, reduce = rules[~a]
            if reduce is None:  # a one-child ?rule: the value stays, the state moves
                state = states[-1] = actions[states[-2]][origin]
                row = actions[state]
                continue
            if n:
                s = values[-n:]
                del values[-n:]
                del states[-n:]
            else:
                s = []
            push_value(reduce(s))
            state = actions[states[-1]][origin]
            push_state(state)
            row = actions[state]
    # the end: reduce until the start rule is complete
    typ = end_token.type
    while True:
        a = actions[state].get(typ)
        if a is None or a >= 0:
            raise Fallback
        n, origin, reduce = rules[~a]
        if reduce is None:
            state = states[-1] = actions[states[-2]][origin]
            if state == end_state:
                return values[-1]
            continue
        if n:
            s = values[-n:]
            del values[-n:]
            del states[-n:]
        else:
            s = []
        value = reduce(s)
        state = actions[states[-1]][origin]
        states.append(state)
        values.append(value)
        if state == end_state:
            return value
