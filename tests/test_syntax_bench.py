"""The syntax benchmark's generated policies are what the suite says they are."""

from __future__ import annotations

from cbdsl.bench.runner import SUITES
from cbdsl.bench.syntax import atom_policy, call_policy
from cbdsl.syntax import Call, Controller, Sequence, check_policy, iter_expressions, parse_policy


def operators(policy) -> int:
    count = 0
    for node in iter_expressions(policy.main.body):
        if isinstance(node, Sequence):
            count += len(node.links)
        elif not isinstance(node, Controller | Call):
            count += len(getattr(node, "members", ())) - 1 if hasattr(node, "members") else 1
    return count


def test_generated_policies_have_1000_operators_and_check_cleanly() -> None:
    for text, leaf in ((atom_policy(), Controller), (call_policy(), Call)):
        policy = parse_policy(text)
        assert operators(policy) == 1000
        assert check_policy(policy) == []
        leaves = [n for n in iter_expressions(policy.main.body) if isinstance(n, Controller | Call)]
        assert all(isinstance(n, leaf) for n in leaves) and len(leaves) >= 1001
    assert "cbdsl.bench.syntax" in SUITES
