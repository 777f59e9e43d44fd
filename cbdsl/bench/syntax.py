"""Benchmark suite ``syntax``: how fast policies parse and check, warm and from a cold process.

Figures (medians over repeated runs):

* ``syntax.parse_check.experiment2``: :func:`~cbdsl.syntax.parse_policy` then
  :func:`~cbdsl.syntax.check_policy` on the longest shipped policy
  (``policies/experiment2.cb``), warm. Target 2 ms. Reference: lark alone
  parsing the same text with the same grammar into its own parse tree (no
  typed nodes, no checks), in the same run.
* ``syntax.parse_check.atoms_1000_ops`` and ``syntax.parse_check.calls_1000_ops``
  (informational, no target): the same on generated policies of 1,000
  operators, every operand a full controller atom (Experiment 1's composition,
  250 times in sequence), or a call to a definition (as the thesis writes
  Experiment 2); same reference.
* ``syntax.check_large_40000_defs`` (informational): parse, check against the
  robot and world files, and render every diagnostic (one warning per unused
  definition) of a generated policy of 40,000 definitions, in process [s]. Its
  excerpts come from one line index, so the time grows with the file, not with
  the file times its diagnostics.
* ``syntax.check_cold``: ``python -m cbdsl check policies/experiment1.cb`` in a
  fresh process, process start included, after one untimed run. Target 0.35 s.
  Reference: the same interpreter doing nothing (``python -c pass``), in the
  same run.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from cbdsl.bench.record import BenchRecord, median_time

__all__ = ["atom_policy", "call_policy", "definitions_policy", "run"]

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


def definitions_policy(count: int = 40_000) -> str:
    """``count`` definitions of Experiment 1's composition and a main that uses the first."""
    defs = "".join(f"d{i} = H^<Base>φ(B, hold=ee) ◁ H^<Manip>φ(line)\n" for i in range(count))
    return f"robot pioneer2_edubot\nworld experiment1\n{defs}main = d0\n"


def _count_operators(text: str) -> int:
    """Operators in ``main`` (the definitions of the call policy hold a few more)."""
    main = text[text.index("main = ") :]
    return sum(main.count(op) for op in ("◁", ";", "→", "⇌"))


def _warm(
    name: str, text: str, repeats: int, target: float | None, count: bool = True
) -> BenchRecord:
    from lark import Lark

    from cbdsl.syntax import check_policy, parse_policy
    from cbdsl.syntax.grammar import OPTIONS, grammar_text

    def ours() -> None:
        check_policy(parse_policy(text))

    bare = Lark(grammar_text(), **OPTIONS)

    def lark_alone() -> None:
        bare.parse(text, start="policy")

    assert not check_policy(parse_policy(text))
    value = median_time(ours, repeats, warmup=2)
    reference = median_time(lark_alone, repeats, warmup=2)
    return BenchRecord.compare(
        f"syntax.parse_check.{name}_{_count_operators(text)}_ops" if count else name,
        value,
        "s",
        target=target,
        reference="lark parse tree alone",
        reference_value=reference,
    )


def _large(repeats: int) -> BenchRecord:
    from cbdsl.binding.checks import check_with_binding
    from cbdsl.syntax import parse_policy

    count = 40_000
    text = definitions_policy(count)

    def check_and_render() -> int:
        diagnostics = check_with_binding(parse_policy(text, file="large.cb"))
        return sum(len(d.render(text)) for d in diagnostics)

    diagnostics = check_with_binding(parse_policy(text, file="large.cb"))
    assert len(diagnostics) == count - 1  # every definition but d0 is unused
    return BenchRecord.compare(
        f"syntax.check_large_{count}_defs", median_time(check_and_render, repeats, warmup=0), "s"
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

    policy = str(Path(data_dir("policies")) / "experiment1.cb")
    argv = [sys.executable, "-m", "cbdsl", "check", policy]
    _process_seconds(argv, 1)  # the files in the OS's cache, bytecode written
    value = _process_seconds(argv, runs)
    floor = _process_seconds([sys.executable, "-c", "pass"], runs)
    return BenchRecord.compare(
        "syntax.check_cold",
        value,
        "s",
        target=0.35,
        reference="python -c pass",
        reference_value=floor,
    )


def run(quick: bool) -> list[BenchRecord]:
    """The suite's records; ``quick`` takes fewer repeats of the same sizes."""
    from cbdsl.paths import data_dir

    repeats = 7 if quick else 25
    shipped = (Path(data_dir("policies")) / "experiment2.cb").read_text(encoding="utf-8")
    return [
        _warm("syntax.parse_check.experiment2", shipped, 4 * repeats, 0.002, count=False),
        _warm("atoms", atom_policy(), repeats, None),
        _warm("calls", call_policy(), repeats, None),
        _large(1 if quick else 3),
        _cold(5 if quick else 9),
    ]
