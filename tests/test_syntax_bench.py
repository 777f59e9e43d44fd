"""The syntax benchmark's generated policies are what the suite says they are."""

from __future__ import annotations

from cbdsl.bench.runner import SUITES
from cbdsl.bench.syntax import atom_policy, call_policy
from cbdsl.syntax import (
    Call,
    Concurrent,
    Controller,
    Sequence,
    SubjectTo,
    check_policy,
    iter_expressions,
    parse_policy,
)


def operators(policy) -> int:
    """The operator symbols written in main: one per ◁, one per ; and one per sequence link."""
    count = 0
    for node in iter_expressions(policy.main.body):
        if isinstance(node, Sequence):
            count += len(node.links)
        elif isinstance(node, Concurrent):
            count += len(node.members) - 1
        elif isinstance(node, SubjectTo):
            count += 1
    return count


def test_generated_policies_have_1000_operators_and_check_cleanly() -> None:
    for text, leaf in ((atom_policy(), Controller), (call_policy(), Call)):
        policy = parse_policy(text)
        assert operators(policy) == 1000
        assert check_policy(policy) == []
        leaves = [n for n in iter_expressions(policy.main.body) if isinstance(n, Controller | Call)]
        assert all(isinstance(n, leaf) for n in leaves) and len(leaves) >= 1001
    assert "cbdsl.bench.syntax" in SUITES
