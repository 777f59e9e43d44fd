"""Benchmark suite ``syntax``: how fast policies parse and check, warm and from a cold process.

Figures (medians over repeated runs):

* ``syntax.parse_check.atoms_1000_ops``: :func:`~cbdsl.syntax.parse_policy` then
  :func:`~cbdsl.syntax.check_policy` on a generated policy of 1,000 operators
  whose every operand is a full controller atom (Experiment 1's composition,
  250 times in sequence: the worst case per operator). Target 20 ms warm.
  Reference: lark alone parsing the same text with the same grammar into its
  own parse tree (no typed nodes, no checks), in the same run.
* ``syntax.parse_check.calls_1000_ops``: the same on a policy written as the
  thesis writes Experiment 2, a long sequence of calls to definitions
  (1,001 calls, 1,000 operators). Target 20 ms; same reference.
* ``syntax.check_cold``: ``python -m cbdsl check policies/experiment2.cb`` in a
  fresh process, process start included, after one untimed run that leaves
  lark's table cache on disk. Target 0.5 s. Reference: the same interpreter
  doing nothing (``python -c pass``), in the same run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from cbdsl.bench.record import BenchRecord, median_time

__all__ = ["atom_policy", "call_policy", "run"]

_STEP = "M^<Base,Manip>φ ◁ H^<Base>φ(b{i}, hold=ee) ◁ (H^<Manip>φ(line) ; M^<Manip>φ)"
_HEADER = "robot pioneer2_edubot\nworld experiment2\n"


def atom_policy(operators: int = 1000) -> str:
    """A policy whose main is a sequence of Experiment-1 steps, ``operators`` operators in all.

    Each step holds three operators (◁ ◁ ;) and is joined to the next by → or
    ⇌; a gripper atom rounds the count off exactly. Written on one line, so
    that lark's own lexer (the reference) reads it too.
    """
    steps: list[str] = []
    count = -1
    while count + 4 <= operators:
        steps.append(_STEP.format(i=len(steps)))
        count += 4
    while count < operators:
        steps.append("G^<Gripper>φ(open)")
        count += 1
    links = ["⇌" if i % 3 == 0 else "→" for i in range(len(steps) - 1)]
    body = steps[0] + "".join(f" {op} {s}" for op, s in zip(links, steps[1:], strict=True))
    return f"{_HEADER}main = {body}\n"


def call_policy(operators: int = 1000) -> str:
    """Experiment 2 at scale: definitions, then ``operators + 1`` calls in one sequence."""
    defs = (
        "move(to, posture) = H^<Base>φ(to) ◁ H^<Manip>φ(posture)\n"
        "reach(goal) = H^<Manip>φ(goal)\n"
        "grip(action) = G^<Gripper>φ(action)\n"
    )
    calls = ["move(t{i}, stow)", "reach(g{i})", "grip(close)", "reach(carry)"]
    steps = [calls[i % 4].format(i=i) for i in range(operators + 1)]
    links = ["⇌" if i % 4 == 0 else "→" for i in range(operators)]
    body = steps[0] + "".join(f" {op} {s}" for op, s in zip(links, steps[1:], strict=True))
    return f"{_HEADER}{defs}main = {body}\n"


def _count_operators(text: str) -> int:
    """Operators in ``main`` (the definitions of the call policy hold a few more)."""
    main = text[text.index("main = ") :]
    return sum(main.count(op) for op in ("◁", ";", "→", "⇌"))


def _warm(name: str, text: str, repeats: int) -> BenchRecord:
    from lark import Lark

    from cbdsl.syntax import check_policy, parse_policy
    from cbdsl.syntax.grammar import grammar_text

    def ours() -> None:
        check_policy(parse_policy(text))

    bare = Lark(grammar_text(), parser="lalr", lexer="basic", start=["policy", "expression"])

    def lark_alone() -> None:
        bare.parse(text, start="policy")

    assert not check_policy(parse_policy(text))
    value = median_time(ours, repeats, warmup=2)
    reference = median_time(lark_alone, repeats, warmup=2)
    return BenchRecord.compare(
        f"syntax.parse_check.{name}_{_count_operators(text)}_ops",
        value,
        "s",
        target=0.020,
        reference="lark parse tree alone",
        reference_value=reference,
    )


def _process_seconds(argv: list[str], runs: int) -> float:
    import os
    import statistics

    import cbdsl

    # the child must import this very cbdsl, wherever it was imported from
    root = str(Path(cbdsl.__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        done = subprocess.run(argv, capture_output=True, check=False, env=env)
        times.append(time.perf_counter() - t0)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed: {done.stderr.decode(errors='replace')}")
    return statistics.median(times)


def _cold(runs: int) -> BenchRecord:
    from cbdsl.paths import data_dir

    policy = str(Path(data_dir("policies")) / "experiment2.cb")
    argv = [sys.executable, "-m", "cbdsl", "check", policy]
    _process_seconds(argv, 1)  # leaves lark's table cache on disk
    value = _process_seconds(argv, runs)
    floor = _process_seconds([sys.executable, "-c", "pass"], runs)
    return BenchRecord.compare(
        "syntax.check_cold",
        value,
        "s",
        target=0.5,
        reference="python -c pass",
        reference_value=floor,
    )


def run(quick: bool) -> list[BenchRecord]:
    """The suite's records; ``quick`` takes fewer repeats of the same sizes."""
    repeats = 7 if quick else 25
    return [
        _warm("atoms", atom_policy(), repeats),
        _warm("calls", call_policy(), repeats),
        _cold(3 if quick else 9),
    ]
