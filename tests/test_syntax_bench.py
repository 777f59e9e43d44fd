"""The syntax benchmark's generated policies are what the suite says they are."""

from __future__ import annotations

from cbdsl.bench.runner import SUITES
from cbdsl.bench.syntax import atom_policy, call_policy, definitions_policy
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


def test_the_large_policy_checks_with_one_warning_per_unused_definition(capsys, tmp_path) -> None:
    from cbdsl.cli.app import main

    n = 2000
    path = tmp_path / "large.cb"
    path.write_text(definitions_policy(n), encoding="utf-8")
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[-1] == f"0 errors, {n - 1} warnings in 1 file"
    for i in range(1, n):  # each warning shows its own definition's line, caret at its name
        head, line, caret = err[3 * (i - 1) : 3 * i]
        assert head == f"{path}:{i + 3}:1: warning: definition 'd{i}' is never used by main"
        assert line == f"    d{i} = H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)"
        assert caret == "    ^" + "~" * len(str(i))
